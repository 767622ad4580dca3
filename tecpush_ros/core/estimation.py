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
Friction estimation after Lynch (1993) and the paper (IV-C): support weights from single pushes.

A point pusher at ``c`` pushes the object quasi-statically; the ground's friction then has no
moment about ``c``.  With hypothesised support points ``r_j`` (a grid over the footprint) and
the object's twist ``xi`` from the tracked poses, support ``j`` slides along
``u_j = v(r_j) / |v(r_j)|`` and its friction, ``-w_j u_j``, has the moment
``a_j = -(r_j - c) x u_j`` per unit weight about ``c``.  Every tracked sample of every push
gives a row ``a``, and the weights solve

    min_w  sum (a w)^2 + lambda |w|^2   subject to  w >= 0,  sum w = 1

(the paper's QP; qpsolvers with piqp), or Lynch's LP ``min sum |a w|`` (scipy's HiGHS).  The
centre of friction ``sum w_j r_j`` is the CoM for a uniform mu_g; the weights times
``mu_g m g`` are the ``mu_g N_j`` the mechanics core takes.  Everything is in the object frame,
SI units.

One module: the hypothesised supports, the twists from tracked poses, the rows, both solvers,
the checks of a push and the scale form one estimate, and every part is tested against the
others' exact quasi-static model (:func:`synthetic_push`).
"""

from dataclasses import dataclass, field
import math
import time

import numpy as np
import qpsolvers
from scipy.optimize import linprog
from tecpush_ros.core.geometry import cross2, perp, se2_apply, se2_compose, se2_inverse
from tecpush_ros.core.mechanics import ground_resultant, twist_about
from tecpush_ros.core.pusher import finger_centres

# lambda, relative to the mean diagonal of a^T a: the smallest-norm weights among equal fits
REGULARISATION = 1e-6
WINDOW = 5   # [samples] each side of the local slope fit (0.6 s at 16.7 Hz)


class EstimationError(ValueError):
    """Pushes that cannot give an estimate; the message says why."""


def support_grid(polygon, n=15, inset=0.0):
    """
    Hypothesised support points ``(k, 2)``: an ``n x n`` grid over the footprint's bounds.

    Points inside the polygon by at least ``inset`` [m] are kept (all ``n * n`` for a
    rectangle and ``inset`` 0: the grid spans the bounds edge to edge).

    >>> from tecpush_ros.core.geometry import Polygon
    >>> sq = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])
    >>> g = support_grid(sq, 3)
    >>> len(g), g.min(axis=0).tolist(), g.max(axis=0).tolist()
    (9, [-0.1, -0.1], [0.1, 0.1])
    """
    v = polygon.vertices
    xs = np.linspace(v[:, 0].min(), v[:, 0].max(), int(n))
    ys = np.linspace(v[:, 1].min(), v[:, 1].max(), int(n))
    g = np.array([[x, y] for y in ys for x in xs])
    return g[polygon.signed_distance(g) <= -float(inset) + 1e-12]


def body_twists(stamps, poses, window=WINDOW):
    """
    Object-frame twists ``(k, 3)`` at the middle samples of tracked planar poses ``(m, 3)``.

    The least-squares slope of x, y and the (unwrapped) yaw against the stamps over the
    ``window`` samples on each side of each sample (the derivative of a local straight-line
    fit, a Savitzky-Golay filter of order 1 on the actual stamps: a lost frame only widens the
    span); the velocity of the origin is turned into the object frame at the middle sample.
    Over ``2 window + 1`` samples its noise is ``sqrt(3 / (window (window + 1) (2 window + 1)))``
    of one pose's noise per sample period, against ``1 / (sqrt(2) window)`` for the central
    difference of the end samples: 2.2 times lower in variance at the default 5 (measured on
    the loop's recorded pushes: the CoM estimate 0.8-1.3 mm off instead of 0.9-3.1 mm).
    Returns ``(stamps (k,), twists)``.

    >>> t = np.arange(5) * 0.1
    >>> p = np.c_[0.01 * t, np.zeros(5), 0.2 * t]     # 1 cm/s along x, 0.2 rad/s
    >>> # at t = 0.1 s the yaw is 0.02 rad: (0.01 cos 0.02, -0.01 sin 0.02) in the object frame
    >>> ts, tw = body_twists(t, p, 1)
    >>> ts.round(6).tolist(), tw[0].round(6).tolist()
    ([0.1, 0.2, 0.3], [0.009998, -0.0002, 0.2])
    """
    t = np.asarray(stamps, dtype=float)
    p = np.array(poses, dtype=float)
    window = int(window)
    if window < 1:
        raise EstimationError(f'a finite-difference window of {window} samples: at least 1')
    if len(t) != len(p) or len(t) < 2 * window + 1:
        raise EstimationError(f'{len(t)} tracked poses: at least {2 * window + 1} are needed')
    if np.any(np.diff(t) <= 0):
        raise EstimationError('tracked poses are not in time order')
    p[:, 2] = np.unwrap(p[:, 2])
    k = np.arange(window, len(t) - window)
    idx = k[:, None] + np.arange(-window, window + 1)[None]              # (k, 2 window + 1)
    tc = t[idx] - t[idx].mean(axis=1, keepdims=True)
    pc = p[idx] - p[idx].mean(axis=1, keepdims=True)
    v = np.einsum('kw,kwj->kj', tc, pc) / np.sum(tc * tc, axis=1)[:, None]
    yaw = p[k, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    vb = np.c_[c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2]]
    return t[k], vb


def sliding_directions(points, twists, still=1e-9):
    """
    Return the unit sliding directions ``(k, n, 2)`` of ``points`` ``(n, 2)`` under ``twists``.

    ``twists`` ``(k, 3)``, object frame; a point at the rotation centre (slower than ``still``
    times the fastest) gets ``(0, 0)``.  The ground's friction on a unit-weight support is
    minus its direction.

    >>> sliding_directions([[0.0, 0.0], [0.1, 0.0]], [0.0, 0.0, 1.0])[0].tolist()
    [[0.0, 0.0], [0.0, 1.0]]
    """
    r = np.asarray(points, dtype=float)
    xi = np.asarray(twists, dtype=float).reshape(-1, 3)
    v = xi[:, None, :2] + xi[:, None, 2:3] * perp(r)[None]           # (k, n, 2)
    speed = np.linalg.norm(v, axis=2)
    vmax = speed.max(axis=1, keepdims=True)
    if np.any(vmax <= 0):
        raise EstimationError('a sample with no motion: the object did not move')
    return np.where(speed[..., None] > still * vmax[..., None],
                    v / np.maximum(speed, 1e-300)[..., None], 0.0)


def moment_rows(points, twists, contacts, still=1e-9):
    """
    Rows ``(k, n)``: the moment about each sample's contact of unit friction at every point.

    ``points`` ``(n, 2)``; ``twists`` ``(k, 3)`` object-frame twists; ``contacts`` ``(k, 2)``
    (or ``(2,)``) contact points, object frame.  A point at the rotation centre contributes 0.
    Moments per unit weight [m] (friction of unit magnitude times its arm).

    Turning about the origin, a support at ``(0.1, 0)`` slides along ``+y``; its friction,
    ``-y``, has the moment ``-0.1`` about the origin and ``+0.1`` about ``(0.2, 0)``:

    >>> moment_rows([[0.1, 0.0]], [0.0, 0.0, 1.0], [0.0, 0.0]).tolist()
    [[-0.1]]
    >>> moment_rows([[0.1, 0.0]], [0.0, 0.0, 1.0], [0.2, 0.0]).tolist()
    [[0.1]]
    """
    r = np.asarray(points, dtype=float)
    u = sliding_directions(r, twists, still)
    c = np.broadcast_to(np.asarray(contacts, dtype=float), (len(u), 2))
    return -cross2(r[None] - c[:, None], u)


def cone_rows(points, twists, normal, mu_p):
    """
    Rows ``G`` ``(2 k, n)`` with ``G w <= 0`` iff the pushing force is in the pusher's cone.

    Quasi-static: the pusher's force is minus the ground's, ``sum_j w_j u_j``, and sticks in
    the cone of half-angle ``atan(mu_p)`` about the inward ``normal`` ``(2,)`` (object frame)
    when ``|t . f| <= mu_p n . f`` (``t`` the tangent).  One pair of rows per sample.
    """
    u = sliding_directions(points, twists)
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    t = perp(n)
    fn, ft = u @ n, u @ t                                              # (k, n)
    return np.vstack([ft - float(mu_p) * fn, -ft - float(mu_p) * fn])


@dataclass
class Push:
    """
    One single-contact push, as tracked.

    ``stamps`` ``(m,)`` [s], tracked object ``poses`` ``(m, 3)`` (table frame), and the contact
    point ``contacts`` ``(m, 2)`` (or ``(2,)``) in the object frame at each sample; ``normal``
    ``(2,)`` the contact's inward normal (object frame); ``forces`` ``(m,)`` [N] the magnitude
    of the pusher's measured force at each sample, where a force signal exists; ``edge``
    ``(2, 2)`` the ends of the pushed edge (object frame), where known; ``distance`` [m] the
    length the pusher planned, where known.
    """

    stamps: np.ndarray
    poses: np.ndarray
    contacts: np.ndarray
    normal: np.ndarray = None
    forces: np.ndarray = None
    edge: np.ndarray = None
    distance: float = None


@dataclass
class Estimate:
    """Weights ``(n,)`` summing to 1 on ``points`` ``(n, 2)``, and what the fit left."""

    points: np.ndarray
    weights: np.ndarray
    method: str
    solve_ms: float
    residuals: list = field(default_factory=list)   # RMS moment per push [m]

    @property
    def com(self):
        """Centre of friction ``(2,)`` [m]: the CoM for a uniform mu_g."""
        return self.weights @ self.points

    def scaled(self, mu_g_weight):
        """Return the ``mu_g N_j`` [N] for the total ``mu_g m g`` [N]."""
        return self.weights * float(mu_g_weight)


MIN_SPEED = 2e-4   # [m/s] samples whose fastest support moves slower carry no direction
MAX_SEPARATION = 2e-3   # [m] the finger's largest travel off its edge (sub-mm in the sim)


def check_contact(push, max_separation=MAX_SEPARATION):
    """
    Raise :class:`EstimationError` when the push's finger lost its edge; else the slide [m].

    The contact point (object frame) may slide along the edge (a point contact's ground
    wrench has no moment about it either way, and a sliding force is still in the friction
    cone), but not come off it: not more than ``max_separation`` [m] out along the outward
    normal (the finger left the edge), and not past the ends of ``push.edge`` (when given).
    Returns the largest slide along the edge from where the contact started.
    """
    c = np.asarray(push.contacts, dtype=float)
    if c.ndim != 2 or push.normal is None or len(c) < 2:
        return 0.0
    n = np.asarray(push.normal, dtype=float) / np.linalg.norm(push.normal)
    d = c - c[0]
    off = float(np.max(-(d @ n)))
    if off > max_separation:
        raise EstimationError(f'the finger came {1e3 * off:.1f} mm off the edge (bound '
                              f'{1e3 * max_separation:.1f} mm): contact lost')
    if push.edge is not None:
        a, b = np.asarray(push.edge, dtype=float)
        u = (c - a) @ (b - a) / float((b - a) @ (b - a))
        if np.min(u) < 0.0 or np.max(u) > 1.0:
            raise EstimationError('the contact slid off the end of its edge: a slipping '
                                  'contact past a vertex')
    return float(np.max(np.abs(d @ perp(n))))


def push_samples(push, points, window=WINDOW, max_gap=0.5, min_speed=MIN_SPEED):
    """
    Return the samples of one push that carry a direction: ``(index, twists, contacts)``.

    ``index`` ``(k,)`` into the push's arrays, ``twists`` ``(k, 3)``, ``contacts`` ``(k, 2)``
    (or the push's ``(2,)``).
    Samples in which no support moves faster than ``min_speed`` [m/s] (the push's start and
    the hold after it) are left out: their sliding directions are noise.  Errors for
    tracking gaps over ``max_gap`` [s] and for a push without motion.
    """
    t = np.asarray(push.stamps, dtype=float)
    if len(t) > 1 and np.max(np.diff(t)) > max_gap:
        raise EstimationError(f'a gap of {np.max(np.diff(t)):.2f} s in the tracked poses '
                              f'(bound {max_gap:.2f} s)')
    _, tw = body_twists(t, push.poses, window)
    idx = np.arange(window, len(t) - window)
    c = np.asarray(push.contacts, dtype=float)
    r = np.asarray(points, dtype=float)
    reach = float(np.max(np.linalg.norm(r, axis=1))) if len(r) else 0.0
    moving = np.linalg.norm(tw[:, :2], axis=1) + np.abs(tw[:, 2]) * reach > min_speed
    if not np.any(moving):
        raise EstimationError('a push in which the object did not move')
    return idx[moving], tw[moving], (c[idx[moving]] if c.ndim == 2 else c)


def push_rows(push, points, window=WINDOW, max_gap=0.5, min_speed=MIN_SPEED):
    """Rows of one push (see :func:`moment_rows` and :func:`push_samples`)."""
    _, tw, c = push_samples(push, points, window, max_gap, min_speed)
    return moment_rows(points, tw, c)


def check_identifiable(pushes, tol=1e-3):
    """
    Raise :class:`EstimationError` for pushes that cannot identify a distribution.

    Fewer than three pushes; all contacts on one line; all push lines (contact, normal)
    through one point (within ``tol`` [m]).
    """
    if len(pushes) < 3:
        raise EstimationError(f'{len(pushes)} pushes: at least 3 are needed (the routine '
                              'makes 8)')
    cs = np.array([np.asarray(p.contacts, float).reshape(-1, 2).mean(axis=0) for p in pushes])
    d = cs - cs.mean(axis=0)
    if np.linalg.svd(d, compute_uv=False)[-1] < tol * math.sqrt(len(cs)):
        raise EstimationError('all contact points lie on one line: the distribution along '
                              'it cannot be identified')
    ns = [p.normal for p in pushes]
    if all(n is not None for n in ns):
        n = np.array([np.asarray(v, float) / np.linalg.norm(v) for v in ns])
        # a common point x of all lines: (x - c_i) x n_i = 0, least squares
        A = np.c_[-n[:, 1], n[:, 0]]
        b = cross2(cs, n) * -1.0
        x, *_ = np.linalg.lstsq(A, -b, rcond=None)
        if np.max(np.abs(cross2(x - cs, n))) < tol:
            raise EstimationError('all pushes point through one point: every distribution '
                                  'with its centre there fits them')


def push_terms(points, push, window=WINDOW, max_gap=0.5, mu_p=None):
    """
    One push's part of the fit: ``(rows (k, n), rows.T @ rows (n, n), cone rows or None)``.

    :func:`estimate_weights` stacks them; a bootstrap that draws the same push again reuses
    them (the QP's matrix is the sum of its pushes' Gram matrices, each as often as drawn).
    """
    pts = np.asarray(points, dtype=float)
    _, tw, c = push_samples(push, pts, window, max_gap)
    rows = moment_rows(pts, tw, c)
    cone = None if mu_p is None else cone_rows(pts, tw, push.normal, mu_p)
    return rows, rows.T @ rows, cone


def estimate_weights(points, pushes, method='qp', regularisation=REGULARISATION, window=WINDOW,
                     max_gap=0.5, time_limit=5.0, mu_p=None, max_separation=MAX_SEPARATION,
                     terms=None):
    """
    Fit support weights to single-contact pushes; return an :class:`Estimate`.

    ``method`` ``qp`` (the paper's: qpsolvers with piqp) or ``lp`` (Lynch's minimum absolute
    moment: scipy's HiGHS).  ``time_limit`` [s] bounds the solver in wall-clock time (the LP
    on the 225-point grid takes 0.1-0.3 s here; 1 s was once exceeded on two overloaded
    cores, so 5 s by default).  With ``mu_p`` (the
    pusher's friction coefficient) every sample's pushing force is also kept inside the
    pusher's friction cone (:func:`cone_rows`; the pushes must have normals): the contacts
    stuck or slid on the cone's edge, so the true distribution satisfies it.  A push whose
    finger came off its edge (by more than ``max_separation`` [m], or past a vertex) is
    refused (:func:`check_contact`).  ``terms``: each push's :func:`push_terms` (with the
    same ``window``, ``max_gap`` and ``mu_p``), when already computed.

    Exact recovery on pushes made by the model itself (:func:`quasi_static_twist`):

    >>> from tecpush_ros.core.geometry import Polygon
    >>> sq = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])
    >>> pts = support_grid(sq, 3)
    >>> w = np.zeros(9); w[[0, 2, 6, 8]] = [0.1, 0.2, 0.3, 0.4]     # corner feet
    >>> pushes = [synthetic_push(pts, w, cp, n) for cp, n in (
    ...     ((0.05, -0.1), (0, 1)), ((0.1, 0.04), (-1, 0)), ((-0.03, 0.1), (0, -1)),
    ...     ((-0.1, -0.06), (1, 0)), ((-0.1, 0.05), (1, 0)))]
    >>> e = estimate_weights(pts, pushes, regularisation=0.0)
    >>> np.round(e.weights, 4).tolist() == w.round(4).tolist()
    True
    """
    check_identifiable(pushes)
    for k, p in enumerate(pushes):
        try:
            check_contact(p, max_separation)
        except EstimationError as e:
            raise EstimationError(f'push {k + 1}: {e}') from None
    pts = np.asarray(points, dtype=float)
    if mu_p is not None and (not (math.isfinite(mu_p) and mu_p >= 0)
                             or any(p.normal is None for p in pushes)):
        raise EstimationError('the friction-cone constraint needs mu_p >= 0 and every '
                              "push's normal")
    if terms is None:
        terms = [push_terms(pts, p, window, max_gap, mu_p) for p in pushes]
    rows = [t[0] for t in terms]
    n = len(pts)
    G = None if mu_p is None else np.vstack([t[2] for t in terms])
    t0 = time.perf_counter()
    if method == 'qp':
        P = sum(t[1] for t in terms)
        P = (P + float(regularisation) * np.trace(P) / n * np.eye(n)) / (np.trace(P) / n)
        P = 0.5 * (P + P.T)      # scaled to a unit mean diagonal: the tolerances mean the same
        try:
            w = qpsolvers.solve_qp(P, np.zeros(n), G=G, h=None if G is None else np.zeros(len(G)),
                                   A=np.ones((1, n)), b=np.ones(1),
                                   lb=np.zeros(n), solver='piqp', max_iter=500,
                                   eps_abs=1e-10, eps_rel=1e-10,
                                   time_limit=float(time_limit))
        except Exception as e:   # noqa: B902 - the solver's own errors vary by version
            raise EstimationError(f'the QP solver failed: {e}') from None
        if w is None:
            raise EstimationError('the QP solver found no solution (or hit its time limit)')
    elif method == 'lp':
        A = np.vstack(rows)
        k = len(A)
        c = np.r_[np.zeros(n), np.ones(k)]
        A_ub = np.block([[A, -np.eye(k)], [-A, -np.eye(k)]])
        if G is not None:
            A_ub = np.vstack([A_ub, np.c_[G, np.zeros((len(G), k))]])
        res = linprog(c, A_ub=A_ub, b_ub=np.zeros(len(A_ub)),
                      A_eq=np.r_[np.ones(n), np.zeros(k)][None], b_eq=[1.0],
                      bounds=[(0, None)] * (n + k), method='highs',
                      options={'time_limit': float(time_limit)})
        if res.status != 0:
            raise EstimationError(f'the LP solver failed: {res.message}')
        w = res.x[:n]
    else:
        raise EstimationError(f'method must be qp or lp, not {method!r}')
    ms = 1e3 * (time.perf_counter() - t0)
    w = np.clip(np.asarray(w, dtype=float), 0.0, None)
    w /= w.sum()
    res = [float(np.sqrt(np.mean((r @ w) ** 2))) for r in rows]
    return Estimate(pts, w, method, ms, res)


BOOTSTRAP_DRAWS = 4   # draws tried per sample kept before the bootstrap gives up


def bootstrap_weights(points, pushes, samples=16, seed=0, **kwargs):
    """
    Weights ``(samples, n)`` on ``points`` ``(n, 2)`` fitted to resampled pushes.

    The estimate's uncertainty as a set of plausible support distributions: each sample is
    :func:`estimate_weights` (``kwargs`` go to it) on ``len(pushes)`` pushes drawn from
    ``pushes`` with replacement (``seed``).  A draw whose pushes cannot identify the weights
    (:func:`check_identifiable`) or that the solver fails is drawn again, up to
    ``BOOTSTRAP_DRAWS`` times ``samples`` draws in all (then an :class:`EstimationError`).
    The selector ranks configurations by their worst sticking margin over the point estimate
    and these (:func:`~tecpush_ros.core.tec.evaluate_robust`).

    On eight pushes the model made itself (corner feet, CoM ``(0.02, 0.04)``) most draws
    recover the CoM; a draw that repeats pushes and leaves out the informative ones is fitted
    to a different distribution, which is the spread the selector guards against:

    >>> from tecpush_ros.core.geometry import Polygon
    >>> sq = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])
    >>> pts = support_grid(sq, 3)
    >>> w = np.zeros(9); w[[0, 2, 6, 8]] = [0.1, 0.2, 0.3, 0.4]
    >>> pushes = [synthetic_push(pts, w, cp, n) for cp, n in (
    ...     ((0.05, -0.1), (0, 1)), ((0.1, 0.04), (-1, 0)), ((-0.03, 0.1), (0, -1)),
    ...     ((-0.1, -0.06), (1, 0)), ((-0.1, 0.05), (1, 0)), ((0.1, -0.05), (-1, 0)),
    ...     ((0.06, 0.1), (0, -1)), ((-0.05, -0.1), (0, 1)))]
    >>> ws = bootstrap_weights(pts, pushes, samples=8, seed=0)
    >>> ws.shape, int(np.sum(np.abs(ws @ pts - w @ pts).max(axis=1) < 1e-4))
    ((8, 9), 7)
    """
    pushes = list(pushes)
    samples = int(samples)
    if samples < 1 or not pushes:
        raise EstimationError('the bootstrap needs samples >= 1 and at least one push')
    rng = np.random.default_rng(seed)
    out, last = [], None
    args = {k: kwargs[k] for k in ('window', 'max_gap', 'mu_p') if k in kwargs}
    terms = {}         # each push's part of the fit, made once however often it is drawn
    for _ in range(BOOTSTRAP_DRAWS * samples):
        pick = rng.integers(len(pushes), size=len(pushes))
        try:
            for i in set(pick.tolist()) - set(terms):
                terms[i] = push_terms(points, pushes[i], **args)
            out.append(estimate_weights(points, [pushes[i] for i in pick],
                                        terms=[terms[i] for i in pick], **kwargs).weights)
        except EstimationError as e:
            last = e
            continue
        if len(out) == samples:
            return np.array(out)
    raise EstimationError(f'the bootstrap kept {len(out)} of {samples} samples in '
                          f'{BOOTSTRAP_DRAWS * samples} draws (last: {last})')


def quasi_static_twist(points, weights, contact, normal, iters=200):
    """
    Return the twist ``(3,)`` of a quasi-static sticking push (object frame, unit contact speed).

    The contact point moves along ``normal``, so the rotation centre is on the line through it
    perpendicular to ``normal``; the centre where the friction of ``weights`` on ``points`` has
    no moment about the contact is found by bisection (``s = tan`` of an angle spans the
    whole line, translation included).
    """
    c = np.asarray(contact, dtype=float)
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    t = perp(n)

    def twist(phi):
        if abs(math.cos(phi)) < 1e-12:     # translation along n
            return np.array([n[0], n[1], 0.0])
        # centre at c + s t, s = tan(phi); the contact's velocity w perp(c - centre) is
        # -w s perp(t) = w s n (perp(perp(n)) = -n): unit speed along n for w = 1 / s
        s = math.tan(phi)
        w = 1.0 / s
        ctr = c + s * t
        return np.array([w * ctr[1], -w * ctr[0], w])

    def moment(phi):
        return float((moment_rows(points, twist(phi), c) @ weights)[0])
    lo, hi = 1e-9, math.pi - 1e-9          # phi in (0, pi): s from +inf through 0 to -inf
    f_lo = moment(lo)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        f = moment(mid)
        if (f > 0) == (f_lo > 0):
            lo, f_lo = mid, f
        else:
            hi = mid
    return twist(0.5 * (lo + hi))


def synthetic_push(points, weights, contact, normal, distance=0.05, steps=60):
    """Make a :class:`Push` by the model: quasi-static, sticking, ``steps`` poses over it."""
    c = np.asarray(contact, dtype=float)
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    pose = np.zeros(3)
    poses, contacts = [pose.copy()], [c]
    # the body twist is the same at every step (the contact and its normal are fixed in the
    # object frame): its exact motion over one step, composed ``steps`` times
    step = tuple(se2_exp(quasi_static_twist(points, weights, c, n) * (distance / steps)))
    for _ in range(steps):
        pose = np.array(se2_compose(tuple(pose), step))
        poses.append(pose.copy())
        contacts.append(c)
    return Push(np.arange(steps + 1) * 0.06, np.array(poses), np.array(contacts), n)


def se2_exp(xi):
    """
    Return the planar pose ``(x, y, yaw)`` the body twist ``xi`` ``(3,)`` reaches in unit time.

    >>> np.round(se2_exp((0.0, 1.0, math.pi / 2)), 6).tolist()     # a quarter circle
    [-0.63662, 0.63662, 1.570796]
    """
    vx, vy, w = (float(v) for v in xi)
    if abs(w) < 1e-12:
        return np.array([vx, vy, 0.0])
    s, c = math.sin(w), math.cos(w)
    return np.array([(s * vx - (1 - c) * vy) / w, ((1 - c) * vx + s * vy) / w, w])


def perimeter_contacts(polygon, n=8, margin=0.01, edges=False):
    """
    ``n`` contact points ``(n, 2)`` spaced uniformly along the perimeter and their inward normals.

    Starting half a spacing from vertex 0; a point closer than ``margin`` [m] to a vertex is
    moved along its edge to ``margin`` (the finger must sit on one edge).  With ``edges``, the
    ends ``(n, 2, 2)`` of each point's edge as a third result.
    """
    L = polygon.edge_lengths
    s_all = (np.arange(n) + 0.5) * L.sum() / n
    pts, normals, ends = [], [], []
    v = polygon.vertices
    for s in s_all:
        i = int(np.searchsorted(np.cumsum(L), s, side='right'))
        i = min(i, polygon.n - 1)
        u = s - (np.cumsum(L)[i] - L[i])
        u = min(max(u, margin), L[i] - margin)
        pts.append(polygon.point_on_edge(i, u))
        normals.append(polygon.inward_normals[i])
        ends.append([v[i], v[(i + 1) % len(v)]])
    if edges:
        return np.array(pts), np.array(normals), np.array(ends)
    return np.array(pts), np.array(normals)


def push_wrenches(polygon, points, normals):
    """
    Return the unit planar wrench ``(m, 3)`` of each push line: ``(n, (p - c) x n / R)``.

    A straight push along the inward normal ``n`` at ``p`` probes the ground's limit surface
    in the direction of that wrench (about the centroid ``c``, the moment scaled by the
    circumradius ``R``); pushes whose wrenches span the three directions evenly give the fit
    rows that constrain every part of the support distribution.

    >>> from tecpush_ros.core.geometry import Polygon
    >>> sq = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])
    >>> push_wrenches(sq, [[0.1, 0.05]], [[-1.0, 0.0]]).round(4).tolist()   # 0.05 / 0.1414
    [[-1.0, 0.0, 0.3536]]
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    n = np.asarray(normals, dtype=float).reshape(-1, 2)
    r = p - polygon.centroid
    return np.c_[n, (r[:, 0] * n[:, 1] - r[:, 1] * n[:, 0]) / polygon.circumradius]


