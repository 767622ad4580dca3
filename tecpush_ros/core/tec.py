# Copyright 2026 The tecpush_ros Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Two-edge-contact (TEC) configurations: lines, Assertion 1, the exact sticking test, ranking.

A TEC configuration is ``(cp1, cp2, n1, n2)`` (paper, III-B): contact points on two adjacent
edges of a convex polygon and their inward normals.  The pusher must supply the wrench
``W = -(F_f, M_f)`` of the ground resultant (III-C).

Two feasibility tests:

* **Assertion 1** (any pusher friction, sufficient; the only one for ``mu_p = 0``): ``n1``,
  ``n2`` positively span the required force and ``l_n1 ∩ l_n2`` lies on ``l_g``.  Its measure
  is the *concurrency distance*: the distance [m] of ``l_n1 ∩ l_n2`` from ``l_g``.
* **Exact sticking** (``mu_p > 0``): ``W`` lies in the cone spanned by the four wrenches of the
  friction-cone edges (``l_fl*``, ``l_fr*``).  The *margin* is the sine of the angle by which
  ``W`` can turn, in the wrench space ``(Fx, Fy, M / L)`` about the polygon centroid, before it
  leaves that cone (``L`` is the polygon's circumradius); negative outside.  It is computed in
  closed form from 3x3 determinants, for a whole grid of contact pairs at once.

One module: the lines, Assertion 1, the exact sticking test, the vectorised candidate grid and
the robust evaluation share the arrays of one candidate set; the verdict rules narrow that same
test.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from tecpush_ros.core.geometry import (cross2, cross3, Line, line_intersection, positive_span_2d,
                                       rot2)
from tecpush_ros.core.gripper import ParallelJawGripper
from tecpush_ros.core.mechanics import ground_resultant, rotation_centre, translation_twist

REASONS = (
    'achievable',
    'stroke_exceeded',
    'fingers_collide',
    'normals_do_not_span',
    'not_concurrent',
    'not_sticking',
    'grip_turns',
)
(ACHIEVABLE, STROKE_EXCEEDED, FINGERS_COLLIDE, NO_SPAN, NOT_CONCURRENT, NOT_STICKING,
 GRIP_TURNS) = range(7)


def friction_cone_edges(n, mu_p):
    """
    Left and right friction-cone edge directions ``(..., 2)`` about inward normals ``n``.

    The left edge is ``n`` turned counter-clockwise by ``atan(mu_p)``.
    """
    half = np.arctan(float(mu_p))
    n = np.asarray(n, dtype=float)
    return n @ rot2(half).T, n @ rot2(-half).T


@dataclass(frozen=True)
class TecConfig:
    """One TEC configuration ``(cp1, cp2, n1, n2)``, each ``(2,)``, object frame."""

    cp1: np.ndarray
    cp2: np.ndarray
    n1: np.ndarray
    n2: np.ndarray

    def lines(self, mu_p=0.0):
        """Return the lines ``l_n1, l_fl1, l_fr1, l_n2, l_fl2, l_fr2`` as a dict of Line."""
        out = {}
        for k, (cp, n) in enumerate(((self.cp1, self.n1), (self.cp2, self.n2)), start=1):
            left, right = friction_cone_edges(n, mu_p)
            out[f'l_n{k}'] = Line(np.asarray(cp, float), np.asarray(n, float))
            out[f'l_fl{k}'] = Line(np.asarray(cp, float), left)
            out[f'l_fr{k}'] = Line(np.asarray(cp, float), right)
        return out

    def intersection(self):
        """Return ``l_n1 ∩ l_n2`` ``(2,)`` (``inf`` for parallel normals)."""
        x, _ = line_intersection(self.cp1, self.n1, self.cp2, self.n2)
        return x

    def as_dict(self):
        """
        Return ``{'cp1', 'n1', 'cp2', 'n2'}`` as lists rounded to 1e-6 (m; unit vectors).

        >>> TecConfig([0.05, 0.01], [0.0, -0.04], [-1, 0], [0, 1]).as_dict()['cp2']
        [0.0, -0.04]
        """
        return {k: [round(float(v), 6) + 0.0 for v in getattr(self, k)]
                for k in ('cp1', 'n1', 'cp2', 'n2')}


def same_config(a, b, tol=1e-5):
    """
    Tell whether two configurations' dicts (``cp1, n1, cp2, n2``; as ``as_dict``) agree.

    Each of the eight numbers within ``tol`` (m, or unit-vector components); a missing or
    malformed key is a disagreement.  A selection's ``config`` (with more keys, such as
    ``edges`` and ``stroke``) compares with a :meth:`TecConfig.as_dict` on those four.

    >>> a = {'cp1': [0.05, 0.01], 'n1': [-1, 0], 'cp2': [0.0, -0.04], 'n2': [0, 1]}
    >>> same_config(a, dict(a, cp2=[0.0, -0.039999])), same_config(a, dict(a, n2=[0, -1]))
    (True, False)
    """
    try:
        return all(np.allclose(np.asarray(a[k], float), np.asarray(b[k], float), rtol=0.0,
                               atol=tol) and np.shape(a[k]) == (2,) == np.shape(b[k])
                   for k in ('cp1', 'n1', 'cp2', 'n2'))
    except (KeyError, TypeError, ValueError):
        return False


def assertion1(cp1, n1, cp2, n2, required_force, line_g):
    """
    Return the Assertion 1 quantities for contact pairs (all ``(..., 2)``, broadcast).

    :param required_force: ``(2,)`` force the pusher must supply [N].
    :param line_g: :class:`Line` of the ground resultant, or ``None`` (pure moment).
    :returns: ``(spans, intersection, distance)``: the mask of pairs whose normals positively
        span ``required_force``, ``l_n1 ∩ l_n2`` ``(..., 2)`` and its distance [m] from
        ``l_g`` (``inf`` for parallel normals or a pure moment).

    >>> s, x, d = assertion1([0, -0.1], [0, 1], [0.1, 0], [-1, 0], [-1, 1], None)
    >>> bool(s), x.tolist(), float(d)
    (True, [0.0, 0.0], inf)
    """
    _, spans = positive_span_2d(n1, n2, required_force)
    x, parallel = line_intersection(cp1, n1, cp2, n2)
    if line_g is None:
        dist = np.full(np.shape(parallel), np.inf)
    else:
        with np.errstate(invalid='ignore'):
            dist = np.abs(cross2(line_g.direction, x - line_g.point))
        dist = np.where(parallel, np.inf, dist)
    return spans, x, dist


def _wrench_generators(points, directions, ref, length):
    """Unit-force wrenches ``(..., 3)`` = ``(d, (p - ref) x d / L)``."""
    p = np.asarray(points, dtype=float) - ref
    d = np.asarray(directions, dtype=float)
    return np.concatenate([d, (cross2(p, d) / length)[..., None]], axis=-1)


def _cone_generators(cp1, n1, cp2, n2, wrench, mu_p, ref, length):
    """
    Return ``cp1``, ``cp2`` ``(N, 2)``, the unit wrench ``W`` and each contact's two cone edges.

    ``W`` is ``wrench`` ``(Fx, Fy, M)`` about the origin taken to ``(Fx, Fy, M / L)`` about
    ``ref`` and normalised; the edges are :func:`_wrench_generators` ``[left, right]`` of each
    contact (:func:`sticking_margin`'s and :func:`force_ratio`'s inputs).
    """
    ref = np.asarray(ref, dtype=float)
    cp1 = np.atleast_2d(np.asarray(cp1, dtype=float))
    cp2 = np.atleast_2d(np.asarray(cp2, dtype=float))
    n1 = np.broadcast_to(np.asarray(n1, dtype=float), cp1.shape)
    n2 = np.broadcast_to(np.asarray(n2, dtype=float), cp2.shape)
    w = np.asarray(wrench, dtype=float).copy()
    w[2] = (w[2] - cross2(ref, w[:2])) / length
    w_norm = float(np.linalg.norm(w))
    if w_norm == 0.0:
        raise ValueError('required wrench is zero')
    l1, r1 = friction_cone_edges(n1, mu_p)
    l2, r2 = friction_cone_edges(n2, mu_p)
    return (cp1, cp2, w / w_norm,
            [_wrench_generators(cp1, l1, ref, length), _wrench_generators(cp1, r1, ref, length)],
            [_wrench_generators(cp2, l2, ref, length), _wrench_generators(cp2, r2, ref, length)])


def sticking_margin(cp1, n1, cp2, n2, wrench, mu_p, ref=(0.0, 0.0), length=1.0, grid=False):
    """
    Closed-form sticking margin of TEC contact pairs with Coulomb friction ``mu_p > 0``.

    The pusher's contact forces, each inside its friction cone, can balance the required
    ``wrench`` exactly when ``W = (Fx, Fy, M / L)`` (about ``ref``) is a non-negative
    combination of the four cone-edge wrenches.  The cone they span has its facets among the
    six planes through pairs of them; a plane is a facet when the other two lie on one side.
    The margin is the smallest signed distance of ``W / |W|`` to a facet plane: positive
    inside (the sine of the angle ``W`` may turn before sticking is lost), negative outside,
    ``1`` when the four span every wrench (force closure), ``-1`` when they span no solid cone
    (both contacts at one point: the LP is infeasible for almost every wrench).

    :param cp1: ``(N1, 2)`` (grid) or ``(N, 2)`` (paired) contact points on edge 1 [m].
    :param n1: inward normals at ``cp1``, same shape or ``(2,)``.
    :param cp2: ``(N2, 2)`` or ``(N, 2)`` contact points on edge 2 [m].
    :param n2: inward normals at ``cp2``.
    :param wrench: ``(3,)`` required wrench ``(Fx, Fy, M)`` [N, N, N m] about the origin.
    :param mu_p: pusher-object friction coefficient, ``> 0``.
    :param ref: ``(2,)`` reference point for moments (use the polygon centroid).
    :param length: length scale ``L`` [m] that makes moments commensurate with forces.
    :param grid: evaluate all ``N1 x N2`` pairs (``True``) or ``N`` pairs row by row.
    :returns: margin array, ``(N1, N2)`` or ``(N,)``, in ``[-1, 1]``.
    """
    if not mu_p > 0:
        raise ValueError('sticking_margin needs mu_p > 0; use assertion1 for mu_p = 0')
    cp1, cp2, w, g1, g2 = _cone_generators(cp1, n1, cp2, n2, wrench, mu_p, ref, length)
    c11 = cross3(g1[0], g1[1])
    c22 = cross3(g2[0], g2[1])
    wx1 = [cross3(w, g) for g in g1]

    if grid:
        left = np.concatenate([c11, g1[0], g1[1], wx1[0], wx1[1]])
        right = np.concatenate([g2[0], g2[1], c22])
        big = left @ right.T
        n_a, n_b = len(cp1), len(cp2)

        def pd(i, j):
            return big[i * n_a:(i + 1) * n_a, j * n_b:(j + 1) * n_b]

        def col(v):
            return v[:, None]

        def row(v):
            return v[None, :]
    else:
        lefts = [c11, g1[0], g1[1], wx1[0], wx1[1]]
        rights = [g2[0], g2[1], c22]

        def pd(i, j):
            return np.einsum('ij,ij->i', lefts[i], rights[j])

        def col(v):
            return v

        row = col

    # indices into the pairwise-dot table
    C11, G1A, G1B, WX1A, WX1B = range(5)
    G2A, G2B, C22 = range(3)
    sq1 = [np.einsum('ij,ij->i', g, g) for g in g1]
    sq2 = [np.einsum('ij,ij->i', g, g) for g in g2]
    margins = []

    # plane (1a, 1b): others 2a, 2b
    su, sv = pd(C11, G2A), pd(C11, G2B)
    margins.append(_facet_distance(su, sv, col(c11 @ w), col(np.linalg.norm(c11, axis=1))))
    # plane (2a, 2b): others 1a, 1b; det[2a, 2b, 1x] = 1x . c22
    su, sv = pd(G1A, C22), pd(G1B, C22)
    margins.append(_facet_distance(su, sv, row(c22 @ w), row(np.linalg.norm(c22, axis=1))))
    # cross planes (1x, 2y): others 1x' and 2y'
    for x, wx, sx in ((G1A, WX1A, 0), (G1B, WX1B, 1)):
        sign_x = -1.0 if x == G1A else 1.0       # det[x, y, x'] = sign_x * (c11 . y)
        for y, sy in ((G2A, 0), (G2B, 1)):
            sign_y = 1.0 if y == G2A else -1.0   # det[x, y, y'] = sign_y * (x . c22)
            su = sign_x * pd(C11, y)
            sv = sign_y * pd(x, C22)
            det_w = pd(wx, y)                    # det[x, y, W] = (W x x) . y
            dot = pd(x, y)
            norm = np.sqrt(np.maximum(col(sq1[sx]) * row(sq2[sy]) - dot * dot, 0.0))
            margins.append(_facet_distance(su, sv, det_w, norm))
    margin = np.minimum.reduce(np.broadcast_arrays(*margins))
    # No facet: the four wrenches span every wrench (force closure, margin 1) or, when they
    # do not span 3-D at all (both contacts at one point), no cone with an interior: -1.
    open_ = ~np.isfinite(margin)
    if open_.any():
        dets = [pd(C11, G2A), pd(C11, G2B), pd(G1A, C22), pd(G1B, C22)]
        scale = np.maximum(np.broadcast_to(col(np.linalg.norm(c11, axis=1)), margin.shape),
                           np.broadcast_to(row(np.linalg.norm(c22, axis=1)), margin.shape))
        big_det = np.max([np.abs(np.broadcast_to(d, margin.shape)[open_]) for d in dets], axis=0)
        margin = margin.copy()
        margin[open_] = np.where(big_det > 1e-9 * np.maximum(scale[open_], 1e-300), 1.0, -1.0)
    return np.clip(margin, -1.0, 1.0)


def force_ratio(cp1, n1, cp2, n2, wrench, mu_p, ref=(0.0, 0.0), length=1.0, grid=False):
    """
    Return the least contact force a sticking pair needs, per unit of the wrench it supplies.

    The sticking test asks whether the required ``wrench`` is some non-negative combination
    ``sum_k lambda_k g_k`` of the four unit forces along the friction-cone edges (``g_k``
    their wrenches ``(f, (p - ref) x f / L)``); it is blind to how large the combination must
    be.  A jaw held at a fixed stroke supplies large contact forces only by a squeeze, which
    it builds by the object turning in the grip until it wedges: at a sharp corner whose
    contacts are millimetres apart, the moment the load needs takes forces tens of times the
    load.  This returns ``min sum_k lambda_k`` over the combinations, over ``|W|`` (the
    wrench ``(Fx, Fy, M / L)`` about ``ref``), in closed form: the minimum of a linear cost
    over ``{lambda >= 0, G lambda = W}`` is at a vertex, three generators at most, solved by
    Cramer's rule for each of the four triples.  ``inf`` where no combination exists (not
    sticking).  Arguments as :func:`sticking_margin`; ``mu_p > 0``.

    The forces are counted along the cone edges, so a force along a normal counts
    ``sqrt(1 + mu_p^2)`` times its size (the sum of its two edge components).  Two normals +x
    and -y (contacts at (-0.05, 0) and (0, 0.05)) and a unit force along (1, -1) / sqrt(2)
    through the origin: the edge of each cone nearest the force, each ``45 deg - atan(mu_p)``
    off it, carry ``1 / (2 cos(45 deg - atan(mu_p)))`` each (their moments about the origin
    cancel), a ratio of ``1 / cos(45 deg - atan(mu_p))``, less than the two normal forces'
    ``sqrt(2 (1 + mu_p^2))``; a unit force along +x takes the first normal force alone,
    ``sqrt(1 + mu_p^2)``.

    >>> r = force_ratio([[-0.05, 0.0]] * 2, [1.0, 0.0], [[0.0, 0.05]] * 2, [0.0, -1.0],
    ...                 [2 ** -0.5, -(2 ** -0.5), 0.0], 0.3)
    >>> round(float(r[0]), 6), round(float(1 / np.cos(np.pi / 4 - np.arctan(0.3))), 6)
    (1.135756, 1.135756)
    >>> round(float(force_ratio([-0.05, 0.0], [1.0, 0.0], [0.0, 0.05], [0.0, -1.0],
    ...                         [1.0, 0.0, 0.0], 0.3)[0]), 6), round(1.09 ** 0.5, 6)
    (1.044031, 1.044031)
    """
    _, _, w, g1, g2 = _cone_generators(cp1, n1, cp2, n2, wrench, mu_p, ref, length)
    g = g1 + g2
    if grid:
        g = [x[:, None, :] for x in g[:2]] + [x[None, :, :] for x in g[2:]]
    g = np.broadcast_arrays(*g)
    best = np.full(g[0].shape[:-1], np.inf)
    for triple in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)):
        a, b, c = (g[k] for k in triple)
        det = np.einsum('...i,...i->...', a, cross3(b, c))
        with np.errstate(divide='ignore', invalid='ignore'):     # a singular triple: skipped
            lam = np.stack([np.einsum('...i,...i->...', w, cross3(b, c)),
                            np.einsum('...i,...i->...', a, cross3(w, c)),
                            np.einsum('...i,...i->...', a, cross3(b, w))]) / det
            ok = (np.abs(det) > 1e-12) & np.all(lam >= -1e-12, axis=0)
            best = np.where(ok, np.minimum(best, lam.sum(axis=0)), best)
    return best


