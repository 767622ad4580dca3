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
Coulomb friction at the support points, applied by the simulator as an implicit impulse.

pybullet's own cone friction for four sliding feet missed the Coulomb sum by 20 % in force and
31 % in moment here (``bench sim``, ``pybullet_cone_friction``: each foot's friction is 5 deg off
in direction in the median), so the simulator turns the table's friction off and applies
Coulomb's law itself.  Each step its friction impulse takes the object's planar velocity
from ``a`` to ``a``'s image under one step ``h`` of friction at maximum dissipation (backward
Euler; ``a`` is the velocity the step would end with without friction, see
:class:`tecpush_ros.sim.world.SimWorld`):

    q = argmin_q  1/2 (q - a)^T M (q - a) + h sum_i w_i |J_i q|

with ``q = (vx, vy, wz)`` the centre-of-mass twist (world axes), ``M = diag(m, m, I_z)``,
``J_i q`` the velocity of support ``i`` and ``w_i = mu_g N_i`` its friction [N].  The impulse
``M (q - a)`` is exact Coulomb friction: supports slide with force ``w_i`` against their velocity,
and an object whose momentum friction can absorb within the step sticks (``q = 0`` exactly: the
smoothed solution is compared with rest on the exact objective), with no regularising speed and
no stiff damping to destabilise the step.  Newton's method needs a smooth objective, so ``|.|``
is smoothed by ``eps`` [m/s] (1e-10 by default); the smoothed minimiser is within
``h sum_i w_i eps`` of the exact minimum in objective, and a sliding object's feet are at most
``eps`` from where they belong (``step_load_creep`` measures no creep).
"""

import math

import numpy as np


def _solve_sym3(a, b, c, d, e, f, r0, r1, r2):
    """Solve ``[[a, b, c], [b, d, e], [c, e, f]] x = r`` (positive definite) by Cramer's rule."""
    A, B, C = d * f - e * e, c * e - b * f, b * e - c * d
    det = a * A + b * B + c * C
    D, E, F = a * f - c * c, b * c - a * e, a * d - b * b
    return ((A * r0 + B * r1 + C * r2) / det, (B * r0 + D * r1 + E * r2) / det,
            (C * r0 + E * r1 + F * r2) / det)


def implicit_coulomb(a, mass, h, offsets, weights, eps=1e-10, max_iter=60, guess=None):
    """
    Planar CoM twist ``(3,)`` after one step ``h`` [s] of Coulomb friction at the supports.

    ``a`` ``(3,)`` is the twist before friction (m/s, m/s, rad/s), ``mass`` ``(3,)`` is
    ``(m, m, I_z)`` [kg, kg, kg m^2], ``offsets`` ``(n, 2)`` [m] the supports relative to the
    CoM in world axes, ``weights`` ``(n,)`` [N] their friction ``mu_g N_i``.  Newton's method
    with backtracking on the smoothed convex objective, started from the better of ``a`` and
    rest (and ``guess``, the last step's answer, if given); plain floats, since a handful of
    supports is far below numpy's break-even.

    A 1 kg block with one support under its CoM (``w`` = 2 N) moving at 0.1 m/s loses
    ``w h / m`` = 0.02 m/s in ``h`` = 0.01 s, and at 0.01 m/s it stops:

    >>> m = np.array([1.0, 1.0, 0.01])
    >>> implicit_coulomb(np.array([0.1, 0, 0]), m, 0.01, np.zeros((1, 2)), np.array([2.0]))
    array([0.08, 0.  , 0.  ])
    >>> q = implicit_coulomb(np.array([0.01, 0, 0]), m, 0.01, np.zeros((1, 2)), np.array([2.0]))
    >>> bool(abs(q[0]) < 1e-6)
    True
    """
    a0, a1, a2 = (float(v) for v in a)
    m0, m1, m2 = (float(v) for v in mass)
    feet = [(float(x), float(y), float(h) * float(w))
            for (x, y), w in zip(np.asarray(offsets, dtype=float).reshape(-1, 2),
                                 np.asarray(weights, dtype=float)) if w > 0]
    if not feet:
        return np.array([a0, a1, a2])
    e2 = eps * eps

    def objective(q0, q1, q2, e2=e2):
        d0, d1, d2 = q0 - a0, q1 - a1, q2 - a2
        f = 0.5 * (m0 * d0 * d0 + m1 * d1 * d1 + m2 * d2 * d2)
        for x, y, hw in feet:
            u, v = q0 - q2 * y, q1 + q2 * x
            f += hw * math.sqrt(u * u + v * v + e2)
        return f

    starts = [(a0, a1, a2), (0.0, 0.0, 0.0)]
    if guess is not None:
        starts.append(tuple(float(v) for v in guess))
    q = min(starts, key=lambda z: objective(*z))
    f = objective(*q)
    for _ in range(max_iter):
        q0, q1, q2 = q
        # Gradient M (q - a) + sum_i h w_i J_i^T v_i / s_i and Hessian
        # M + sum_i h w_i J_i^T (I / s_i - v_i v_i^T / s_i^3) J_i, J_i = [[1, 0, -y], [0, 1, x]].
        g0, g1, g2 = m0 * (q0 - a0), m1 * (q1 - a1), m2 * (q2 - a2)
        h00, h01, h02, h11, h12, h22 = m0, 0.0, 0.0, m1, 0.0, m2
        for x, y, hw in feet:
            u, v = q0 - q2 * y, q1 + q2 * x
            s = math.sqrt(u * u + v * v + e2)
            c = hw / s
            g0 += c * u
            g1 += c * v
            g2 += c * (x * v - y * u)
            c3 = c / (s * s)
            caa, cab, cbb = c - c3 * u * u, -c3 * u * v, c - c3 * v * v
            h00 += caa
            h01 += cab
            h11 += cbb
            h02 += -caa * y + cab * x
            h12 += -cab * y + cbb * x
            h22 += caa * y * y - 2.0 * cab * x * y + cbb * x * x
        step = _solve_sym3(h00, h01, h02, h11, h12, h22, -g0, -g1, -g2)
        dec = -(g0 * step[0] + g1 * step[1] + g2 * step[2])
        if dec <= 1e-16 * max(f, 1e-30) or dec <= 1e-24:
            break
        t = 1.0
        while t > 1e-12:
            qn = (q0 + t * step[0], q1 + t * step[1], q2 + t * step[2])
            fn = objective(*qn)
            if fn <= f - 0.25 * t * dec:
                break
            t *= 0.5
        else:
            break
        q, f = qn, fn
    # Rest is the exact minimiser whenever friction can hold the object (the smoothed one is
    # within ~eps of it): compare the unsmoothed objectives, so that nothing creeps.
    if objective(0.0, 0.0, 0.0, 0.0) <= objective(*q, 0.0):
        return np.zeros(3)
    return np.array(q) + 0.0