def wrench_condition(polygon, points, normals):
    """
    Return the condition number of the pushes' wrench matrix ``W^T W`` (3 x 3; inf: singular).

    The pushes' lines of action, :func:`push_wrenches`: 1 is an even spread over the three
    wrench directions, a large number pushes that leave one (a moment, a direction) unprobed.
    """
    w = push_wrenches(polygon, points, normals)
    ev = np.linalg.eigvalsh(w.T @ w)
    return float('inf') if ev[0] <= 1e-12 * max(ev[-1], 1e-300) else float(ev[-1] / ev[0])


@dataclass
class PushSites:
    """
    Push sites of the estimation routine: the first ``n`` in turn, then the spares.

    ``points`` ``(m, 2)`` contacts, ``normals`` ``(m, 2)`` inward, ``edges`` ``(m, 2, 2)`` the
    ends of each site's edge, ``edge_index`` ``(m,)`` (object frame); ``condition``: the
    :func:`wrench_condition` of the first ``n``.  A push whose contact slides off its edge is
    replaced by the next spare.
    """

    points: np.ndarray
    normals: np.ndarray
    edges: np.ndarray
    edge_index: np.ndarray
    n: int
    condition: float


def estimation_sites(polygon, n=8, finger_radius=0.01, margin=0.005, spacing=0.002,
                     min_sites=3):
    """
    Choose the routine's push sites from the polygon: on edges that hold the finger, spread out.

    A site is ``finger_radius + margin`` [m] or more from both ends of its edge (the finger,
    ``finger_radius`` wide each side of its contact, sits on one edge with ``margin`` left for
    the contact to slide); an edge shorter than twice that has no site.  The paper's sites are
    ``n`` spaced uniformly along the perimeter: each is kept where it holds the finger, else
    moved to the nearest place along the perimeter that does (candidates every ``spacing``
    [m]), at least ``finger_radius`` from the sites before it, so on an object whose edges are
    all long the sites are the paper's.  Where fewer fit, the routine pushes fewer (at least
    ``min_sites``).  The spares follow, ordered greedily by how much each adds to the
    determinant of the sites' wrench matrix (:func:`push_wrenches`, D-optimal), as far apart.
    Returns :class:`PushSites`; :class:`EstimationError` when fewer than ``min_sites`` fit.

    >>> from tecpush_ros.core.geometry import Polygon
    >>> tri = Polygon([[0.0, 0.0], [0.2, 0.0], [0.012, 0.015]])    # edge 2 is 19 mm long
    >>> s = estimation_sites(tri, 4, 0.01, 0.005)
    >>> sorted(set(s.edge_index[:s.n].tolist())), s.n, round(s.condition, 1) < 1e3
    ([0, 1], 4, True)
    """
    L = polygon.edge_lengths
    start = np.r_[0.0, np.cumsum(L)[:-1]]
    total = float(L.sum())
    clear = float(finger_radius) + float(margin)
    gap = float(finger_radius)
    cand = []          # (arc length, edge, position along the edge)
    for i, li in enumerate(L):
        if li < 2.0 * clear:
            continue
        k = max(1, int(math.floor((li - 2.0 * clear) / spacing)) + 1)
        for u in np.linspace(clear, li - clear, k) if k > 1 else [0.5 * li]:
            cand.append((start[i] + float(u), i, float(u)))
    for target in (np.arange(n) + 0.5) * total / n:      # the paper's sites, where they fit
        i = min(int(np.searchsorted(np.cumsum(L), target, side='right')), polygon.n - 1)
        u = float(target - start[i])
        if L[i] >= 2.0 * clear and clear <= u <= L[i] - clear:
            cand.append((float(target), i, u))

    def along(a, b):
        d = abs(a - b) % total
        return min(d, total - d)

    arc = np.array([c[0] for c in cand]) if cand else np.zeros(0)
    chosen = []
    for target in (np.arange(n) + 0.5) * total / n:
        order = np.argsort([along(a, target) for a in arc])
        pick = next((int(j) for j in order
                     if all(along(arc[j], arc[c]) >= gap - 1e-9 for c in chosen)), None)
        if pick is not None:
            chosen.append(pick)
    if len(chosen) < min_sites:
        raise EstimationError(f'only {len(chosen)} push sites fit on the object (at least '
                              f'{min_sites}: the finger {1e3 * clear:.0f} mm from the ends of '
                              'an edge)')
    v = polygon.vertices

    def site(j):
        _, i, u = cand[j]
        return (polygon.point_on_edge(i, u), polygon.inward_normals[i],
                [v[i], v[(i + 1) % len(v)]], i)

    pts, nrm, edg, idx = (list(x) for x in zip(*(site(j) for j in chosen)))
    w = push_wrenches(polygon, pts, nrm)
    M = w.T @ w + 1e-6 * np.eye(3)
    used = list(chosen)
    while True:
        ok = [j for j in range(len(cand))
              if all(along(arc[j], arc[c]) >= gap - 1e-9 for c in used)]
        if not ok:
            break
        phi = push_wrenches(polygon, [site(j)[0] for j in ok], [site(j)[1] for j in ok])
        j = ok[int(np.argmax(np.einsum('ki,ij,kj->k', phi, np.linalg.inv(M), phi)))]
        p, nn, e, i = site(j)
        pts.append(p)
        nrm.append(nn)
        edg.append(e)
        idx.append(i)
        f = push_wrenches(polygon, [p], [nn])[0]
        M += np.outer(f, f)
        used.append(j)
    m = len(chosen)
    return PushSites(np.array(pts), np.array(nrm), np.array(edg), np.array(idx), m,
                     wrench_condition(polygon, pts[:m], nrm[:m]))


