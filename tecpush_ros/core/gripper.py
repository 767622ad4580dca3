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
Parallel-jaw gripper used as a two-finger pusher.

Each finger is a vertical cylinder of radius ``finger_radius`` [m].  A finger touching an edge
at ``cp`` with inward normal ``n`` has its centre at ``cp - finger_radius * n``.  The stroke is
the distance between the two finger centres; the TCP is their midpoint.  The TCP frame is
top-down (:mod:`tecpush_ros.core.frames`): z along the fingers into the table, y the jaw axis
from finger 1 to finger 2 (the convention of the Franka and Robotiq hands), and its planar
``yaw`` the heading of its x axis, so the jaw points along ``(sin yaw, -cos yaw)``.

Why no finger-object collision test: a disc tangent to an edge of a convex polygon from outside
lies in that edge's outer half-plane, so it cannot overlap the polygon; and approaching along
the bisector ``n1 + n2`` keeps each disc in its own outer half-plane.  What can fail is the
stroke (beyond ``max_stroke``) and the fingers hitting each other near the shared vertex
(a stroke below ``min_stroke``).
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ParallelJawGripper:
    """Stroke limits [m] and finger radius [m] of a parallel-jaw gripper."""

    max_stroke: float = 0.14
    finger_radius: float = 0.01
    min_stroke: float = 0.0

    def __post_init__(self):
        """Validate the limits."""
        vals = (self.max_stroke, self.finger_radius, self.min_stroke)
        if np.any(np.isnan(vals)) or not np.all(np.isfinite(vals[1:])):
            raise ValueError('gripper limits must be numbers; finger radius, min stroke finite')
        if self.finger_radius < 0 or self.max_stroke <= 0:
            raise ValueError('gripper needs max_stroke > 0 and finger_radius >= 0')
        if self.effective_min_stroke > self.max_stroke:
            raise ValueError('gripper min_stroke (or 2 * finger_radius) exceeds max_stroke')

    @property
    def effective_min_stroke(self):
        """Smallest stroke [m] at which the fingers do not overlap."""
        return max(float(self.min_stroke), 2.0 * float(self.finger_radius))

    def finger_centres(self, cp, n):
        """Finger centres ``(..., 2)`` for contacts ``cp`` with inward normals ``n``."""
        return np.asarray(cp, dtype=float) - self.finger_radius * np.asarray(n, dtype=float)

    def stroke(self, cp1, n1, cp2, n2):
        """Stroke [m] for contact pairs (arrays broadcast)."""
        d = self.finger_centres(cp1, n1) - self.finger_centres(cp2, n2)
        return np.linalg.norm(d, axis=-1)

    def tcp_pose(self, cp1, n1, cp2, n2):
        """
        Top-down TCP pose ``(x, y, yaw)`` in the object frame for one contact pair.

        Finger 1 at ``(0, -0.11)``, finger 2 at ``(0.11, 0)``: the jaw points along
        ``(1, 1) / sqrt(2) = (sin yaw, -cos yaw)``, so ``yaw = 3 pi / 4``.

        >>> g = ParallelJawGripper(0.2, 0.01)
        >>> [round(v, 6) for v in g.tcp_pose([0, -0.1], [0, 1], [0.1, 0], [-1, 0])]
        [0.055, -0.055, 2.356194]
        """
        c1 = self.finger_centres(cp1, n1)
        c2 = self.finger_centres(cp2, n2)
        mid = 0.5 * (c1 + c2)
        d = c2 - c1
        yaw = float(np.arctan2(d[1], d[0]) + np.pi / 2)
        yaw = (yaw + np.pi) % (2 * np.pi) - np.pi
        return float(mid[0]), float(mid[1]), yaw