def _facet_distance(su, sv, det_w, norm, eps=1e-12):
    """Signed distance of unit ``W`` to a facet plane; ``inf`` where the plane is no facet."""
    su, sv, det_w, norm = np.broadcast_arrays(su, sv, det_w, norm)
    facet = (su * sv >= 0.0) & (np.abs(su) + np.abs(sv) > eps) & (norm > eps)
    side = np.sign(su + sv)
    with np.errstate(divide='ignore', invalid='ignore'):
        d = side * det_w / norm
    return np.where(facet, d, np.inf)


def closure_angle(cp1, n1, cp2, n2):
    """
    Return the larger angle [rad] between a contact's normal and the line to the other contact.

    Two planar contacts are in force closure when both friction cones hold the line between
    them (Nguyen 1988), that is when this angle is below ``atan(mu_p)``; shapes broadcast;
    ``pi`` for coincident contacts.

    >>> float(np.degrees(closure_angle([0, 0], [1, 0], [1, 0.2], [-1, 0])).round(3))
    11.31
    """
    d = np.asarray(cp2, dtype=float) - np.asarray(cp1, dtype=float)
    n1, n2 = np.asarray(n1, dtype=float), np.asarray(n2, dtype=float)
    a1 = np.arctan2(np.abs(cross2(n1, d)), np.sum(n1 * d, axis=-1))
    a2 = np.arctan2(np.abs(cross2(n2, -d)), np.sum(n2 * -d, axis=-1))
    # Coincident contacts have no line between them: never force closure.
    return np.where(np.linalg.norm(d, axis=-1) > 1e-12, np.maximum(a1, a2), np.pi)