#: How many times more a push refused for want of a fresh object pose is asked for.
NO_POSE_RETRIES = 3


class PushQueue:
    """
    The routine's pushes in turn: the sites of :class:`PushSites`, then a spare for each failure.

    Iterating gives ``(k, point, normal, edge)``; :meth:`done` says how push ``k`` went: with a
    ``reason`` it is discarded (its contact slid off the edge, its plan was refused) and the
    next spare site is pushed at the end.  ``log`` names each push's site, length and whether
    it was used.

    >>> from tecpush_ros.core.geometry import Polygon
    >>> sq = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])
    >>> q = PushQueue(estimation_sites(sq, 4))
    >>> for k, *_ in q:
    ...     q.done(k, 0.05, 'the contact slid off the end of its edge' if k == 1 else None)
    >>> [(e['site'], e['used']) for e in q.log], q.used
    ([(0, True), (1, False), (2, True), (3, True), (4, True)], 4)
    """

    def __init__(self, sites):
        """Queue the first ``sites.n`` sites; the rest are the spares."""
        self.sites = sites
        self._todo = list(range(sites.n))
        self._spare = list(range(sites.n, len(sites.points)))
        self._waits = 0
        self.log = []
        self.reacquired = []     # each time the tracker was asked to find the object again

    def __iter__(self):
        """Yield ``(k, point, normal, edge)`` of each push to make."""
        while self._todo:
            k = self._todo.pop(0)
            s = self.sites
            yield k, s.points[k], s.normals[k], s.edges[k]

    def done(self, k, distance, reason=None):
        """Record push ``k`` of ``distance`` [m]; with a ``reason`` it failed: a spare follows."""
        self._waits = 0
        self.log.append({'site': int(k), 'edge': int(self.sites.edge_index[k]),
                         'contact': [round(float(v), 4) for v in self.sites.points[k]],
                         'distance': float(distance), 'used': reason is None,
                         'reason': reason})
        if reason is not None and self._spare:
            self._todo.append(self._spare.pop(0))

    def refused(self, k, distance, reason, no_pose=False, retries=NO_POSE_RETRIES):
        """
        Record that push ``k``'s plan was refused; return ``'again'`` or ``'spare'``.

        With ``no_pose`` (no fresh object pose to plan from: the tracker lost the object between
        pushes) the same site comes next once more, up to ``retries`` times in a row; else the
        site is discarded for a spare (:meth:`done` with the ``reason``).
        """
        if no_pose and self._waits < retries:
            self._waits += 1
            self._todo.insert(0, int(k))
            return 'again'
        self.done(k, distance, reason)
        return 'spare'

    @property
    def used(self):
        """Return the number of pushes used so far."""
        return sum(e['used'] for e in self.log)


