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
What both simulated worlds share about the gripper: its setpoints' checks and the finger slip.

:class:`~tecpush_ros.sim.world.SimWorld` (pybullet) and
:class:`~tecpush_ros.sim.mujoco_world.MujocoWorld` refuse the same setpoints with the same
words and measure slip the same way, each from its own engine's contacts.
"""

import math

import numpy as np
from tecpush_ros.core.scenario import WORKSPACE_XY


class SetpointRefused(ValueError):
    """A commanded setpoint outside the arm's workspace or the gripper's stroke."""


def scenario_workspace(scenario, z_range):
    """Return a scenario's TCP workspace ``((x_lo, x_hi), (y_lo, y_hi), (z_lo, z_hi))`` [m]."""
    ws = scenario.raw.get('workspace', {}) or {}
    return (tuple(ws.get('x', WORKSPACE_XY[0])), tuple(ws.get('y', WORKSPACE_XY[1])),
            tuple(z_range))


def check_setpoint(x, y, z, yaw, workspace):
    """
    Return the setpoint as an array ``(4,)``; :class:`SetpointRefused` if not finite or outside.

    >>> try:
    ...     check_setpoint(0.5, 0.0, 0.9, 0.0, ((0.2, 0.8), (-0.4, 0.4), (0.0, 0.5)))
    ... except SetpointRefused as e:
    ...     print(e)
    setpoint z = 0.900 m is outside the workspace [0.000, 0.500] m
    """
    vals = (x, y, z, yaw)
    if not all(math.isfinite(float(v)) for v in vals):
        raise SetpointRefused(f'setpoint {vals} is not finite')
    for name, v, (lo, hi) in zip('xyz', (x, y, z), workspace):
        if not lo <= v <= hi:
            raise SetpointRefused(f'setpoint {name} = {v:.3f} m is outside the workspace '
                                  f'[{lo:.3f}, {hi:.3f}] m')
    return np.array(vals, dtype=float)


def check_stroke(gripper, stroke):
    """Return ``stroke`` [m] as a float; :class:`SetpointRefused` outside the gripper's range."""
    g = gripper
    if not (math.isfinite(stroke) and g.effective_min_stroke <= stroke <= g.max_stroke):
        raise SetpointRefused(f'stroke {stroke} m is outside [{g.effective_min_stroke:.3f}, '
                              f'{g.max_stroke:.3f}] m')
    return float(stroke)


class SlipTracker:
    """
    Slip: how far each finger's axis has moved over the object since it touched it.

    >>> s = SlipTracker()
    >>> s.update([True, False], lambda: np.eye(4), lambda: np.array([[0.1, 0.0], [0.3, 0.0]]))
    >>> s.update([True, False], lambda: np.eye(4), lambda: np.array([[0.1, 0.002], [0.3, 0]]))
    >>> round(s.largest(), 6), s.in_contact()
    (0.002, [True, False])
    """

    def __init__(self):
        """Start with no finger in contact."""
        self.ref = [None, None]      # each touching finger's axis where it touched (object)
        self.slip = [0.0, 0.0]

    def update(self, touching, object_matrix, finger_centres):
        """
        Take one step's contacts: ``touching`` ``[bool, bool]``.

        ``object_matrix()`` (4x4 object frame in the table) and ``finger_centres()``
        ``(2, 2)`` (table) are called only while a finger touches or just left.
        """
        if not any(touching) and all(r is None for r in self.ref):
            return
        T = np.linalg.inv(object_matrix())
        centres = finger_centres()
        for j in (0, 1):
            if not touching[j]:
                self.ref[j] = None
                self.slip[j] = 0.0
                continue
            local = T[:2, :2] @ centres[j] + T[:2, 3]
            if self.ref[j] is None:
                self.ref[j] = local
            self.slip[j] = float(np.linalg.norm(local - self.ref[j]))

    def largest(self):
        """Largest slip [m] of a finger in contact since it touched (0 with no contact)."""
        return max(self.slip)

    def in_contact(self):
        """Which fingers touch the object."""
        return [r is not None for r in self.ref]