def sample_edge(polygon, edge, resolution, margin=0.0):
    """
    Arc lengths ``(k,)`` [m] sampled on ``edge`` every ``resolution``, centred on the edge.

    Points closer than ``margin`` to either vertex are left out; the samples are symmetric
    about the edge's midpoint, so a mirror-symmetric scene has mirror-symmetric samples.
    """
    if not (resolution > 0 and np.isfinite(resolution)):
        raise ValueError('sampling resolution must be a positive number of metres')
    length = float(polygon.edge_lengths[edge % polygon.n])
    usable = length - 2.0 * margin
    if usable < 0:
        return np.zeros(0)
    k = int(np.floor(usable / resolution + 1e-9)) + 1
    return 0.5 * length + (np.arange(k) - 0.5 * (k - 1)) * resolution


@dataclass
class CandidateSet:
    """
    All sampled TEC candidates of one scene, flattened (``N`` rows).

    Arrays: ``edges`` ``(N, 2)`` edge indices, ``cp1``, ``cp2``, ``n1``, ``n2``,
    ``intersection`` ``(N, 2)``, ``concurrency_distance`` ``(N,)`` [m], ``margin`` ``(N,)``,
    ``stroke`` ``(N,)`` [m], ``code`` ``(N,)`` index into :data:`REASONS`, ``force_closure``
    ``(N,)`` (pairs whose cones both hold the line between the contacts: their ``margin`` is
    the one of cones narrowed to just below that, what a pusher that does not squeeze has),
    ``force_ratio`` ``(N,)`` (:func:`force_ratio` with the same cones; ``inf`` where no
    sticking force set exists, ``nan`` for ``mu_p = 0``).  After :func:`evaluate_robust`:
    ``worst_margin`` ``(N,)`` and ``probability`` ``(N,)`` over the uncertainty set, and
    ``selection`` (``point`` or ``robust``) decides :meth:`ranked`.  After
    :func:`defer_outside`, ``info['deferred']`` ``(N,)`` ranks the candidates whose fingers
    leave the workspace during the turn (``info['leaves_workspace']``), and those with a
    margin under :data:`DEFER_MIN_MARGIN`, after the others.
    """

    edges: np.ndarray
    cp1: np.ndarray
    cp2: np.ndarray
    n1: np.ndarray
    n2: np.ndarray
    intersection: np.ndarray
    concurrency_distance: np.ndarray
    margin: np.ndarray
    stroke: np.ndarray
    code: np.ndarray
    force_closure: np.ndarray = None
    force_ratio: np.ndarray = None
    mu_p: float = 0.0
    info: dict = field(default_factory=dict)
    worst_margin: np.ndarray = None
    probability: np.ndarray = None
    selection: str = 'point'

    def __len__(self):
        """Return the number of candidates."""
        return len(self.code)

    @property
    def achievable(self):
        """Boolean mask ``(N,)`` of achievable candidates."""
        return self.code == ACHIEVABLE

    def ranked(self, selection=None):
        """
        Return the indices of achievable candidates, best first.

        ``selection`` (default: the set's own) ``point``: by margin, then distance;
        ``robust``: by positive worst margin over the uncertainty set (the pairs every member
        calls achievable, with a margin), then probability, worst margin, margin and distance
        (:func:`evaluate_robust`).
        """
        selection = selection or self.selection
        idx = np.flatnonzero(self.achievable)
        keys = (self.concurrency_distance[idx], -self.margin[idx])
        if selection == 'robust':
            if self.worst_margin is None:
                raise ValueError('robust ranking needs evaluate_robust (an uncertainty set)')
            worst = self.worst_margin[idx]
            keys += (-worst, -self.probability[idx], -np.maximum(worst, 0.0))
        elif selection != 'point':
            raise ValueError(f'selection must be one of {SELECTIONS}, not {selection!r}')
        deferred = self.info.get('deferred')
        if deferred is not None:          # the last key sorts first
            keys += (np.asarray(deferred, bool)[idx],)
        return idx[np.lexsort(keys)]

    def reason_counts(self):
        """Return ``{reason: count}`` over all candidates."""
        counts = np.bincount(self.code, minlength=len(REASONS))
        return {name: int(c) for name, c in zip(REASONS, counts)}

    def config(self, i):
        """Return candidate ``i`` as a :class:`TecConfig`."""
        return TecConfig(self.cp1[i], self.cp2[i], self.n1[i], self.n2[i])


