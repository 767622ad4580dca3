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
Quasi-static planar sliding: the ground resultant (F_f, M_f), its line l_g, support loads.

A planar twist is ``(vx, vy, w)``: the velocity [m/s] of the object-frame origin and the angular
velocity [rad/s].  Coulomb friction is rate independent, so only the twist's direction matters.
Support points ``r_i`` (``(n, 2)``, object frame, metres) carry weights ``w_i = mu_g N_i``
[N]: the magnitude of the friction force each one exerts while sliding (paper, eq. 1-2).
"""

from dataclasses import dataclass

import numpy as np

from tecpush_ros.core.geometry import cross2, Line, perp

GRAVITY = 9.80665


def twist_about(centre, omega=1.0):
    """
    Return the planar twist ``(3,)`` of a rotation at ``omega`` [rad/s] about ``centre``.

    >>> twist_about([0.0, -0.3], 1.0).round(6).tolist()
    [-0.3, 0.0, 1.0]
    """
    cx, cy = (float(v) for v in centre)
    if not np.isfinite([cx, cy, omega]).all() or omega == 0.0:
        raise ValueError('rotation centre must be finite and omega non-zero')
    return np.array([omega * cy, -omega * cx, float(omega)]) + 0.0


def translation_twist(direction):
    """Return the unit planar twist ``(3,)`` of a pure translation along ``direction``."""
    d = np.asarray(direction, dtype=float)
    n = np.linalg.norm(d)
    if not np.isfinite(n) or n == 0.0:
        raise ValueError('translation direction must be finite and non-zero')
    return np.array([d[0] / n, d[1] / n, 0.0])


def rotation_centre(twist):
    """Return the rotation centre ``(2,)`` of a twist, or ``None`` for a translation."""
    vx, vy, w = (float(v) for v in twist)
    if w == 0.0:
        return None
    return np.array([-vy / w, vx / w])


def point_velocities(twist, points):
    """Velocities ``(n, 2)`` of object points ``(n, 2)`` under ``twist``: ``v + w z x r``."""
    vx, vy, w = twist
    r = np.asarray(points, dtype=float)
    return np.array([vx, vy]) + w * perp(r)


@dataclass
class GroundResultant:
    """
    The ground resultant of the paper's eq. 1-2, about the object-frame origin.

    ``force`` ``(2,)`` [N] is F_f, ``moment`` [N m] is M_f, ``forces`` ``(n, 2)`` the friction
    force at each support, ``indeterminate`` ``(n,)`` marks supports at the rotation centre
    (not sliding: their friction is anywhere in the disc of radius ``w_i``; it is taken as zero,
    the limit of a regularised Coulomb law, and flagged).
    """

    force: np.ndarray
    moment: float
    forces: np.ndarray
    indeterminate: np.ndarray

    @property
    def required_wrench(self):
        """Return the ``(3,)`` wrench ``(Fx, Fy, M)`` the pusher must supply: ``-(F_f, M_f)``."""
        return -np.array([self.force[0], self.force[1], self.moment])

    def l_g(self, eps=1e-12):
        """
        Return the line of the ground resultant, directed along F_f; ``None`` for a pure moment.

        Its closest point to the origin, ``p0 = M_f (F_y, -F_x) / |F_f|^2``, satisfies
        ``p0 x F_f = M_f`` and lies at distance ``|M_f| / |F_f|`` (paper, III-A).
        """
        return l_g(self.force, self.moment, eps)


def ground_resultant(points, weights, twist, still_eps=1e-9):
    """
    Coulomb friction resultant ``(F_f, M_f)`` of supports sliding with ``twist``.

    ``f_i = -w_i v(r_i) / |v(r_i)|``; ``F_f = sum f_i`` (eq. 1); ``M_f = sum r_i x f_i`` (eq. 2),
    about the object-frame origin.  A support whose speed is below ``still_eps`` times the
    largest support speed is at the rotation centre: its friction is indeterminate, taken as
    zero and flagged in ``indeterminate`` (no division by zero).

    :param points: ``(n, 2)`` support points [m], object frame.
    :param weights: ``(n,)`` non-negative friction magnitudes ``mu_g N_i`` [N].
    :param twist: ``(3,)`` planar twist ``(vx, vy, w)``.
    :returns: :class:`GroundResultant`.

    Worked example (a 0.2 m square on four equal corner feet, ``w_i = 1`` N, turning
    counter-clockwise about ``(0, -0.3)``): F_f = (3.729139, 0) N, M_f = -0.153093 N m.

    >>> r = np.array([[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.1]])
    >>> g = ground_resultant(r, np.ones(4), twist_about([0.0, -0.3]))
    >>> g.force.round(6).tolist(), round(g.moment, 6)
    ([3.729139, 0.0], -0.153093)
    """
    r = np.asarray(points, dtype=float).reshape(-1, 2)
    w = np.asarray(weights, dtype=float).reshape(-1)
    if len(w) != len(r):
        raise ValueError(f'{len(r)} support points but {len(w)} weights')
    if not (np.isfinite(r).all() and np.isfinite(w).all()):
        raise ValueError('support points and weights must be finite')
    if np.any(w < 0):
        raise ValueError('support weights must be non-negative')
    v = point_velocities(twist, r)
    speed = np.linalg.norm(v, axis=1)
    vmax = float(speed.max()) if len(speed) else 0.0
    if vmax == 0.0:
        raise ValueError('the twist moves no support point')
    still = speed <= still_eps * vmax
    safe = np.where(still, 1.0, speed)
    f = np.where(still[:, None], 0.0, -w[:, None] * v / safe[:, None])
    force = f.sum(axis=0)
    moment = float(np.sum(cross2(r, f)))
    return GroundResultant(force=force, moment=moment, forces=f, indeterminate=still)


def l_g(force, moment, eps=1e-12):
    """
    Line of action of the planar force ``force`` ``(2,)`` with ``moment`` about the origin.

    :returns: :class:`Line` directed along ``force``, or ``None`` when ``|force| <= eps``
        (a pure moment: the line is at infinity).

    >>> line = l_g([3.729139, 0.0], -0.153093)
    >>> line.point.round(6).tolist(), line.direction.tolist()
    ([0.0, 0.041053], [1.0, 0.0])
    """
    f = np.asarray(force, dtype=float)
    n2 = float(f @ f)
    if n2 <= eps * eps:
        return None
    p0 = moment * np.array([f[1], -f[0]]) / n2
    return Line(point=p0 + 0.0, direction=f / np.sqrt(n2))


def centre_of_friction(points, weights):
    """Weighted mean ``(2,)`` of the supports: where l_g passes for any pure translation."""
    w = np.asarray(weights, dtype=float)
    return (np.asarray(points, dtype=float) * w[:, None]).sum(axis=0) / w.sum()


def support_loads(feet, com, mass, gravity=GRAVITY):
    """
    Return the normal loads [N] on rigid-body feet: the rigid plate on equal springs.

    The loads solve ``sum N_i = m g`` and ``sum N_i r_i = m g c`` with minimum norm, which is
    the exact answer for a rigid object on equally stiff feet (loads linear in position).

    :param feet: ``(n, 2)`` foot positions [m], ``n >= 3`` not collinear.
    :param com: ``(2,)`` centre of mass [m].
    :param mass: total mass [kg].
    :raises ValueError: when a load would be negative (the CoM is outside the region the feet
        can carry without tipping or lifting a foot).

    >>> support_loads([[1, 1], [-1, 1], [-1, -1], [1, -1]], [0, 0], 1.0, 4.0).tolist()
    [1.0, 1.0, 1.0, 1.0]
    """
    r = np.asarray(feet, dtype=float).reshape(-1, 2)
    if len(r) < 3:
        raise ValueError('at least three feet are needed')
    a = np.vstack([np.ones(len(r)), r[:, 0], r[:, 1]])
    if np.linalg.matrix_rank(a) < 3:
        raise ValueError('feet are collinear')
    c = np.asarray(com, dtype=float)
    b = mass * gravity * np.array([1.0, c[0], c[1]])
    loads = a.T @ np.linalg.solve(a @ a.T, b)
    if np.any(loads < -1e-9 * mass * gravity):
        raise ValueError('centre of mass too far out: a foot would lift off')
    return np.clip(loads, 0.0, None)
