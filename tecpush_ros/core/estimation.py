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
"""

from dataclasses import dataclass, field
import math
import time

import numpy as np
import qpsolvers
from scipy.optimize import linprog
from tecpush_ros.core.geometry import cross2, perp, se2_apply, se2_compose, se2_inverse

# lambda, relative to the mean diagonal of a^T a: the smallest-norm weights among equal fits
REGULARISATION = 1e-6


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


def body_twists(stamps, poses, window=2):
    """
    Object-frame twists ``(k, 3)`` at the middle samples of tracked planar poses ``(m, 3)``.

    A central difference over ``window`` samples on each side, divided by the stamps' span
    (so a lost frame, a missing sample, only widens the span); the velocity of the origin is
    turned into the object frame at the middle sample.  Returns ``(stamps (k,), twists)``.

    >>> t = np.arange(5) * 0.1
    >>> p = np.c_[0.01 * t, np.zeros(5), 0.2 * t]     # 1 cm/s along x, 0.2 rad/s
    >>> # at t = 0.1 s the yaw is 0.02 rad: (0.01 cos 0.02, -0.01 sin 0.02) in the object frame
    >>> ts, tw = body_twists(t, p, 1)
    >>> ts.round(6).tolist(), tw[0].round(6).tolist()
    ([0.1, 0.2, 0.3], [0.009998, -0.0002, 0.2])
    """
    t = np.asarray(stamps, dtype=float)
    p = np.asarray(poses, dtype=float)
    if len(t) != len(p) or len(t) < 2 * window + 1:
        raise EstimationError(f'{len(t)} tracked poses: at least {2 * window + 1} are needed')
    k = np.arange(window, len(t) - window)
    dt = t[k + window] - t[k - window]
    if np.any(dt <= 0):
        raise EstimationError('tracked poses are not in time order')
    d = p[k + window] - p[k - window]
    d[:, 2] = np.arctan2(np.sin(d[:, 2]), np.cos(d[:, 2]))
    v = d / dt[:, None]
    yaw = p[k, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    vb = np.c_[c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2]]
    return t[k], vb


def moment_rows(points, twists, contacts, still=1e-9):
    """
    Rows ``(k, n)``: the moment about each sample's contact of unit friction at every point.

    ``points`` ``(n, 2)``; ``twists`` ``(k, 3)`` object-frame twists; ``contacts`` ``(k, 2)``
    (or ``(2,)``) contact points, object frame.  A point at the rotation centre contributes 0.
    Each row is divided by the largest support speed of its sample times a length (so that
    rows of slow and fast samples weigh alike): moments per unit weight and per metre.
    """
    r = np.asarray(points, dtype=float)
    xi = np.asarray(twists, dtype=float).reshape(-1, 3)
    c = np.broadcast_to(np.asarray(contacts, dtype=float), (len(xi), 2))
    v = xi[:, None, :2] + xi[:, None, 2:3] * perp(r)[None]           # (k, n, 2)
    speed = np.linalg.norm(v, axis=2)
    vmax = speed.max(axis=1, keepdims=True)
    if np.any(vmax <= 0):
        raise EstimationError('a sample with no motion: the object did not move')
    u = np.where(speed[..., None] > still * vmax[..., None], v / np.maximum(speed, 1e-300)[
        ..., None], 0.0)
    return -cross2(r[None] - c[:, None], u)


@dataclass
class Push:
    """
    One single-contact push, as tracked.

    ``stamps`` ``(m,)`` [s], tracked object ``poses`` ``(m, 3)`` (table frame), and the contact
    point ``contacts`` ``(m, 2)`` (or ``(2,)``) in the object frame at each sample; ``normal``
    ``(2,)`` the contact's inward normal (object frame).
    """

    stamps: np.ndarray
    poses: np.ndarray
    contacts: np.ndarray
    normal: np.ndarray = None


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


def push_rows(push, points, window=2, max_gap=0.5, min_speed=MIN_SPEED):
    """
    Rows of one push (see :func:`moment_rows`); errors for tracking gaps and no motion.

    Samples in which no support moves faster than ``min_speed`` [m/s] (the push's start and
    the hold after it) are left out: their sliding directions are noise.
    """
    t = np.asarray(push.stamps, dtype=float)
    if len(t) > 1 and np.max(np.diff(t)) > max_gap:
        raise EstimationError(f'a gap of {np.max(np.diff(t)):.2f} s in the tracked poses '
                              f'(bound {max_gap:.2f} s)')
    ts, tw = body_twists(t, push.poses, window)
    c = np.asarray(push.contacts, dtype=float)
    if c.ndim == 2:
        c = c[window:len(c) - window]
    r = np.asarray(points, dtype=float)
    reach = float(np.max(np.linalg.norm(r, axis=1))) if len(r) else 0.0
    moving = np.linalg.norm(tw[:, :2], axis=1) + np.abs(tw[:, 2]) * reach > min_speed
    if not np.any(moving):
        raise EstimationError('a push in which the object did not move')
    return moment_rows(points, tw[moving], c[moving] if c.ndim == 2 else c)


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


def estimate_weights(points, pushes, method='qp', regularisation=REGULARISATION, window=2,
                     max_gap=0.5, time_limit=1.0):
    """
    Fit support weights to single-contact pushes; return an :class:`Estimate`.

    ``method`` ``qp`` (the paper's: qpsolvers with piqp) or ``lp`` (Lynch's minimum absolute
    moment: scipy's HiGHS).  ``time_limit`` [s] bounds the solver.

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
    pts = np.asarray(points, dtype=float)
    rows = [push_rows(p, pts, window, max_gap) for p in pushes]
    A = np.vstack(rows)
    n = len(pts)
    t0 = time.perf_counter()
    if method == 'qp':
        P = A.T @ A
        P = (P + float(regularisation) * np.trace(P) / n * np.eye(n)) / (np.trace(P) / n)
        P = 0.5 * (P + P.T)      # scaled to a unit mean diagonal: the tolerances mean the same
        try:
            w = qpsolvers.solve_qp(P, np.zeros(n), A=np.ones((1, n)), b=np.ones(1),
                                   lb=np.zeros(n), solver='piqp', max_iter=500,
                                   eps_abs=1e-10, eps_rel=1e-10,
                                   time_limit=float(time_limit))
        except Exception as e:   # noqa: B902 - the solver's own errors vary by version
            raise EstimationError(f'the QP solver failed: {e}') from None
        if w is None:
            raise EstimationError('the QP solver found no solution (or hit its time limit)')
    elif method == 'lp':
        k = len(A)
        c = np.r_[np.zeros(n), np.ones(k)]
        A_ub = np.block([[A, -np.eye(k)], [-A, -np.eye(k)]])
        res = linprog(c, A_ub=A_ub, b_ub=np.zeros(2 * k),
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
    ds = distance / steps
    for _ in range(steps):
        pose = np.array(se2_compose(tuple(pose), se2_exp(
            quasi_static_twist(points, weights, c, n) * ds)))     # the step's exact motion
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


def perimeter_contacts(polygon, n=8, margin=0.01):
    """
    ``n`` contact points ``(n, 2)`` spaced uniformly along the perimeter and their inward normals.

    Starting half a spacing from vertex 0; a point closer than ``margin`` [m] to a vertex is
    moved along its edge to ``margin`` (the finger must sit on one edge).
    """
    L = polygon.edge_lengths
    s_all = (np.arange(n) + 0.5) * L.sum() / n
    pts, normals = [], []
    for s in s_all:
        i = int(np.searchsorted(np.cumsum(L), s, side='right'))
        i = min(i, polygon.n - 1)
        u = s - (np.cumsum(L)[i] - L[i])
        u = min(max(u, margin), L[i] - margin)
        pts.append(polygon.point_on_edge(i, u))
        normals.append(polygon.inward_normals[i])
    return np.array(pts), np.array(normals)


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