@dataclass(frozen=True)
class Verdict:
    """
    When a sampled pair is called achievable (the defaults: a sticking force set exists).

    ``min_margin``: the sticking margin must also reach this (``>= 0``); ``mu_p_factor``: the
    test runs with the pusher friction scaled by this safety factor (``(0, 1]``);
    ``max_concurrency_ratio``: ``l_n1 ∩ l_n2`` no farther from ``l_g`` than this times the
    object's circumradius (``None``: no bound).  Pairs concurrent within the tolerance
    (Assertion 1) stay achievable under these three.  ``max_force_ratio``: the least contact
    force that sticks, over the required wrench (:func:`force_ratio`), at most this
    (``None``: no bound; ``mu_p > 0`` only): a pair beyond it is ``grip_turns``, concurrent
    or not, since a jaw held at its stroke makes such forces only by the object turning in
    the grip until it wedges (``bench grip``, doc/benchmarks.md); a pair for which the exact
    test finds no force set at all stands or falls by Assertion 1 as before.  ``sweep random``
    compares rules (doc/sweeps.md).
    """

    min_margin: float = 0.0
    mu_p_factor: float = 1.0
    max_concurrency_ratio: float = None
    max_force_ratio: float = None

    def __post_init__(self):
        """Refuse values outside the ranges above."""
        if not (np.isfinite(self.min_margin) and 0.0 <= self.min_margin <= 1.0):
            raise ValueError(f'min_margin must be in [0, 1], got {self.min_margin}')
        if not (np.isfinite(self.mu_p_factor) and 0.0 < self.mu_p_factor <= 1.0):
            raise ValueError(f'mu_p_factor must be in (0, 1], got {self.mu_p_factor}')
        r = self.max_concurrency_ratio
        if r is not None and not (np.isfinite(r) and r >= 0.0):
            raise ValueError(f'max_concurrency_ratio must be >= 0 or None, got {r}')
        q = self.max_force_ratio
        if q is not None and not (np.isfinite(q) and q >= 1.0):
            raise ValueError(f'max_force_ratio must be >= 1 or None, got {q}')


