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
3-D frames of the package (REP 103/105), by scipy's :class:`~scipy.spatial.transform.Rotation`.

The TCP frame is top-down, as ``tool0`` and ``panda_hand_tcp`` are when the hand points at the
table: z along the fingers toward the fingertips (straight down while pushing), y along the jaw
from finger 1 to finger 2, x completing a right-handed frame.  Its planar pose is
``(x, y, yaw)`` with ``yaw`` the heading of its x axis about the table's z axis, so

    R_table_tcp = Rz(yaw) Rx(pi)

and the jaw (finger 1 to finger 2) points along ``(sin yaw, -cos yaw)`` in the table plane.

>>> R = top_down_rotation(0.0)
>>> (R.round(12) + 0.0).tolist()    # x along table x, y along -table y, z down
[[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
>>> round(top_down_yaw(top_down_rotation(0.5)), 12)
0.5
"""

import math

import numpy as np
from scipy.spatial.transform import Rotation


class NotTopDown(ValueError):
    """A TCP orientation whose z axis is not straight down within the tolerance."""


def quaternion_matrix(quaternion):
    """3x3 rotation of an ``(x, y, z, w)`` quaternion (normalised; ValueError if zero)."""
    q = np.asarray(quaternion, dtype=float)
    n = float(np.linalg.norm(q))
    if q.shape != (4,) or not np.all(np.isfinite(q)) or n < 1e-9:
        raise ValueError('quaternion must be 4 finite numbers, not all zero')
    return Rotation.from_quat(q / n).as_matrix()


def matrix_quaternion(R):
    """``(x, y, z, w)`` quaternion of a 3x3 rotation matrix, ``w >= 0``."""
    q = Rotation.from_matrix(np.asarray(R, dtype=float)).as_quat()
    return q if q[3] >= 0 else -q


def yaw_rotation(yaw):
    """3x3 rotation by ``yaw`` [rad] about z."""
    return Rotation.from_euler('z', float(yaw)).as_matrix()


def planar_yaw(R, tilt_tolerance):
    """
    Yaw [rad] of a z-up frame's rotation ``R``; ValueError if its z axis is tilted.

    ``tilt_tolerance`` [rad] bounds the angle between the frame's z axis and the table's.
    """
    R = np.asarray(R, dtype=float)
    tilt = math.acos(float(np.clip(R[2, 2], -1.0, 1.0)))
    if tilt > tilt_tolerance:
        raise ValueError(f'orientation is tilted {math.degrees(tilt):.2f} deg out of the table '
                         'plane')
    return math.atan2(R[1, 0], R[0, 0])


def top_down_rotation(yaw):
    """3x3 rotation of the top-down TCP frame with heading ``yaw`` [rad]: ``Rz(yaw) Rx(pi)``."""
    return Rotation.from_euler('ZX', [float(yaw), math.pi]).as_matrix()


def tcp_quaternion(yaw):
    """
    Quaternion ``(x, y, z, w)`` of the top-down TCP with heading ``yaw`` [rad].

    ``Rz(yaw) Rx(pi)`` in closed form (the simulator needs it every step):

    >>> np.allclose(quaternion_matrix(tcp_quaternion(0.7)), top_down_rotation(0.7))
    True
    """
    return (math.cos(0.5 * yaw), math.sin(0.5 * yaw), 0.0, 0.0)


def top_down_yaw(R, tolerance=math.radians(1.0)):
    """
    Heading ``yaw`` [rad] of a top-down TCP rotation ``R`` (3x3).

    Raises :class:`NotTopDown` when the TCP z axis is more than ``tolerance`` [rad] from
    straight down, with the angle in the message.
    """
    R = np.asarray(R, dtype=float)
    off = math.acos(float(np.clip(-R[2, 2], -1.0, 1.0)))
    if not off <= tolerance:
        raise NotTopDown(f'TCP z axis is {math.degrees(off):.2f} deg from straight down '
                         f'(tolerance {math.degrees(tolerance):.2f} deg): only top-down '
                         'orientations, z along the fingers into the table, are accepted')
    return math.atan2(R[1, 0], R[0, 0])


def jaw_direction(yaw):
    """Return the unit vector ``(2,)`` from finger 1 to finger 2 of a top-down TCP's ``yaw``."""
    return np.array([math.sin(yaw), -math.cos(yaw)])


def planar_matrix(pose, z=0.0):
    """
    Return the 4x4 matrix of a planar pose ``(x, y, yaw)`` at height ``z`` (z axis up).

    >>> planar_matrix((1.0, 2.0, 0.0), 0.5)[:3, 3].tolist()
    [1.0, 2.0, 0.5]
    """
    T = np.eye(4)
    T[:3, :3] = yaw_rotation(pose[2])
    T[:3, 3] = (pose[0], pose[1], z)
    return T