def contacts_from_fingers(poses, fingers, normal, finger_radius):
    """
    Contact points ``(m, 2)`` in the object frame from the pushing finger's axis ``(m, 2)``.

    The finger's centre, mapped into the object frame at each tracked pose, plus its radius
    along the inward ``normal`` (object frame): where it touches the edge.
    """
    out = []
    for p, f in zip(np.asarray(poses, float), np.asarray(fingers, float)):
        out.append(se2_apply(se2_inverse(tuple(p)), f[None])[0])
    return np.array(out) + float(finger_radius) * np.asarray(normal, float)


def pushing_finger(object_xy, fingers):
    """
    Return 0 or 1: the finger of ``fingers`` ``(k, 2, 2)`` that pushes the object at ``(k, 2)``.

    The front finger of a straight push (the other one is a stroke behind it, further out along
    the normal): the nearer to the object's origin over the push.

    >>> pushing_finger([[0.0, 0.0]], [[[0.0, -0.17], [0.0, -0.07]]])   # finger 2 in front
    1
    """
    d = np.linalg.norm(np.asarray(fingers, float) - np.asarray(object_xy, float)[:, None], axis=2)
    return int(np.argmin(d.mean(axis=0)))


def push_from_records(poses, tcp, strokes, normal, finger_radius, t0, t1, forces=None,
                      edge=None):
    """
    Make the :class:`Push` of one straight push from what was recorded while it ran.

    ``poses`` ``(m, 4)`` rows ``(t, x, y, yaw)`` of the tracked object (table frame); ``tcp``
    ``(k, 4)`` rows ``(t, x, y, yaw)`` of the top-down TCP; ``strokes`` ``(j, 2)`` rows
    ``(t, stroke)`` [m]; ``forces`` ``(i, 2)`` rows ``(t, |F|)`` [N] of the pusher's measured
    force, or ``None``.  The samples between ``t0`` and ``t1`` [s] are kept; the TCP, stroke
    and force are interpolated at their stamps; the pushing finger is the front one
    (:func:`pushing_finger`: finger 1 or 2, as the plan chose), touching the
    edge its ``finger_radius`` [m] along the inward ``normal`` (object frame); ``edge``
    ``(2, 2)``, the pushed edge's ends, goes into the push.  The node and the offline
    estimate from a bag both build their pushes here.
    """
    p = np.asarray(poses, dtype=float).reshape(-1, 4)
    p = p[(p[:, 0] >= t0) & (p[:, 0] <= t1)]
    tcp = np.asarray(tcp, dtype=float).reshape(-1, 4)
    st = np.asarray(strokes, dtype=float).reshape(-1, 2)
    if len(tcp) < 2 or len(st) < 1:
        raise EstimationError('no pusher pose or gripper stroke recorded during the push')
    if len(p) < 5:
        raise EstimationError(f'only {len(p)} object poses during the push: tracking lost?')
    ts = p[:, 0]
    x = np.interp(ts, tcp[:, 0], tcp[:, 1])
    y = np.interp(ts, tcp[:, 0], tcp[:, 2])
    yaw = np.interp(ts, tcp[:, 0], np.unwrap(tcp[:, 3]))
    stroke = np.interp(ts, st[:, 0], st[:, 1])
    both = finger_centres(np.c_[x, y, yaw], stroke)
    f1 = both[:, pushing_finger(p[:, 1:3], both)]
    contacts = contacts_from_fingers(p[:, 1:], f1, normal, finger_radius)
    mags = None
    if forces is not None and len(forces):
        f = np.asarray(forces, dtype=float).reshape(-1, 2)
        mags = np.interp(ts, f[:, 0], f[:, 1])
    return Push(ts, p[:, 1:], contacts, np.asarray(normal, dtype=float), mags,
                None if edge is None else np.asarray(edge, dtype=float))


