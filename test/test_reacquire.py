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

"""A lost object found again: the footprint located in depth, the tracker registered anew."""

import math
import pathlib

import numpy as np
import pytest
from tecpush_ros.bench.observer import TrackedObserver
from tecpush_ros.core.camera import locate_footprint
from tecpush_ros.core.geometry import wrap_angle
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.sim.world import SimWorld

ROOT = pathlib.Path(__file__).resolve().parents[1]
SLIVER = ROOT / 'test' / 'data' / 'sliver.yaml'
DEFAULT = ROOT / 'config' / 'scenarios' / 'default.yaml'
# the wrist where bench family's trial 49 lost the sliver: at the push height, turned -87 deg
PUSH_VIEW = (0.466, 0.067, 0.005, -1.517)


def _world(path):
    sc = load_scenario(str(path))
    return sc, SimWorld(sc)


def _move_object(w, pose):
    """Put the object at ``pose`` (x, y, yaw) at rest, as if pushed while nobody watched."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    cx, cy = w.com
    w.p.resetBasePositionAndOrientation(
        w.obj, [x + c * cx - s * cy, y + s * cx + c * cy, w.com_z],
        w.p.getQuaternionFromEuler([0.0, 0.0, yaw]))
    w.p.resetBaseVelocity(w.obj, [0, 0, 0], [0, 0, 0])


def _error(pose, truth):
    return (1e3 * math.hypot(pose[0] - truth[0], pose[1] - truth[1]),
            math.degrees(abs(wrap_angle(pose[2] - truth[2]))))


@pytest.mark.parametrize('path, view', [(DEFAULT, None), (DEFAULT, PUSH_VIEW),
                                        (SLIVER, PUSH_VIEW), (SLIVER, (0.55, -0.05, 0.2, 0.7))])
def test_the_footprint_is_located_in_depth_where_the_renderer_put_it(path, view):
    """Against the simulator's truth, from a prior 36 mm and 23 deg off; a finger in view."""
    sc, w = _world(path)
    try:
        if view is not None:
            w.place_gripper(*view)
        rgb, depth, T = w.render()
        truth = np.array(w.object_pose())
        pose, info = locate_footprint(depth, w.K, T, sc.polygon.vertices, sc.height,
                                      truth + [0.03, -0.02, 0.4])
        trans_mm, rot_deg = _error(pose, truth)
        assert trans_mm < 0.5 and rot_deg < 0.3, (trans_mm, rot_deg, info)
        assert info['inlier_fraction'] >= 0.9 and info['iou'] >= 0.85
    finally:
        w.close()


def test_a_symmetric_footprint_takes_the_turn_nearest_the_prior_and_a_missing_one_is_refused():
    """The default rectangle looks the same turned by pi: the prior decides; no top: why."""
    sc, w = _world(DEFAULT)
    try:
        rgb, depth, T = w.render()
        truth = np.array(w.object_pose())
        near_pi = truth + [0.0, 0.0, math.pi - 0.2]
        pose, _ = locate_footprint(depth, w.K, T, sc.polygon.vertices, sc.height, near_pi)
        assert abs(wrap_angle(pose[2] - truth[2] - math.pi)) < math.radians(0.3)
        pose, _ = locate_footprint(depth, w.K, T, sc.polygon.vertices, sc.height,
                                   truth + [0.0, 0.0, -0.2])
        assert _error(pose, truth)[1] < 0.3
        # the top's height wrong by 2 cm: nothing there at that height, and it says so
        with pytest.raises(ValueError, match='no top at 30.0 mm.*fallen over'):
            locate_footprint(depth, w.K, T, sc.polygon.vertices, sc.height - 0.02, truth)
        with pytest.raises(ValueError, match='no top.*out of view'):
            locate_footprint(depth, w.K, T, sc.polygon.vertices, sc.height, truth + [0.6, 0, 0])
    finally:
        w.close()


def test_a_sliver_lost_from_the_push_height_and_moved_is_reacquired_and_tracked_on():
    """Bench family's trial 49: the first view's reference fails at the push height; found."""
    sc, w = _world(SLIVER)
    try:
        observe = TrackedObserver(w)
        start = np.array(w.object_pose())
        assert _error(observe(w), start)[0] < 0.5        # tracked from the registration view
        w.place_gripper(*PUSH_VIEW)
        moved = start + [0.02, -0.01, 0.4]               # pushed 22 mm and turned 23 deg unseen
        _move_object(w, moved)
        w.step(10)
        truth = np.array(w.object_pose())
        assert all(observe(w) is None for _ in range(3))  # the first reference no longer matches
        info = observe.reacquire(w)
        assert info['keypoints'] >= 15 and 'pose' in info
        trans_mm, rot_deg = _error(info['pose'], truth)
        assert trans_mm < 0.5 and rot_deg < 0.3, info
        for _ in range(3):                                # and tracked on from the new reference
            w.step(4)
            pose = observe(w)
            assert pose is not None
            trans_mm, rot_deg = _error(pose, truth)
            assert trans_mm < 0.5 and rot_deg < 0.3
    finally:
        w.close()