#: The selector's bound on :func:`force_ratio` (``verdict.max_force_ratio``): on ``bench
#: grip``'s 50 first choices (pybullet, 2026-12-24) the five pairs above 9 all turned in the
#: grip (ratios 9.3-70, corners 32-42 deg), the 43 that stuck were all at 8.1 or under.
GRIP_FORCE_RATIO = 8.5

VERDICT_RULES = {          # the rules sweep compares; the selector's parameters name any other
    'exists': Verdict(),
    'margin>=0.02': Verdict(min_margin=0.02),
    'margin>=0.05': Verdict(min_margin=0.05),
    'margin>=0.1': Verdict(min_margin=0.1),
    'mu_p*0.7': Verdict(mu_p_factor=0.7),
    'mu_p*0.5': Verdict(mu_p_factor=0.5),
    'dist<=0.5L': Verdict(max_concurrency_ratio=0.5),
    'dist<=0.25L': Verdict(max_concurrency_ratio=0.25),
    'dist<=0.1L': Verdict(max_concurrency_ratio=0.1),
    'mu_p*0.7+dist<=0.25L': Verdict(mu_p_factor=0.7, max_concurrency_ratio=0.25),
    'grip': Verdict(max_force_ratio=GRIP_FORCE_RATIO),
}


def evaluate_candidates(polygon, supports, weights, twist, mu_p, gripper=None,
                        resolution=0.005, edge_margin=0.005, concurrency_tolerance=0.002,
                        require_normal_span=True, verdict=None):
    """
    Sample and evaluate every TEC candidate on every pair of adjacent edges.

    :param polygon: :class:`~tecpush_ros.core.geometry.Polygon` (object frame).
    :param supports: ``(n, 2)`` support points [m]; ``weights``: ``(n,)`` ``mu_g N_i`` [N].
    :param twist: ``(3,)`` planar twist of the desired motion (see ``mechanics``).
    :param mu_p: pusher-object friction coefficient ``>= 0``.  A pair is achievable when it
        meets Assertion 1 within ``concurrency_tolerance`` [m] (any ``mu_p``) or, for
        ``mu_p > 0``, the exact sticking test; force-closure pairs are judged and ranked by
        the margin a pusher that does not squeeze has (see :class:`CandidateSet`).
    :param gripper: :class:`ParallelJawGripper` (default: unlimited stroke, point fingers).
    :param resolution: contact sampling step [m]; ``edge_margin``: kept clear of vertices [m].
    :param require_normal_span: reject pairs whose normals cannot positively span the
        required force (the paper's sampling rule, IV-C), whatever ``mu_p``.
    :param verdict: :class:`Verdict` (default: a sticking force set exists); ``margin`` is
        then the one at its scaled ``mu_p``.
    :returns: :class:`CandidateSet`.
    """
    mu_p = float(mu_p)
    if not (np.isfinite(mu_p) and mu_p >= 0.0):
        raise ValueError(f'mu_p must be a finite number >= 0, got {mu_p}')
    for name, val in (('resolution', resolution), ('edge_margin', edge_margin),
                      ('concurrency_tolerance', concurrency_tolerance)):
        if not (np.isfinite(val) and val >= 0.0):
            raise ValueError(f'{name} must be a finite number >= 0, got {val}')
    verdict = verdict or Verdict()
    gripper = gripper or ParallelJawGripper(max_stroke=np.inf, finger_radius=0.0)
    resultant = ground_resultant(supports, weights, twist)
    wrench = resultant.required_wrench
    line_g = resultant.l_g()
    ref = polygon.centroid
    length = polygon.circumradius

    parts = []
    for i in range(polygon.n):
        j = (i + 1) % polygon.n
        s1 = sample_edge(polygon, i, resolution, edge_margin)
        s2 = sample_edge(polygon, j, resolution, edge_margin)
        if len(s1) == 0 or len(s2) == 0:
            continue
        cp1 = polygon.point_on_edge(i, s1)
        cp2 = polygon.point_on_edge(j, s2)
        n1 = polygon.inward_normals[i]
        n2 = polygon.inward_normals[j]
        parts.append(_evaluate_pair_grid(i, j, cp1, cp2, n1, n2, wrench, line_g, mu_p, ref,
                                         length, gripper, concurrency_tolerance,
                                         require_normal_span, verdict))
    if not parts:
        raise ValueError('no contact samples: edges too short for edge_margin')
    cat = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return CandidateSet(mu_p=mu_p, info={
        'resultant': resultant, 'l_g': line_g, 'wrench': wrench, 'ref': ref,
        'length': length, 'twist': np.asarray(twist, float),
        'concurrency_tolerance': concurrency_tolerance, 'verdict': verdict}, **cat)


SELECTIONS = ('point', 'robust')