def push_step(contact, push, duration):
    """
    Return the JSON-ready summary of one push: its planned contact, poses, duration, slide.

    ``slide_mm``: the contact's largest slide along its edge [mm] (:func:`check_contact`;
    ``null`` when the finger came off the edge).
    """
    try:
        slide = round(1e3 * check_contact(push, float('inf')), 2)
    except EstimationError:
        slide = None
    return {'contact': [round(float(v), 4) for v in contact], 'poses': len(push.stamps),
            'duration': duration, 'slide_mm': slide}


def force_scale(estimate, pushes, window=WINDOW, max_gap=0.5):
    """
    Return ``(mu_g m g [N], relative RMS misfit)`` from the pushes' measured forces.

    Quasi-static, the pusher's force is minus the ground's: ``mu_g m g |sum_j w_j u_j|`` at
    every sample, with the estimate's weights ``w`` (summing to 1).  The scale is the least
    squares fit of the measured magnitudes (pushes without ``forces`` are skipped); ``None``
    when no push has them.
    """
    pred, meas = [], []
    for p in pushes:
        if p.forces is None:
            continue
        idx, tw, _ = push_samples(p, estimate.points, window, max_gap)
        u = sliding_directions(estimate.points, tw)
        pred.append(np.linalg.norm(np.einsum('kni,n->ki', u, estimate.weights), axis=1))
        meas.append(np.asarray(p.forces, dtype=float)[idx])
    if not pred:
        return None
    a, b = np.concatenate(pred), np.concatenate(meas)
    ok = np.isfinite(b)
    if not np.any(ok) or float(a[ok] @ a[ok]) <= 0:
        return None
    s = float(a[ok] @ b[ok] / (a[ok] @ a[ok]))
    misfit = float(np.sqrt(np.mean((s * a[ok] - b[ok]) ** 2)) / max(s, 1e-300))
    return s, misfit


