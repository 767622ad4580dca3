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

"""The Panda arm in the simulator: reach, joint limits, following setpoints, the wrist camera."""

import copy
import math

import numpy as np
import pybullet
import pybullet_data
import pytest
from tecpush_ros.bench import fidelity
from tecpush_ros.bench.inprocess import pusher_trial
from tecpush_ros.core.pusher import PlanRefused
from tecpush_ros.core.scenario import load_scenario, scenario_from_dict
from tecpush_ros.core.scenario_schema import schema_errors
from tecpush_ros.sim.arm import _Panda, ArmReach, REST, TCP_LINK
from tecpush_ros.sim.world import SetpointRefused, SimWorld, tcp_quaternion


def arm_scenario(base=(0.0, 0.0, 0.0), workspace_x=None):
    raw = copy.deepcopy(load_scenario('default').raw)
    raw['arm'] = {'model': 'panda', 'base': list(base)}
    if workspace_x is not None:
        raw['workspace']['x'] = list(workspace_x)
    assert schema_errors(raw) == []
    return scenario_from_dict(raw, 'arm')


@pytest.fixture(scope='module')
def reach():
    r = ArmReach((0.0, 0.0, 0.0))
    yield r
    r.close()


def test_a_pose_past_the_reach_is_refused(reach):
    # the Panda reaches 0.855 m from its shoulder (0.333 m above the base): 1.2 m is out
    why = reach.check([[0.5, 0.0, 0.1, 0.0], [1.2, 0.0, 0.1, 0.0]])
    assert why.startswith('TCP 2 of 2 at (1.200, 0.000, 0.100) m') and 'misses it by' in why
    assert reach.check([[0.5, 0.0, 0.1, 0.0], [0.6, 0.2, 0.012, 1.0]]) is None


def test_a_pose_needing_a_joint_past_its_limit_is_refused(reach):
    # 0.34 m from the shoulder (well inside the reach), but folded tighter than joint 4 allows
    tcp = [0.1, 0.0, 0.012, 0.0]
    # independently: pybullet's IK without limits reaches it exactly, with joint 4 past -pi
    c = pybullet.connect(pybullet.DIRECT)
    try:
        pybullet.setAdditionalSearchPath(pybullet_data.getDataPath())
        a = _Panda(pybullet)
        for _ in range(20):
            q = pybullet.calculateInverseKinematics(a.body, TCP_LINK, tcp[:3],
                                                    tcp_quaternion(0.0),
                                                    maxNumIterations=500,
                                                    residualThreshold=1e-9)[:7]
            a.set_joints(q)
        assert np.linalg.norm(a.tcp()[0] - tcp[:3]) < 1e-6
        assert q[3] < a.lower[3] - 0.01
    finally:
        pybullet.disconnect(c)
    assert 'misses it by' in reach.check([tcp])


def test_the_world_refuses_an_unreachable_setpoint_and_nothing_moves():
    w = SimWorld(arm_scenario(workspace_x=(0.05, 0.85)))   # the box lets both through
    try:
        before = np.array(w.tcp_pose())
        with pytest.raises(SetpointRefused, match="out of the arm's reach"):
            w.command_tcp(0.84, 0.39, 0.012, 0.0)      # inside the box workspace, past the arm
        with pytest.raises(SetpointRefused, match="out of the arm's reach"):
            w.command_tcp(0.1, 0.0, 0.012, 0.0)        # joint 4 past its limit
        w.step(120)
        assert np.allclose(w.tcp_pose(), before, atol=1e-5)
    finally:
        w.close()


def test_setpoints_are_followed_and_the_wrist_camera_follows_the_hand():
    w = SimWorld(arm_scenario((0.05, -0.05, 0.3)))
    try:
        x0, y0, z0, _ = w.park_pose()
        errs = []
        for k in range(480):                       # 5 cm/s and 0.3 rad/s for 2 s
            t = k / 240.0
            w.command_tcp(x0 + 0.05 * t, y0 + 0.02 * t, z0, 0.3 * t, stamp=w.time)
            w.step()
            # the hand against the arm's own forward kinematics (another body, the flange)
            errs.append(np.subtract(w.tcp_pose(), w.arm_tcp()))
        errs = np.abs(errs)
        assert errs[:, :3].max() < 1e-4 and errs[:, 3].max() < math.radians(0.05)
        # and the reached TCP on the commanded line (the replay runs STREAM_DELAY behind)
        x, y, z, yaw = w.tcp_pose()
        assert z == pytest.approx(z0, abs=5e-4)
        assert (y - y0) == pytest.approx(0.4 * (x - x0), abs=5e-4)
        assert yaw == pytest.approx(6.0 * (x - x0), abs=math.radians(0.5))
        # the wrist camera: the flange's pose by forward kinematics, then the camera offset
        pos, quat = w.panda.tcp()
        R = np.array(pybullet.getMatrixFromQuaternion(quat)).reshape(3, 3)
        cam = w.camera_matrix()
        assert np.allclose(cam[:3, 3], pos + R @ np.array(w.settings.camera_offset), atol=1e-4)
        # the links the node sends on /tf (where tf2_ros exists), named as in the URDF
        links = {n: p for n, p, _ in w.arm_links()}
        assert {f'panda_link{i}' for i in range(9)} | {'panda_hand'} <= set(links)
        assert np.allclose(links['panda_grasptarget'], w.tcp_pose()[:3], atol=1e-4)
        assert np.allclose(links['panda_link0'], [0.05, -0.05, 0.0])
        names, q, v, tau = w.arm_joint_states()
        assert names[0] == 'panda_joint1' and len(q) == len(v) == len(tau) == 7
        assert not np.allclose(q, REST)
    finally:
        w.close()


def test_the_default_tec_arc_is_reachable_and_followed_with_the_arm():
    sc = arm_scenario()
    r = pusher_trial(sc, push_speed=0.05, track=False)   # the plan is checked against its reach
    assert r['completed'], r['reason']
    # ground truth: the object turned by the goal angle, in sticking contact
    assert abs(r['yaw_error_deg']) < 1.0 and r['position_error_mm'] < 2.0
    assert r['slip_mm'] < 1.0 and r['truth_slip_mm'] < 1.0


def test_a_tec_arc_past_the_arm_is_refused_before_anything_moves():
    sc = arm_scenario((0.0, -0.45, 0.0))    # the base moved: the default arc leaves its reach
    with pytest.raises(PlanRefused, match='not reachable: TCP'):
        pusher_trial(sc, track=False)


def test_the_judges_friction_holds_with_the_arm_carrying_the_fingers():
    # the fingers drive the object around two rotation centres, as bench sim's grid does
    grid = {'foot_speed': (0.01,), 'mu_g': (0.3,), 'time_step': (1 / 240,),
            'centre': ('inside', 'far'), 'drive': ('fingers',)}
    r = fidelity.friction_grid(load_scenario('default'), grid, arm='panda')
    assert r['friction_force_err_pct_max'] < 2.0 and r['friction_moment_err_pct_max'] < 2.0
    assert r['friction_direction_err_deg_max'] < 1.0
    assert r['load_ratio_max'] > 1.05        # load transfer while the fingers push


def test_the_shipped_panda_scenario_is_the_default_with_the_arm():
    a, b = dict(load_scenario('default_panda').raw), dict(load_scenario('default').raw)
    assert a.pop('arm') == {'model': 'panda', 'base': [0.0, 0.0, 0.0]}
    assert (a.pop('name'), b.pop('name')) == ('default_panda', 'default')
    assert a == b