def evaluate_robust(polygon, distributions, twist, mu_p, gripper=None, selection='robust',
                    mu_p_factors=(), **kwargs):
    """
    Evaluate every candidate under each member of an uncertainty set.

    ``distributions``: ``[(supports (n, 2), weights (n,)) ...]`` [m, N], the point estimate
    first (then, say, the bootstrap's: :meth:`~tecpush_ros.core.estimation.Fit.distributions`);
    each is a member at ``mu_p`` and at ``mu_p`` times each of ``mu_p_factors`` (in ``(0, 1]``:
    the pusher's friction known only so well); ``kwargs`` go to :func:`evaluate_candidates`.
    Returns the point estimate's :class:`CandidateSet` (at ``mu_p``) with ``worst_margin``,
    the smallest margin over the members (one that calls a pair achievable counts at least 0,
    one that does not at most 0), and ``probability``, the fraction of members that call it
    achievable: the predicted probability of sticking.  The members other than the point
    estimate judge by sticking alone (the paper's rule that the normals span the required
    force picks the point estimate's pairs; a member's force that leaves their span while
    friction holds is no failure).  ``selection`` ``robust`` ranks by ``worst_margin``,
    ``point`` by the point estimate's margin (both report ``probability``).  With one
    distribution and no factors the two rankings agree.

    A square on four equal feet turned about a centre below it, against the same with the
    CoM moved right by more weight on the right feet: the robust best sticks under both.

    >>> from tecpush_ros.core.geometry import Polygon
    >>> from tecpush_ros.core.mechanics import twist_about
    >>> sq = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])
    >>> feet = np.array([[0.08, 0.08], [-0.08, 0.08], [-0.08, -0.08], [0.08, -0.08]])
    >>> tw = twist_about((0.0, -0.3), 1.0)
    >>> c = evaluate_robust(sq, [(feet, [1.0] * 4), (feet, [2.0, 0.5, 0.5, 2.0])], tw, 0.3,
    ...                     resolution=0.02)
    >>> best = c.ranked()[0]
    >>> float(c.probability[best]), bool(c.worst_margin[best] > 0)
    (1.0, True)
    >>> one = evaluate_robust(sq, [(feet, [1.0] * 4)], tw, 0.3, resolution=0.02)
    >>> bool(np.array_equal(one.ranked(), one.ranked('point')))
    True

    The same two distributions with the pusher's friction also at half: four members.

    >>> c = evaluate_robust(sq, [(feet, [1.0] * 4), (feet, [2.0, 0.5, 0.5, 2.0])], tw, 0.3,
    ...                     mu_p_factors=[0.5], resolution=0.02)
    >>> c.info['members'], bool(c.worst_margin[c.ranked()[0]] > 0)
    (4, True)
    """
    if selection not in SELECTIONS:
        raise ValueError(f'selection must be one of {SELECTIONS}, not {selection!r}')
    if not len(distributions):
        raise ValueError('the uncertainty set is empty')
    factors = [float(f) for f in mu_p_factors]
    if not all(np.isfinite(f) and 0.0 < f <= 1.0 for f in factors):
        raise ValueError(f'mu_p_factors must be in (0, 1], got {factors}')
    # the paper's sampling rule (normals spanning the force) picks pairs for the point
    # estimate; under the other members a pair succeeds when it sticks
    member = {**kwargs, 'require_normal_span': False}
    sets = [evaluate_candidates(polygon, pts, w, twist, mu_p * f, gripper,
                                **(kwargs if k == 0 and f == 1.0 else member))
            for f in [1.0] + factors for k, (pts, w) in enumerate(distributions)]
    base = sets[0]
    ok = np.array([c.code == ACHIEVABLE for c in sets])
    margins = np.array([c.margin for c in sets])
    base.worst_margin = np.where(ok, np.maximum(margins, 0.0), np.minimum(margins, 0.0)).min(0)
    base.probability = ok.mean(axis=0)
    base.selection = selection
    base.info['members'] = len(sets)
    return base


def translation_candidates(polygon, supports, weights, direction, mu_p, gripper=None, **kwargs):
    """
    Two-edge contacts that translate the object along ``direction`` ``(2,)`` (ZMTEP, ref. [6]).

    For a pure translation every support's friction is against the motion, so ``l_g`` is the
    line through the centre of friction (the CoM) along ``direction``, and Assertion 1 asks for
    the normals' lines to meet on it: zero moment about the CoM.  The evaluation is
    :func:`evaluate_candidates` with the translation's twist (object frame; ``kwargs`` go to
    it), keeping as achievable only pairs concurrent within its ``concurrency_tolerance``,
    whatever ``mu_p`` (which still ranks them by their sticking margin).

    A square on four equal feet pushed diagonally along (1, 1): a contact ``(-0.1, y1)`` on the
    left edge and ``(x2, -0.1)`` on the bottom edge have normals meeting at ``(x2, y1)``, on
    ``l_g`` (the diagonal through the CoM) when ``x2 = y1``.

    >>> from tecpush_ros.core.geometry import Polygon
    >>> sq = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])
    >>> feet = [[0.08, 0.08], [-0.08, 0.08], [-0.08, -0.08], [0.08, -0.08]]
    >>> c = translation_candidates(sq, feet, [1.0] * 4, (1.0, 1.0), 0.0, resolution=0.01)
    >>> x = c.intersection[c.achievable]
    >>> len(x) > 0, bool(np.all(np.abs(x[:, 0] - x[:, 1]) < 1e-9))
    (True, True)
    """
    cands = evaluate_candidates(polygon, supports, weights, translation_twist(direction), mu_p,
                                gripper, **kwargs)
    tol = cands.info['concurrency_tolerance']
    cands.code[(cands.code == ACHIEVABLE) & ~(cands.concurrency_distance <= tol)] = \
        NOT_CONCURRENT
    return cands