def force_tare(samples, t_end, window=0.5, min_samples=3):
    """
    Return a force sensor's tare: the mean planar force ``(2,)`` [N] just before ``t_end``.

    ``samples``: ``(k, 3)`` rows ``(t [s], fx, fy)`` read with nothing touching the tool (the
    gripper parked before the routine); those in ``(t_end - window, t_end]`` are averaged.
    ``None`` with fewer than ``min_samples`` there (no force signal).

    >>> force_tare([[0.0, 9.0, 9.0], [0.6, 0.2, -0.1], [0.8, 0.4, -0.1], [1.0, 0.3, -0.1]],
    ...            1.0).round(3).tolist()
    [0.3, -0.1]
    """
    f = np.asarray(samples, dtype=float).reshape(-1, 3)
    f = f[(f[:, 0] > t_end - window) & (f[:, 0] <= t_end)]
    if len(f) < min_samples:
        return None
    return f[:, 1:].mean(axis=0)


def force_magnitudes(samples, tare=None):
    """
    Return ``(k, 2)`` rows ``(t, |F - tare|)`` [s, N] of planar force ``samples`` ``(k, 3)``.

    >>> force_magnitudes([[1.0, 3.3, 3.9]], (0.3, -0.1)).tolist()
    [[1.0, 5.0]]
    """
    f = np.asarray(samples, dtype=float).reshape(-1, 3)
    d = f[:, 1:] - (np.zeros(2) if tare is None else np.asarray(tare, dtype=float))
    return np.c_[f[:, 0], np.hypot(d[:, 0], d[:, 1])]


