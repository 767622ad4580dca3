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
Gripper paths of a TEC push (paper, III-A): a rigid rotation of the TCP about a fixed centre.

Poses are planar ``(x, y, yaw)`` in one frame (the table's), SI units and radians.  The
``pusher`` node streams these; the simulator's trial runner (:mod:`tecpush_ros.bench.inprocess`)
drives the world with them.
"""

import math

import numpy as np

from tecpush_ros.core.geometry import se2_apply


def rotate_pose(pose, centre, angle):
    """
    Return the planar pose ``pose`` ``(3,)`` turned by ``angle`` [rad] about ``centre`` ``(2,)``.

    >>> np.round(rotate_pose((1.0, 0.0, 0.0), (0.0, 0.0), math.pi / 2), 12).tolist()
    [0.0, 1.0, 1.570796326795]
    """
    c = np.asarray(centre, dtype=float)
    xy = se2_apply((0.0, 0.0, float(angle)), (np.asarray(pose[:2], dtype=float) - c)[None])[0]
    return np.array([xy[0] + c[0], xy[1] + c[1], float(pose[2]) + float(angle)])


def circular_path(start, centre, angle, speed, time_step, reach=None):
    """
    Return TCP poses ``(k, 3)`` every ``time_step`` [s] of a rotation about ``centre``.

    The pose ``start`` ``(3,)`` turns by ``angle`` [rad] about ``centre`` ``(2,)`` at constant
    angular speed, chosen so that a point ``reach`` [m] from the centre (default: the start's
    distance) moves at ``speed`` [m/s]; the last pose is the exact end pose.

    A quarter turn of a TCP 1 m from the centre at 1 m/s takes pi/2 s:

    >>> path = circular_path((1.0, 0.0, 0.0), (0.0, 0.0), math.pi / 2, 1.0, 0.5)
    >>> len(path), np.round(path[-1], 12).tolist()
    (4, [0.0, 1.0, 1.570796326795])
    """
    if not (speed > 0 and time_step > 0):
        raise ValueError('speed and time_step must be positive')
    r = float(np.linalg.norm(np.asarray(start[:2], dtype=float) - np.asarray(centre, float)))
    reach = r if reach is None else float(reach)
    if reach <= 0:
        raise ValueError('the start is at the rotation centre: give reach')
    duration = abs(float(angle)) * reach / float(speed)
    k = max(1, int(math.ceil(duration / float(time_step) - 1e-9)))
    fractions = np.minimum(np.arange(1, k + 1) * float(time_step) / duration, 1.0)
    return np.array([rotate_pose(start, centre, f * float(angle)) for f in fractions])


def reorientation_error(start, end, centre, angle):
    """
    Return ``(yaw error [rad], position error [m])`` of a re-orientation's outcome.

    The goal is the ``start`` pose ``(3,)`` (table frame) turned by ``angle`` [rad] about the
    rotation ``centre`` ``(2,)`` given in the object frame at ``start``; ``end`` ``(3,)`` is
    where the object was measured afterwards.

    A quarter turn about a centre 0.1 m to the object's right, ending 1 mm and 1 deg short:

    >>> goal = rotate_pose((0.5, 0.0, 0.0), (0.5, -0.1), math.pi / 2)
    >>> np.round(goal, 6).tolist()
    [0.4, -0.1, 1.570796]
    >>> yaw, pos = reorientation_error((0.5, 0.0, 0.0), (0.401, -0.1, math.radians(89.0)),
    ...                                (0.0, -0.1), math.pi / 2)
    >>> round(math.degrees(yaw), 6), round(1e3 * pos, 6)
    (-1.0, 1.0)
    """
    s = np.asarray(start, dtype=float)
    c = se2_apply(tuple(s), np.asarray(centre, dtype=float)[None])[0]
    goal = rotate_pose(s, c, angle)
    e = np.asarray(end, dtype=float)
    yaw = math.atan2(math.sin(e[2] - goal[2]), math.cos(e[2] - goal[2]))
    return yaw, float(np.hypot(*(e[:2] - goal[:2])))


def translation_before_rotation(pose, goal, centre):
    """
    Return the translation ``(2,)`` [m] after which a turn about ``centre`` reaches ``goal``.

    ``pose`` and ``goal`` ``(3,)`` are planar poses (table frame); ``centre`` ``(2,)`` is a
    rotation centre in the object frame.  Translated by the result (yaw unchanged) and then
    turned about ``centre`` by the yaw difference, the object is at ``goal``: the ZMTEP push
    that goes first when the goal's own fixed point admits no TEC configuration.

    Turning in place by 90 deg, by a quarter turn about a centre 0.1 m to the right instead:

    >>> d = translation_before_rotation((0.5, 0.0, 0.0), (0.5, 0.0, math.pi / 2), (0.0, -0.1))
    >>> np.round(d, 6).tolist()
    [0.1, 0.1]
    >>> # from (0.6, 0.1) the centre is at (0.6, 0.0): the quarter turn ends at the goal
    >>> np.round(rotate_pose((0.6, 0.1, 0.0), (0.6, 0.0), math.pi / 2), 6).tolist()
    [0.5, 0.0, 1.570796]
    """
    p, g = np.asarray(pose, dtype=float), np.asarray(goal, dtype=float)
    angle = math.atan2(math.sin(g[2] - p[2]), math.cos(g[2] - p[2]))
    # the translated pose t (yaw p[2]) turned about its centre lands at g: t = g turned back
    # about the centre where it sits in g's frame (the centre moves with the object)
    c_goal = se2_apply(tuple(g), np.asarray(centre, dtype=float)[None])[0]
    t = rotate_pose(g, c_goal, -angle)
    return t[:2] - p[:2]