def _evaluate_pair_grid(i, j, cp1, cp2, n1, n2, wrench, line_g, mu_p, ref, length, gripper,
                        tol, require_span, verdict):
    n_a, n_b = len(cp1), len(cp2)
    shape = (n_a, n_b)
    spans, x, dist = assertion1(cp1[:, None, :], n1, cp2[None, :, :], n2, wrench[:2], line_g)
    spans = np.broadcast_to(spans, shape)
    concurrent = spans & (dist <= tol)
    closure = np.zeros(shape, dtype=bool)
    code_if_not = NOT_STICKING if mu_p > 0 else NOT_CONCURRENT
    mu_p = mu_p * verdict.mu_p_factor
    ratio = np.full(shape, np.nan)
    if mu_p > 0:
        margin = sticking_margin(cp1, n1, cp2, n2, wrench, mu_p, ref, length, grid=True)
        ratio = force_ratio(cp1, n1, cp2, n2, wrench, mu_p, ref, length, grid=True)
        # Contacts on edges meeting at an interior angle phi: the two angles of closure_angle
        # add up to phi, so closure needs phi < 2 atan(mu_p) (skip the grid otherwise).
        phi = np.pi - np.arccos(np.clip(float(np.dot(n1, n2)), -1.0, 1.0))
        if phi < 2.0 * np.arctan(mu_p):
            alpha = closure_angle(cp1[:, None, :], n1, cp2[None, :, :], n2)
            closure = alpha < np.arctan(mu_p)
        for a, b in zip(*np.nonzero(closure)):
            # A fixed stroke does not squeeze: rank a force-closure pair by what friction does
            # with cones just too narrow to hold the line between the contacts.
            narrow = np.tan(alpha[a, b]) * (1.0 - 1e-9)
            margin[a, b] = sticking_margin(cp1[a], n1, cp2[b], n2, wrench, narrow, ref,
                                           length)[0]
            ratio[a, b] = force_ratio(cp1[a], n1, cp2[b], n2, wrench, narrow, ref, length)[0]
        # One rule for the verdict and the rank: the margin, a force-closure pair's with the
        # narrowed cones (before, its verdict came from the full cones, which hold it whatever
        # the wrench, so pairs with a negative narrowed margin stayed achievable).  Assertion 1
        # holds whatever the pusher friction, so its tolerance counts for every mu_p: the
        # verdict is monotone in mu_p and continuous at 0.
        sticking = (margin >= verdict.min_margin) | concurrent
    else:
        margin = np.clip(-dist / length, -1.0, 0.0)
        sticking = concurrent
    if verdict.max_concurrency_ratio is not None:
        sticking = sticking & ((dist <= verdict.max_concurrency_ratio * length) | concurrent)
    stroke = gripper.stroke(cp1[:, None, :], n1, cp2[None, :, :], n2)
    code = np.full(shape, ACHIEVABLE, dtype=np.int64)
    if verdict.max_force_ratio is not None and mu_p > 0:
        # where the exact test finds no force set (inf) a pair stands by Assertion 1 alone
        code[sticking & np.isfinite(ratio) & (ratio > verdict.max_force_ratio)] = GRIP_TURNS
    code[~sticking] = code_if_not
    if require_span or mu_p == 0:
        code[~spans] = NO_SPAN
    code[stroke < gripper.effective_min_stroke] = FINGERS_COLLIDE
    code[stroke > gripper.max_stroke] = STROKE_EXCEEDED
    ii, jj = np.meshgrid(np.arange(n_a), np.arange(n_b), indexing='ij')
    return {
        'edges': np.tile([i, j], (n_a * n_b, 1)),
        'cp1': cp1[ii.ravel()],
        'cp2': cp2[jj.ravel()],
        'n1': np.tile(n1, (n_a * n_b, 1)),
        'n2': np.tile(n2, (n_a * n_b, 1)),
        'intersection': np.broadcast_to(x, shape + (2,)).reshape(-1, 2),
        'concurrency_distance': np.broadcast_to(dist, shape).ravel(),
        'margin': np.broadcast_to(margin, shape).ravel(),
        'stroke': stroke.ravel(),
        'code': code.ravel(),
        'force_closure': closure.ravel(),
        'force_ratio': ratio.ravel(),
    }


def next_ranked(cands, tried, min_separation=0.0):
    """
    Return the best-ranked achievable candidate unlike every one ``tried``, or ``None``.

    A candidate is like a tried one when one of its contacts lies within
    ``min_separation`` [m] of one of that one's (either finger, whichever edge): a finger
    placed near one of a configuration the pusher refused (its path leaves the workspace,
    say) sweeps nearly the same arc, and is skipped.  ``tried``: candidate indices;
    ``min_separation = 0`` skips only the tried ones themselves.

    Example: candidates 0, 1, 2 ranked in that order, 1's first contact two millimetres
    from 0's, 2's contacts five centimetres from both of 0's; after 0 was tried,
    ``next_ranked(c, [0], 0.02)`` is 2 and ``next_ranked(c, [0])`` is 1.
    """
    tried = [int(i) for i in tried]
    contacts = np.stack([cands.cp1, cands.cp2], axis=1)          # (N, 2, 2)
    for i in cands.ranked():
        i = int(i)
        if i in tried:
            continue
        if not tried:
            return i
        d = np.linalg.norm(contacts[i][None, :, None] - contacts[tried][:, None], axis=-1)
        if d.min() >= min_separation:
            return i
    return None


#: A configuration kept inside the workspace is ranked before a better one leaving it only
#: with this sticking margin (as ``se2.min_margin``: ``bench plan``'s one first plan under it
#: slipped; ``bench trial_in_process``'s trial 37 did at 0.028).
DEFER_MIN_MARGIN = 0.05