SCALE_SOURCES = ('auto', 'force', 'parameter')


@dataclass
class Fit:
    """
    The routine's result: the :class:`Estimate`, its scale, and ``l_g`` for the goal.

    ``mu_g_weight`` [N] is ``mu_g m g`` (the weights times it are the ``mu_g N_j``), from the
    measured force (``scale_source`` ``force``, with its relative ``scale_misfit``) or the
    parameter (``parameter``); ``l_g`` the estimated ground resultant's line for the goal
    (object frame), ``None`` without a goal; ``samples`` ``(B, n)`` the bootstrap's weights on
    the estimate's points (:func:`bootstrap_weights`), ``None`` without one (with
    ``bootstrap_error`` saying why, where one was asked for and failed).
    """

    estimate: Estimate
    mu_g_weight: float
    scale_source: str
    scale_misfit: float = None
    l_g: object = None
    samples: np.ndarray = None
    bootstrap_error: str = None

    def distributions(self):
        """
        Return the uncertainty set: ``[(points (k, 2), mu_g N_j (k,)) ...]``, point estimate first.

        Then one per bootstrap sample (each keeps its supports of weight > 1e-6), scaled by
        the same ``mu_g_weight``; only the point estimate without a bootstrap.
        """
        return [self.supports] + [self._kept(w) for w in
                                  ([] if self.samples is None else self.samples)]

    def _kept(self, weights):
        """Return the points of ``weights`` ``(n,)`` over 1e-6 and their ``mu_g N_j`` [N]."""
        keep = weights > 1e-6
        return self.estimate.points[keep], weights[keep] * float(self.mu_g_weight)

    @property
    def supports(self):
        """Return the supports ``(k, 2)`` and their ``mu_g N_j`` ``(k,)`` [N], weight > 1e-6."""
        return self._kept(self.estimate.weights)

    def resultant(self, centre, omega=1.0):
        """
        Return the estimated :class:`~tecpush_ros.core.mechanics.GroundResultant` [N, N m].

        For a rotation about ``centre`` ``(2,)`` [m] (object frame) at ``omega`` [rad/s] (its
        sign matters); ``.l_g()`` is its line.
        """
        e = self.estimate
        return ground_resultant(e.points, e.scaled(self.mu_g_weight),
                                twist_about(np.asarray(centre, dtype=float), float(omega)))

    def summary(self):
        """Return a JSON-ready dict: CoM [m], supports, solve time, residuals [mm], scale, l_g."""
        e = self.estimate
        out = {'method': e.method, 'com': [round(float(v), 6) for v in e.com],
               'supports': int(np.sum(e.weights > 1e-6)), 'solve_ms': round(e.solve_ms, 2),
               'residuals_mm': [round(1e3 * r, 4) for r in e.residuals],
               'mu_g_weight': round(float(self.mu_g_weight), 5),
               'scale_source': self.scale_source,
               'scale_misfit': None if self.scale_misfit is None else round(self.scale_misfit,
                                                                            4)}
        if self.samples is not None:
            coms = self.samples @ e.points
            out['bootstrap'] = {'samples': int(len(coms)), 'com_spread_mm': round(
                1e3 * float(np.max(np.hypot(*(coms - e.com).T))), 3)}
        elif self.bootstrap_error is not None:
            out['bootstrap'] = {'samples': 0, 'error': self.bootstrap_error}
        if self.l_g is not None:
            out['l_g'] = {'point': [round(float(v), 6) for v in self.l_g.point],
                          'direction': [round(float(v), 6) for v in self.l_g.direction]}
        return out


