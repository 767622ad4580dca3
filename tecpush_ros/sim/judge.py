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
What the MuJoCo and Drake judges share: the hand's commands, the object's inertia, the jaw.

:class:`JudgeWorld` is the part of the trial interface that does not depend on the engine: the
setpoints and their speed limits (the targets each engine's servos follow), the external loads
queued for a step, and the finger forces read from the engine's contacts, which a subclass
yields from ``_finger_contacts()`` as ``(j, point (3,), force of finger j + 1 on the object
(3,), normal force)`` [m, N, table frame].
"""

import math

import numpy as np
from tecpush_ros.core.geometry import wrap_angle
from tecpush_ros.sim.fingers import check_setpoint, check_stroke
from tecpush_ros.sim.world import polygon_inertia


def object_inertia(sc):
    """
    Return the object's ``(mass [kg], I_z [kg m^2] about its CoM, I_xy, CoM height [m])``.

    The footprint's prism from the feet's height to the top, with the lead blocks; ``I_xy``
    that of a thin plate about a horizontal axis plus the prism's height.
    """
    foot_h = float(sc.raw['object']['feet'].get('height', 0.004))
    top = float(sc.height)
    m = float(sc.total_mass)
    area, _, j_area = polygon_inertia(sc.polygon.vertices)
    com = np.asarray(sc.com, float)
    d_box = sc.polygon.centroid - com
    iz = sc.box_mass * (j_area / area + d_box @ d_box) + float(
        (sc.lead_masses * np.sum((sc.lead_positions - com) ** 2, axis=1)).sum())
    hz = top - foot_h
    return m, iz, iz / 2 + m * hz * hz / 12, 0.5 * (foot_h + top)


class JudgeWorld:
    """The engine-independent half of the MuJoCo and Drake worlds (module docstring)."""

    def park_pose(self):
        """Parked TCP ``(x, y, z, yaw)``: above the object's initial pose, clear of it."""
        x, y, _ = self.sc.initial_pose
        return (x, y, self.top_z + 0.06, 0.0)

    def _park(self):
        """Set the commands and targets to the parked pose and the open jaw."""
        park = self.park_pose()
        self._target = np.array(park, dtype=float)
        self._command = np.array(park, dtype=float)
        self._stroke_cmd = float(self.sc.gripper.max_stroke)
        self._stroke_target = self._stroke_cmd
        self._external, self._finger_load = [], None
        return park

    def command_tcp(self, x, y, z, yaw, stamp=None):
        """Set the TCP setpoint ``(x, y, z, yaw)``; ``SetpointRefused`` outside the workspace."""
        new = check_setpoint(x, y, z, yaw, self.workspace)
        new[3] = self._command[3] + wrap_angle(new[3] - self._command[3])     # unwrapped
        self._command = new

    def command_stroke(self, stroke):
        """Set the stroke [m]; raises :class:`SetpointRefused` outside the gripper's range."""
        self._stroke_cmd = check_stroke(self.sc.gripper, stroke)

    def _place(self, x, y, z, yaw, stroke):
        """Command and reach ``(x, y, z, yaw)`` and ``stroke`` at once (the targets)."""
        self.command_tcp(x, y, z, yaw)
        self._target = self._command.copy()
        if stroke is not None:
            self.command_stroke(stroke)
            self._stroke_target = float(stroke)

    def tcp_target(self):
        """Return the servos' TCP target ``(x, y, z, yaw)`` this step."""
        return tuple(float(v) for v in self._target)

    def _move_targets(self):
        """Move the servo targets toward the commands at the speed limits, one control step."""
        st, h = self.settings, self.settings.time_step
        self._before = np.r_[self._target, self._stroke_target]
        d = self._command[:3] - self._target[:3]
        n = float(np.linalg.norm(d))
        lim = st.max_speed * h
        self._target[:3] += d if n <= lim else d * (lim / n)
        dy = self._command[3] - self._target[3]
        self._target[3] += float(np.clip(dy, -st.max_angular_speed * h,
                                         st.max_angular_speed * h))
        ds = self._stroke_cmd - self._stroke_target
        lim_s = 2.0 * st.finger_speed * h
        self._stroke_target += float(np.clip(ds, -lim_s, lim_s))

    def _ramp(self, fraction):
        """
        Return the targets ``(x, y, z, yaw, stroke)`` ``fraction`` of this control step's move.

        The targets move once a control step (:meth:`_move_targets`) and the engine steps
        several times within it: each engine step's servo target is the straight line between
        the control step's two targets at its end, so that the hand follows a ramp, not a
        staircase (a staircase jolts the hand at the control rate: at 2 cm/s and 240 Hz a
        83 um jump a step, 8 N through a 1e5 N/m servo, against finger forces of 0.4-1.7 N;
        Drake's fingers slid 5-10 mm under it where they stuck without).

        >>> w = JudgeWorld()
        >>> w._before, w._target, w._stroke_target = np.zeros(5), np.ones(4), 2.0
        >>> w._ramp(0.25).tolist()
        [0.25, 0.25, 0.25, 0.25, 0.5]
        """
        end = np.r_[self._target, self._stroke_target]
        return self._before + (end - self._before) * float(fraction)

    def apply_external_wrench(self, force, point=None, torque=0.0):
        """
        Load the object during the next step only (as the pybullet world's).

        ``force`` ``(2,)`` or ``(3,)`` [N] at ``point`` ``(3,)`` [m] (table frame; the CoM if
        None), ``torque`` [N m] about the table's z.
        """
        f = np.zeros(3)
        f[:len(force)] = np.asarray(force, dtype=float)
        if not (np.all(np.isfinite(f)) and math.isfinite(torque)):
            raise ValueError(f'external load {force}, {point}, {torque} is not finite')
        self._external.append((f, None if point is None else np.asarray(point, float),
                               float(torque)))

    def push_finger(self, j, force, point):
        """Load finger ``j + 1`` with ``force`` ``(3,)`` [N] at ``point`` ``(3,)`` for a step."""
        self._finger_load = (int(j), np.asarray(force, float), np.asarray(point, float))

    def finger_contacts(self):
        """
        Return each finger's contact force on the object ``(2, 3)`` [N] and points, table frame.

        ``forces[j]`` is the sum over finger ``j + 1``'s contacts with the object of the force
        the finger exerts on it, from the engine's contact solve.
        """
        forces = np.zeros((2, 3))
        points = [[], []]
        for j, p, f, _ in self._finger_contacts():
            forces[j] += f
            points[j].append(np.asarray(p))
        return forces, points

    def jaw_forces(self):
        """
        Return the finger normal forces and the internal (squeeze) force along the jaw [N].

        ``normals`` ``(2,)``: each finger's force on the object along its contact normal
        (positive pushing); ``squeeze``: the force along the jaw common to both fingers (finger
        1's force along +jaw and finger 2's along -jaw, the smaller of the two when both push
        toward each other, else 0); ``along_jaw``: the net force along the jaw.
        """
        yaw = self.tcp_pose()[3]
        u = np.array([math.sin(yaw), -math.cos(yaw), 0.0])     # jaw: finger 1 -> finger 2
        forces, normals = np.zeros((2, 3)), np.zeros(2)
        for j, _, f, fn in self._finger_contacts():
            forces[j] += f
            normals[j] += fn
        a1, a2 = float(forces[0] @ u), float(forces[1] @ u)
        squeeze = min(a1, -a2) if a1 > 0 and a2 < 0 else 0.0
        return {'normals': normals, 'squeeze': squeeze, 'along_jaw': a1 + a2}

    def contact_wrench(self):
        """Total finger force ``(2,)`` [N] and moment [N m] about the object origin (table)."""
        origin = self.object_matrix()[:2, 3]
        total = np.zeros(3)
        for _, p, f, _ in self._finger_contacts(touching_only=False):
            r = np.asarray(p)[:2] - origin
            total += [f[0], f[1], r[0] * f[1] - r[1] * f[0]]
        return total

    def slip(self):
        """Largest slip [m] of a finger in contact since it touched (0 with no contact)."""
        return self._slips.largest()

    def fingers_in_contact(self):
        """Which fingers touch the object."""
        return self._slips.in_contact()