def fingers_leave_workspace(cands, gripper, pose, angle, workspace, step=math.radians(2.0),
                            opening=0.0):
    """
    Return ``(N,)``: whether a finger of each candidate leaves the workspace during the turn.

    The fingers' axes at their contacts (one radius out of each edge) turn rigidly with the
    object from ``pose`` ``(x, y, yaw)`` (table frame) by ``angle`` [rad] about the set's
    rotation centre (object frame), sampled every ``step`` [rad] and at the end, against
    ``workspace`` ``((x_lo, x_hi), (y_lo, y_hi))`` [m], and so are the fingers with the jaw
    opened by ``opening`` [m] each (the pusher's clearance, before the close and at the
    release).  The pusher's check of the whole plan (approach and retreat too) still decides;
    this is the part the selection can see.  A translation's set (no centre) leaves nothing.

    A 0.2 m square at (0.7, 0, 0) turned a quarter about its centre: the finger one radius
    (0.01 m) out of its edge x = 0.1 starts at x = 0.81 and ends at y = 0.11, inside x <= 0.9,
    |y| <= 0.2; a workspace ending at x = 0.8 does not hold it even at the start.

    >>> c = CandidateSet(*(np.array([v]) for v in ([0, 1], [0.1, 0.0], [0.0, 0.1],
    ...                  [-1.0, 0.0], [0.0, -1.0], [0, 0], [0.0], [0.1], [0.1], [0])))
    >>> c.info['twist'] = np.array([0.0, 0.0, 1.0])
    >>> g = ParallelJawGripper(0.3, 0.01)
    >>> ws = ((0.2, 0.9), (-0.2, 0.2))
    >>> fingers_leave_workspace(c, g, (0.7, 0.0, 0.0), math.pi / 2, ws).tolist()
    [False]
    >>> fingers_leave_workspace(c, g, (0.7, 0.0, 0.0), math.pi / 2, ((0.2, 0.8), ws[1])).tolist()
    [True]
    """
    centre = rotation_centre(cands.info['twist'])
    if centre is None or not len(cands):
        return np.zeros(len(cands), bool)
    r = gripper.finger_radius
    fingers = np.stack([cands.cp1 - r * cands.n1, cands.cp2 - r * cands.n2], axis=1)  # (N,2,2)
    if opening > 0.0:
        jaw = fingers[:, 1] - fingers[:, 0]
        jaw /= np.maximum(np.linalg.norm(jaw, axis=1, keepdims=True), 1e-12)
        opened = fingers + float(opening) * np.stack([-jaw, jaw], axis=1)
        fingers = np.concatenate([fingers, opened], axis=1)                  # (N, 4, 2)
    x, y, yaw = (float(v) for v in pose)
    c_tab = np.array([x, y]) + rot2(yaw) @ np.asarray(centre, float)
    lo = np.array([workspace[0][0], workspace[1][0]], float)
    hi = np.array([workspace[0][1], workspace[1][1]], float)
    n = max(1, int(math.ceil(abs(float(angle)) / step)))
    out = np.zeros(len(cands), bool)
    for a in np.linspace(0.0, float(angle), n + 1):
        rot = rot2(yaw + a)
        pts = c_tab + (rot2(a) @ (np.array([x, y]) - c_tab)) + fingers @ rot.T
        out |= np.any((pts < lo) | (pts > hi), axis=(1, 2))
    return out


def defer_outside(cands, gripper, pose, angle, workspace, min_margin=None, opening=0.0):
    """
    Rank first the candidates that keep inside the workspace with a margin; how many leave.

    :func:`fingers_leave_workspace` from the object's ``pose`` now, kept in
    ``cands.info['leaves_workspace']``; :meth:`CandidateSet.ranked` puts the achievable ones
    that stay inside with a margin of at least ``min_margin`` (default
    :data:`DEFER_MIN_MARGIN`) first, then every other in its own order (``info['deferred']``):
    a pair that stays inside only by a narrow margin does not displace a better one whose
    plan the pusher may still refuse (the trial then translates back first).  Nothing is
    dropped: the pusher's check decides.
    """
    floor = DEFER_MIN_MARGIN if min_margin is None else float(min_margin)
    mask = fingers_leave_workspace(cands, gripper, pose, angle, workspace, opening=opening)
    cands.info['leaves_workspace'] = mask
    cands.info['deferred'] = mask | (cands.margin < floor)
    return int(np.count_nonzero(mask & cands.achievable))


def selection_summary(cands, gripper, angle=None, index=None):
    """
    JSON-ready summary of a candidate set: the best configuration and the verdict counts.

    :param index: summarize this achievable candidate instead of the best (``None``); the
        answer's ``rank`` is its place in :meth:`CandidateSet.ranked` (0: the best).
    :returns: dict with ``success``, ``config`` (edges, ``cp1``, ``cp2``, ``n1``, ``n2``,
        ``stroke`` [m], ``gripper_pose`` ``[x, y, yaw]`` object frame), ``margin``,
        ``concurrency_distance_m``, ``achievable``, ``candidates``, ``reasons``,
        ``rotation_centre`` (``None`` for a translation), ``angle`` [rad], ``mu_p``,
        ``selection``, ``index``, ``rank``, ``leaves_workspace`` (after :func:`defer_outside`
        how many achievable ones have a finger leave the workspace during the turn, else
        ``None``) and after it ``selected_leaves_workspace`` (whether this one does); after
        :func:`evaluate_robust` also
        ``uncertainty_set`` (its size) and the chosen one's ``worst_margin`` and
        ``success_probability``.
    """
    ranked = cands.ranked()
    centre = rotation_centre(cands.info['twist'])
    out = {
        'success': bool(len(ranked)),
        'mu_p': cands.mu_p,
        'rotation_centre': None if centre is None else [round(float(v), 6) + 0.0 for v in centre],
        'angle': None if angle is None else float(angle),
        'candidates': int(len(cands)),
        'achievable': int(len(ranked)),
        'reasons': cands.reason_counts(),
        'selection': cands.selection,
    }
    if cands.worst_margin is not None:
        out['uncertainty_set'] = int(cands.info.get('members', 1))
    leaving = cands.info.get('leaves_workspace')     # after the look-ahead (defer_outside)
    out['leaves_workspace'] = (None if leaving is None else
                               int(np.count_nonzero(leaving & cands.achievable)))
    if not len(ranked):
        out['reason'] = 'no achievable TEC configuration'
        return out
    i = int(ranked[0]) if index is None else int(index)
    rank = np.flatnonzero(ranked == i)
    if not len(rank):
        raise ValueError(f'candidate {i} is not achievable')

    def r(a):
        return [round(float(v), 6) + 0.0 for v in a]

    out['config'] = {
        'edges': [int(e) for e in cands.edges[i]],
        'cp1': r(cands.cp1[i]), 'cp2': r(cands.cp2[i]),
        'n1': r(cands.n1[i]), 'n2': r(cands.n2[i]),
        'stroke': round(float(cands.stroke[i]), 6),
        'gripper_pose': r(gripper.tcp_pose(cands.cp1[i], cands.n1[i], cands.cp2[i],
                                           cands.n2[i])),
    }
    out['margin'] = round(float(cands.margin[i]), 6)
    out['concurrency_distance_m'] = round(float(cands.concurrency_distance[i]), 6)
    if cands.worst_margin is not None:
        out['worst_margin'] = round(float(cands.worst_margin[i]), 6)
        out['success_probability'] = round(float(cands.probability[i]), 4)
    out['index'] = i
    out['rank'] = int(rank[0])
    if leaving is not None:
        out['selected_leaves_workspace'] = bool(leaving[i])
    return out