def fit_pushes(polygon, pushes, grid=15, method='qp', regularisation=REGULARISATION, window=WINDOW,
               max_gap=0.5, time_limit=5.0, mu_p=None, mu_g_weight=1.0, scale='auto',
               centre=None, angle=None, max_separation=MAX_SEPARATION, bootstrap=0,
               bootstrap_seed=0):
    """
    Fit the routine's pushes on a ``grid x grid`` support grid; return a :class:`Fit`.

    ``scale``: ``force`` takes ``mu_g m g`` from the pushes' measured forces
    (:func:`force_scale`; an error without them), ``parameter`` takes ``mu_g_weight`` [N],
    ``auto`` the force where the pushes have one, else the parameter.  With the goal's
    rotation ``centre`` ``(2,)`` (object frame) and signed ``angle`` [rad], ``l_g`` for it.
    With ``bootstrap`` ``> 0`` that many :func:`bootstrap_weights` samples (``bootstrap_seed``)
    are kept as ``samples`` (a bootstrap that fails leaves the estimate without them and says
    why in ``bootstrap_error``).  The ``friction_estimator`` node and ``estimate_friction BAG``
    both fit here.
    """
    if scale not in SCALE_SOURCES:
        raise EstimationError(f'scale must be one of {SCALE_SOURCES}, not {scale!r}')
    points = support_grid(polygon, grid)
    e = estimate_weights(points, pushes, method, regularisation, window, max_gap, time_limit,
                         mu_p, max_separation)
    fitted = force_scale(e, pushes, window, max_gap) if scale != 'parameter' else None
    if scale == 'force' and fitted is None:
        raise EstimationError('scale is force, but no force was measured during the pushes')
    if fitted is not None:
        fit = Fit(e, fitted[0], 'force', fitted[1])
    else:
        fit = Fit(e, float(mu_g_weight), 'parameter')
    if centre is not None and angle:
        fit.l_g = fit.resultant(centre, math.copysign(1.0, float(angle))).l_g()
    if bootstrap:
        try:
            fit.samples = bootstrap_weights(points, pushes, bootstrap, bootstrap_seed,
                                            method=method, regularisation=regularisation,
                                            window=window, max_gap=max_gap,
                                            time_limit=time_limit, mu_p=mu_p,
                                            max_separation=max_separation)
        except EstimationError as e:     # the point estimate stands without its set
            fit.bootstrap_error = str(e)
    return fit


def fit_from_parameters(polygon, pushes, params):
    """
    Call :func:`fit_pushes` with a dict of the ``friction_estimator``'s parameters.

    Keys ``grid``, ``method``, ``regularisation``, ``window``, ``max_gap``, ``time_limit``,
    ``cone.enabled``, ``cone.mu_p``, ``mu_g_weight``, ``scale.source``,
    ``goal.rotation_centre``, ``goal.angle``, ``max_separation``, ``bootstrap.samples`` and
    ``bootstrap.seed`` (the last three optional): what the node sends with every push, so that
    the offline estimate from a bag fits with the same values.
    """
    p = params
    return fit_pushes(polygon, pushes, p['grid'], p['method'], p['regularisation'], p['window'],
                      p['max_gap'], p['time_limit'],
                      p['cone.mu_p'] if p['cone.enabled'] else None, p['mu_g_weight'],
                      p['scale.source'], p['goal.rotation_centre'], p['goal.angle'],
                      p.get('max_separation', MAX_SEPARATION), p.get('bootstrap.samples', 0),
                      p.get('bootstrap.seed', 0))
