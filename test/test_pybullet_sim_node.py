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

"""The pybullet_sim node over real rclpy, with a use_sim_time client."""

import copy
import json
import math
import pathlib
import time

from conftest import flat_parameters
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
from tecpush_ros.core.camera import object_mask
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.nodes.pybullet_sim import PARAMETERS, PybulletSim
from tecpush_ros.ros.conversions import (msg_to_image, pose2d_to_pose, pose_from_values,
                                         pose_to_matrix, pose_to_pose2d, pose_to_tcp,
                                         stamp_to_seconds, tcp_to_pose)
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]

TOPICS = {'clock': ('/clock', Clock), 'object': ('sim/object_pose', PoseStamped),
          'tcp': ('pusher/pose', PoseStamped), 'joints': ('gripper/joint_states', JointState),
          'color': ('camera/color/image_raw', Image), 'depth': ('camera/depth/image_raw', Image),
          'info': ('camera/color/camera_info', CameraInfo), 'cam': ('camera/pose', PoseStamped),
          'slip': ('sim/slip', Float64)}


class Harness:
    """The simulator and a sim-time client on one executor."""

    def __init__(self, namespace='', scenario=None, real_time_factor=0.0):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        extra = [] if scenario is None else [Parameter('scenario', value=str(scenario))]
        self.sim = PybulletSim(context=self.context, namespace=namespace, parameter_overrides=[
            Parameter('real_time_factor', value=real_time_factor), *extra])
        self.client = rclpy.create_node('sim_client', context=self.context, namespace=namespace,
                                        parameter_overrides=[
                                            Parameter('use_sim_time', value=True)])
        self.ex = SingleThreadedExecutor(context=self.context)
        self.ex.add_node(self.sim)
        self.ex.add_node(self.client)
        self.got = {k: [] for k in TOPICS}
        for key, (name, mtype) in TOPICS.items():
            self.client.create_subscription(mtype, name, self.got[key].append, 10)
        self.cmd = self.client.create_publisher(PoseStamped, 'pusher/command', 10)
        self.stroke = self.client.create_publisher(Float64, 'gripper/command', 10)

    def spin_until(self, pred, timeout=20.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not pred():
            self.ex.spin_once(timeout_sec=0.02)
        return pred()

    def call(self, name):
        cli = self.client.create_client(Trigger, name)
        assert cli.wait_for_service(timeout_sec=5.0)
        fut = cli.call_async(Trigger.Request())
        assert self.spin_until(fut.done)
        return fut.result()

    def command(self, x, y, z, yaw, pose=None):
        msg = PoseStamped(pose=pose or tcp_to_pose(x, y, z, yaw))
        msg.header.frame_id = 'table'
        self.cmd.publish(msg)

    def close(self):
        self.ex.shutdown()
        self.sim.destroy_node()
        self.client.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture(scope='module')
def h():
    harness = Harness()
    yield harness
    harness.close()


def test_clock_drives_a_use_sim_time_node(h):
    assert h.spin_until(lambda: len(h.got['clock']) > 5 and h.got['object'])
    assert h.call('sim/pause').success    # the time held: the client's clock comes to it
    held = h.sim.world.time
    assert held > 0.0
    assert h.spin_until(lambda: abs(stamp_to_seconds(h.got['clock'][-1].clock) - held) < 1e-8)
    assert h.client.get_clock().now().nanoseconds * 1e-9 == pytest.approx(held, abs=1e-8)
    assert h.call('sim/resume').success
    pose = pose_to_pose2d(h.got['object'][-1].pose)
    np.testing.assert_allclose(pose, h.sim.world.sc.initial_pose, atol=1e-4)
    assert h.got['object'][-1].header.frame_id == 'table'


def test_camera_images_info_and_pose_are_consistent(h):
    assert h.spin_until(lambda: h.got['color'] and h.got['depth'] and h.got['info']
                        and h.got['cam'])
    color, depth, info = h.got['color'][-1], h.got['depth'][-1], h.got['info'][-1]
    assert color.encoding == 'rgb8' and depth.encoding == '32FC1'
    assert color.header.frame_id == info.header.frame_id == 'camera_color_optical_frame'
    assert (info.width, info.height) == (color.width, color.height) == (640, 480)
    K = np.array(info.k).reshape(3, 3)
    assert K[0, 0] == pytest.approx(554.26) and K[0, 2] == pytest.approx(320.0)
    # Depth of the top, found where the camera pose and K project the object.
    stamps = {stamp_to_seconds(m.header.stamp): m for m in h.got['cam']}
    cam = stamps[stamp_to_seconds(depth.header.stamp)]
    T = pose_to_matrix(cam.pose)
    d = msg_to_image(depth)
    sc = h.sim.world.sc
    mask = object_mask(sc.polygon.vertices, sc.initial_pose, K, T, sc.height, d.shape)
    assert np.median(d[mask]) == pytest.approx(T[2, 3] - sc.height, abs=2e-4)


def _tcp(msg):
    return pose_to_tcp(msg.pose, 1e-3)


def test_commands_move_the_gripper_and_bad_ones_are_refused(h):
    assert h.spin_until(lambda: h.got['tcp'])
    before = _tcp(h.got['tcp'][-1])
    h.command(5.0, 0.0, 0.2, 0.0)          # outside the workspace
    bad = tcp_to_pose(0.4, 0.1, 0.2, 0.0)
    bad.orientation.z = float('nan')
    h.command(0, 0, 0, 0, pose=bad)        # malformed
    h.command(0, 0, 0, 0, pose=pose2d_to_pose(0.4, 0.1, 0.0, 0.2))   # z up: not top-down
    tilted = tcp_to_pose(0.4, 0.1, 0.2, 0.0)
    tilted.orientation = pose_from_values([0, 0, 0, *Rotation.from_euler(
        'ZXY', [0.0, math.pi, math.radians(5.0)]).as_quat()]).orientation
    h.command(0, 0, 0, 0, pose=tilted)     # 5 deg from straight down
    n = len(h.got['tcp'])
    assert h.spin_until(lambda: len(h.got['tcp']) > n + 20)
    np.testing.assert_allclose(_tcp(h.got['tcp'][-1]), before, atol=1e-4)
    # The TCP frame is top-down: z along the fingers into the table, y from finger 1 to 2.
    R = pose_to_matrix(h.got['tcp'][-1].pose)[:3, :3]
    np.testing.assert_allclose(R[:, 2], [0, 0, -1], atol=1e-4)
    y = h.sim.world.finger_centres()[1] - h.sim.world.finger_centres()[0]
    np.testing.assert_allclose(R[:2, 1], y / np.linalg.norm(y), atol=1e-4)
    h.command(0.45, 0.05, 0.2, 0.5)
    h.stroke.publish(Float64(data=0.06))

    def arrived():
        if not h.got['tcp'] or not h.got['joints']:
            return False
        x, y, z, yaw = _tcp(h.got['tcp'][-1])
        s = sum(h.got['joints'][-1].position)
        return abs(x - 0.45) < 1e-3 and abs(y - 0.05) < 1e-3 and abs(yaw - 0.5) < 1e-2 \
            and abs(s - 0.06) < 1e-3 and abs(z - 0.2) < 1e-3
    assert h.spin_until(arrived)
    # strokes past the gripper's range, whoever sends them: refused, the last one stays
    for bad_stroke in (0.5, -0.01, float('nan')):
        h.stroke.publish(Float64(data=bad_stroke))
    n = len(h.got['joints'])
    assert h.spin_until(lambda: len(h.got['joints']) > n + 20)
    assert sum(h.got['joints'][-1].position) == pytest.approx(0.06, abs=1e-3)


def test_pause_resume_and_reset(h):
    res = h.call('sim/pause')
    assert res.success
    t0 = json.loads(res.message)['time']
    h.spin_until(lambda: False, timeout=0.5)
    assert h.sim.world.time == t0
    assert h.call('sim/resume').success
    assert h.spin_until(lambda: h.sim.world.time > t0 + 0.2)
    h.command(0.45, 0.05, 0.2, 0.5)
    res = h.call('sim/reset')
    assert res.success
    body = json.loads(res.message)
    np.testing.assert_allclose(body['object_pose'], h.sim.world.sc.initial_pose, atol=1e-4)
    assert h.sim.world.time < 0.5


def test_clock_rate_in_sim_time_and_held_while_paused():
    # /clock goes out at the first 1/240 s step at or after each 1/clock_rate: at 50 Hz every
    # 4 or 5 steps (16.7 or 20.8 ms), 50 a sim second; at 120 Hz every 2 (8.33 ms) exactly.
    # Paused, it goes on at the rate in wall time, the time held.  Its own names: the module's
    # simulator, not spinning meanwhile, would take the sim/pause request later.
    h = Harness(namespace='clock_rate', real_time_factor=1.0)
    try:
        assert h.sim.set_parameters([Parameter('camera_rate', value=0.0)])[0].successful
        for rate, steps in ((50.0, (4, 5)), (120.0, (2,))):
            assert h.sim.set_parameters([Parameter('clock_rate', value=rate)])[0].successful
            h.spin_until(lambda: False, timeout=0.1)
            h.got['clock'].clear()
            assert h.spin_until(lambda: len(h.got['clock']) > rate)
            t = np.array([stamp_to_seconds(m.clock) for m in h.got['clock']])
            dn = np.round(np.diff(t) * 240.0)
            np.testing.assert_allclose(np.diff(t), dn / 240.0, atol=1e-6)   # whole steps
            assert set(dn.astype(int)) <= set(steps), dn
            span = t[-1] - t[0]
            assert abs((len(t) - 1) - rate * span) <= 1.0, (len(t), span)
        assert h.sim.set_parameters([Parameter('clock_rate', value=50.0)])[0].successful
        assert h.call('sim/pause').success
        h.spin_until(lambda: False, timeout=0.1)
        h.got['clock'].clear()
        t0 = time.monotonic()
        h.spin_until(lambda: False, timeout=1.0)
        held = {stamp_to_seconds(m.clock) for m in h.got['clock']}
        assert len(held) == 1 and held.pop() == pytest.approx(h.sim.world.time, abs=1e-9)
        # at the rate in wall time: never above it (no burst; it was 200 Hz), and still
        # ticking; the lower bound is loose because a starved test process ticks less (33 Hz
        # in a CI run beside a soak's flood); the schedule itself is test_sim's Periodic
        assert 10 <= len(h.got['clock']) / (time.monotonic() - t0) <= 55
        nan = Parameter('clock_rate', value=float('nan'))
        assert not h.sim.set_parameters([nan])[0].successful
    finally:
        h.close()


def test_diagnostics_give_the_real_time_factor_reached():
    """
    ``/diagnostics`` says how fast simulated time runs against the wall clock.

    Asked for 0.5, the factor reached is never above it (by more than a tick's worth) and
    agrees with the simulated time between two reports over the wall time between them;
    paused, it is 0.  ``ros2 topic hz`` in wall time shows the rates times this factor.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    h = Harness(namespace='diagnostics', real_time_factor=0.5)
    got = []
    h.client.create_subscription(DiagnosticArray, '/diagnostics',
                                 lambda m: got.append((time.monotonic(), m)), 10)
    try:
        assert h.sim.set_parameters([Parameter('camera_rate', value=0.0)])[0].successful
        assert h.spin_until(lambda: len(got) >= 4, timeout=15.0)
        rows = []
        for t, msg in got:
            st = [s for s in msg.status if s.name == 'pybullet_sim: simulation']
            assert st, [s.name for s in msg.status]
            rows.append((t, {kv.key: kv.value for kv in st[0].values}))
        (t1, a), (t2, b) = rows[-2], rows[-1]
        factor = float(b['real_time_factor'])
        assert float(b['real_time_factor_target']) == 0.5
        assert 0.1 <= factor <= 0.55, factor
        independent = (float(b['sim_time_s']) - float(a['sim_time_s'])) / (t2 - t1)
        assert factor == pytest.approx(independent, abs=0.1)
        assert h.call('sim/pause').success
        got.clear()
        assert h.spin_until(lambda: len(got) >= 2, timeout=10.0)
        st = got[-1][1].status[0]
        assert st.message == 'paused'
        assert float({kv.key: kv.value for kv in st.values}['real_time_factor']) == 0.0
    finally:
        h.close()


def test_bad_parameters_are_refused_and_node_keeps_running(h):
    for name, value in (('real_time_factor', float('nan')), ('friction_model', 'ice'),
                        ('camera_rate', -1.0), ('scenario', '')):
        res = h.sim.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful and name in res.reason
    res = h.sim.set_parameters([Parameter('scenario', value='no_such_scenario')])[0]
    assert not res.successful and 'no_such_scenario' in res.reason
    assert h.call('sim/reset').success   # the scenario in force stays
    d = h.sim.describe_parameter('seed')
    assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (0, 2 ** 31 - 1)
    n = len(h.got['clock'])
    assert h.spin_until(lambda: len(h.got['clock']) > n + 3)
    assert math.isfinite(h.sim.world.time)


def test_params_file_keys_match_the_declared_parameters():
    params = yaml.safe_load((ROOT / 'config/pybullet_sim.yaml').read_text())
    values = flat_parameters(params['pybullet_sim']['ros__parameters'])
    assert set(values) == set(PARAMETERS)
    for name, value in values.items():
        assert value == pytest.approx(PARAMETERS[name][0]), name


def test_executable_in_its_own_process_publishes_sim_time(remote):
    r = remote('pybullet_sim', use_sim_time=True)
    got = []
    r.node.create_subscription(PoseStamped, 'sim/object_pose', got.append, 10)
    end = time.monotonic() + 30.0
    while time.monotonic() < end and len(got) < 20:
        r.executor.spin_once(timeout_sec=0.05)
    assert len(got) >= 20, 'no sim/object_pose from the separate process'
    assert stamp_to_seconds(got[-1].header.stamp) > stamp_to_seconds(got[0].header.stamp)
    assert r.call('sim/reset', timeout=10.0).success
    assert r.proc.poll() is None


def test_tracker_follows_the_simulated_push():
    """pose_tracker on the simulated wrist camera against sim/object_pose, during a push."""
    from tecpush_ros.nodes.pose_tracker import PoseTracker

    h = Harness()
    h.sim.set_parameters([Parameter('real_time_factor', value=1.0)])
    tracker = PoseTracker(context=h.context)
    h.ex.add_node(tracker)
    tracked = []
    h.client.create_subscription(PoseStamped, 'object/pose', tracked.append, 50)
    # Ground truth straight from the world at every state publication (not over DDS: a
    # subscription here once stopped receiving mid-test, which said nothing of the tracker).
    truth = {}
    publish_state = h.sim._publish_state

    def record_truth():
        truth[round(h.sim.world.time, 4)] = h.sim.world.object_pose()
        publish_state()
    h.sim._publish_state = record_truth
    try:
        assert h.spin_until(lambda: tracker.counts['frames'] > 0)
        cli = h.client.create_client(Trigger, 'pose_tracker/register_reference')
        assert cli.wait_for_service(timeout_sec=5.0)
        fut = cli.call_async(Trigger.Request())
        assert h.spin_until(fut.done) and fut.result().success, fut.result().message
        world = h.sim.world
        x0, y0, _ = world.object_pose()
        start = (x0 - 0.095, y0 + 0.01)
        h.stroke.publish(Float64(data=0.08))
        for z in (0.1, 0.015):
            h.command(*start, z, 0.0)
            assert h.spin_until(lambda: abs(world.tcp_pose()[2] - z) < 1e-3
                                and abs(world.tcp_pose()[0] - start[0]) < 1e-3)
        t0 = world.time
        n0 = len(tracked)

        def pushed():
            d = min(0.035 * (world.time - t0), 0.06)
            h.command(start[0] + d, start[1], 0.015, 0.0)
            return world.object_pose()[0] > x0 + 0.03 and len(tracked) > n0 + 10
        assert h.spin_until(pushed, timeout=60.0)
        errs = []
        for m in tracked[n0:]:
            t = stamp_to_seconds(m.header.stamp)
            near = min(truth, key=lambda s: abs(s - t))
            if abs(near - t) > 0.006:
                continue
            x, y, yaw = pose_to_pose2d(m.pose)
            gx, gy, gyaw = truth[near]
            errs.append((math.hypot(x - gx, y - gy), abs(yaw - gyaw)))
        assert len(errs) > 5
        errs = np.array(errs)
        assert np.median(errs[:, 0]) < 1e-3 and np.max(errs[:, 0]) < 3e-3
        assert np.median(errs[:, 1]) < math.radians(0.3)
        assert tracker.counts['lost'] == 0
    finally:
        h.ex.remove_node(tracker)
        tracker.destroy_node()
        h.close()


def test_transforms_sent_where_tf2_exists_match_the_pose_topics(h):
    class Recorder:
        """Stands where tf2_ros.TransformBroadcaster would be; records what is sent."""

        def __init__(self):
            self.sent = []

        def sendTransform(self, tf):  # noqa: N802 -- tf2_ros's method name
            self.sent.append(tf)

    rec = Recorder()
    h.sim._tf = rec
    try:
        assert h.spin_until(lambda: {t.child_frame_id for t in rec.sent}
                            >= {'tcp', 'camera_color_optical_frame'})
    finally:
        h.sim._tf = None
    cam = [t for t in rec.sent if t.child_frame_id == 'camera_color_optical_frame'][-1]
    assert cam.header.frame_id == 'table'
    T = h.sim.world.camera_matrix()
    assert cam.transform.translation.z == pytest.approx(T[2, 3], abs=1e-3)
    tcp = [t for t in rec.sent if t.child_frame_id == 'tcp'][-1]
    assert tcp.transform.translation.x == pytest.approx(h.sim.world.tcp_pose()[0], abs=1e-3)


# The README's push example, message for message (README "With ROS 2 Jazzy").
README_PUSH = [(0.406, 0.0, 0.1), (0.406, 0.0, 0.015), (0.440, 0.0, 0.015)]


def test_the_readme_push_example_moves_the_object():
    h = Harness(namespace='readme')   # its own names: no stray service call of another test
    try:
        _readme_push(h)
    finally:
        h.close()


def _readme_push(h):
    world = h.sim.world
    x0 = world.object_pose()[0]
    h.stroke.publish(Float64(data=0.08))
    for x, y, z in README_PUSH:
        msg = PoseStamped(pose=pose_from_values([x, y, z, 1.0, 0.0, 0.0, 0.0]))   # top-down
        msg.header.frame_id = 'table'
        h.cmd.publish(msg)
        assert h.spin_until(lambda: abs(world.tcp_pose()[0] - x) < 1e-3
                            and abs(world.tcp_pose()[2] - z) < 1e-3)
        h.spin_until(lambda: False, timeout=1.0)   # settle (sim time runs at real time)
    pushed = world.object_pose()[0] - x0
    # The fingertips are below the 5 cm top: the object is pushed 30 mm by the finger and
    # slides on after it stops, since a one-shot setpoint moves at sim.max_speed (0.25 m/s):
    # v^2 / (2 mu_g g) = 10.6 mm for a free slide, less while the finger still pushes.
    assert 0.030 <= pushed <= 0.030 + 0.0107
    assert world.slip() < 1e-3


def test_with_the_panda_every_joint_is_published_and_a_point_past_its_reach_refused(tmp_path):
    raw = copy.deepcopy(load_scenario('default').raw)
    raw['arm'] = {'model': 'panda', 'base': [0.0, 0.0, 0.0]}
    path = tmp_path / 'panda.yaml'
    path.write_text(yaml.safe_dump(raw))
    h = Harness(scenario=path, real_time_factor=1.0)   # at real time: no message dropped
    try:
        every = []
        h.client.create_subscription(JointState, 'joint_states', every.append, 50)
        assert h.spin_until(lambda: len(every) > 60 and h.got['tcp'])
        names = list(every[-1].name)
        assert names == [f'panda_joint{i}' for i in range(1, 8)] + ['finger_1_joint',
                                                                    'finger_2_joint']
        assert len(every[-1].position) == len(every[-1].velocity) == len(every[-1].effort) == 9
        stamps = np.array([stamp_to_seconds(m.header.stamp) for m in every])
        # at the state rate (50 Hz), to a physics step (1/240 s)
        assert np.median(np.diff(stamps)) == pytest.approx(1.0 / 50.0, abs=1.0 / 240.0)
        # the fingers' entries are gripper/joint_states'
        assert h.spin_until(lambda: h.got['joints'])
        before = pose_to_tcp(h.got['tcp'][-1].pose, 0.1)
        h.command(0.84, 0.39, 0.012, 0.0)       # inside the workspace box, past the arm's reach
        n = len(h.got['tcp'])
        assert h.spin_until(lambda: len(h.got['tcp']) > n + 50)
        after = pose_to_tcp(h.got['tcp'][-1].pose, 0.1)
        assert np.allclose(after[:3], before[:3], atol=1e-4)
        assert h.sim.world is not None and h.sim.world.panda is not None
    finally:
        h.close()


def test_as_fast_as_possible_waits_for_a_tracker_that_falls_behind(h):
    """real_time_factor 0: a tracker of 5 frames a wall second is waited for, unless told."""
    from collections import deque
    from rclpy.clock import Clock as RosClock, ClockType
    from tecpush_ros.ros.conversions import seconds_to_stamp, stamp_to_seconds
    frames, published = deque(), []
    pub = h.client.create_publisher(PoseStamped, 'object/pose', 10)

    def work():                # the tracker's throughput: one queued frame each 0.2 s
        if frames:
            msg = PoseStamped()
            msg.header.frame_id, msg.header.stamp = 'table', seconds_to_stamp(frames.popleft())
            pub.publish(msg)
            published.append(stamp_to_seconds(msg.header.stamp))
    sub = h.client.create_subscription(
        PoseStamped, 'camera/pose', lambda m: frames.append(stamp_to_seconds(m.header.stamp)),
        10)
    timer = h.client.create_timer(0.2, work, clock=RosClock(clock_type=ClockType.STEADY_TIME))

    def lead_over(seconds):
        worst, end = 0.0, time.monotonic() + seconds
        while time.monotonic() < end:
            h.ex.spin_once(timeout_sec=0.01)
            if published:
                worst = max(worst, h.sim.world.time - published[-1])
        return worst
    try:
        # the tracker starts behind (frames queued before its first pose) and catches up
        end = time.monotonic() + 10.0
        while time.monotonic() < end and not (published and len(frames) < 2):
            h.ex.spin_once(timeout_sec=0.01)
        assert published and len(frames) < 2
        held = lead_over(2.5)
        # 0.15 s of lead, and at most a camera period and a tick beyond it
        assert held < 0.15 + 0.06 + 0.02 + 0.03, held
        t0 = h.sim.world.time
        assert h.sim.set_parameters([Parameter('fast.max_tracker_lead', value=0.0)])[
            0].successful
        ahead = lead_over(2.0)                                # not waited for: runs ahead
        assert ahead > 0.5 and h.sim.world.time - t0 > 1.0, ahead
    finally:
        h.sim.set_parameters([Parameter('fast.max_tracker_lead', value=0.15)])
        h.client.destroy_timer(timer)
        h.client.destroy_subscription(sub)
        h.client.destroy_publisher(pub)
    # a tracker that stopped (lost the object) is not waited for: the clock goes on
    t1 = h.sim.world.time
    assert lead_over(1.0) >= 0 and h.sim.world.time - t1 > 0.3
