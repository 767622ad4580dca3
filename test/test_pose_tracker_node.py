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

"""The pose_tracker node over real rclpy, fed Image, CameraInfo and camera pose messages."""

import json
import math
import pathlib
import time

from conftest import flat_parameters
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import Trigger
from tecpush_ros.bench.sequences import tracker_sequence
from tecpush_ros.core.camera import near_plane_mask
from tecpush_ros.core.geometry import wrap_angle
from tecpush_ros.nodes.pose_tracker import PARAMETERS, PoseTracker
from tecpush_ros.ros.conversions import (camera_info_msg, image_to_msg, matrix_to_pose,
                                         pose_stamped, pose_to_matrix, pose_to_pose2d,
                                         seconds_to_stamp, stamp_to_seconds)
import yaml

pytest.importorskip('skimage.data')   # the sequence's photograph

CAM = 'camera_color_optical_frame'
ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def seq():
    return tracker_sequence(16, seed=1)


class Harness:
    """The tracker and a feeder on one executor."""

    def __init__(self, K, start_pose, overrides=()):
        self.K = K
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = PoseTracker(context=self.context, parameter_overrides=[
            Parameter('reference.pose', value=list(start_pose)),
            Parameter('diagnostics_period', value=0.2), *overrides])
        self.feeder = rclpy.create_node('feeder', context=self.context)
        self.ex = SingleThreadedExecutor(context=self.context)
        self.ex.add_node(self.node)
        self.ex.add_node(self.feeder)
        pub = self.feeder.create_publisher
        self.pubs = {'color': pub(Image, 'camera/color/image_raw', 10),
                     'depth': pub(Image, 'camera/depth/image_raw', 10),
                     'info': pub(CameraInfo, 'camera/color/camera_info', 10),
                     'pose': pub(PoseStamped, 'camera/pose', 10),
                     'clock': pub(Clock, '/clock', 10)}
        self.got = {'pose': [], 'grip': [], 'diag': [], 'debug': []}
        sub = self.feeder.create_subscription
        sub(PoseStamped, 'object/pose', self.got['pose'].append, 10)
        sub(PoseStamped, 'object/pose_in_gripper', self.got['grip'].append, 10)
        sub(DiagnosticArray, '/diagnostics', self.got['diag'].append, 10)
        self.register_cli = self.feeder.create_client(Trigger, 'pose_tracker/register_reference')
        self.t = 1.0

    def spin_until(self, pred, timeout=10.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not pred():
            self.ex.spin_once(timeout_sec=0.02)
        return pred()

    def send(self, frame, encoding='rgb8', depth_encoding='32FC1', info=True, t=None,
             colour=True, wait=True, rest=True):
        self.t = self.t + 0.06 if t is None else t
        stamp = seconds_to_stamp(self.t)
        rgb = frame.rgb
        img = {'rgb8': rgb, 'bgr8': rgb[:, :, ::-1],
               'mono8': rgb.mean(axis=2).round().astype(np.uint8)}.get(encoding, rgb)
        depth = frame.depth
        if depth_encoding == '16UC1':
            depth = np.round(np.nan_to_num(depth) * 1000).astype(np.uint16)
        n = self.node.counts['frames']
        if info:
            self.pubs['info'].publish(camera_info_msg(self.K, 640, 480, CAM, stamp))
        if rest:
            self.pubs['pose'].publish(pose_stamped(matrix_to_pose(frame.T_table_cam), 'table',
                                                   stamp))
            self.pubs['depth'].publish(image_to_msg(depth, depth_encoding, CAM, stamp))
        if colour:
            msg = image_to_msg(img, 'rgb8' if encoding not in ('bgr8', 'mono8') else encoding,
                               CAM, stamp)
            msg.encoding = encoding
            self.pubs['color'].publish(msg)
        if wait:
            assert self.spin_until(lambda: self.node.counts['frames'] > n), 'frame not taken'
        return self.t

    def register(self):
        assert self.register_cli.wait_for_service(timeout_sec=5.0)
        fut = self.register_cli.call_async(Trigger.Request())
        assert self.spin_until(fut.done)
        res = fut.result()
        return res.success, json.loads(res.message)

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        self.feeder.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def h(seq):
    K, frames = seq
    harness = Harness(K, frames[0].pose)
    yield harness
    harness.close()


def _close_to(msg, pose, trans=0.5e-3, rot=math.radians(0.1)):
    x, y, yaw = pose_to_pose2d(msg.pose)
    return math.hypot(x - pose[0], y - pose[1]) < trans and abs(wrap_angle(yaw - pose[2])) < rot


def test_register_then_track_publishes_true_poses_with_image_stamps(h, seq):
    K, frames = seq
    ok, body = h.register()
    assert not ok and 'no complete frame' in body['reason']
    h.send(frames[0])
    ok, body = h.register()
    assert ok, body
    assert body['plane_z'] == pytest.approx(0.05, abs=1e-3) and body['keypoints'] > 50
    assert body['corners'] >= 40   # holes in the depth image do not pepper the region
    for f in frames[1:8]:
        t = h.send(f)
        assert h.spin_until(lambda: h.got['pose'] and
                            stamp_to_seconds(h.got['pose'][-1].header.stamp) == pytest.approx(t))
        assert _close_to(h.got['pose'][-1], f.pose)
        assert h.got['pose'][-1].header.frame_id == 'table'
    # In the top-down TCP frame (the camera's axes, 0.3 m below it along its z): the object's
    # origin is R^T (p_obj - p_tcp), its x axis R^T (cos th, sin th, 0), its z axis R^T e_z;
    # for an untilted wrist R^T e_z = (0, 0, -1).
    T = frames[7].T_table_cam
    R, p_tcp = T[:3, :3], T[:3, 3] + 0.3 * T[:3, 2]
    x, y, th = frames[7].pose
    assert h.spin_until(lambda: h.got['grip'] and stamp_to_seconds(
        h.got['grip'][-1].header.stamp) == pytest.approx(t))
    G = pose_to_matrix(h.got['grip'][-1].pose)
    np.testing.assert_allclose(G[:3, 3], R.T @ ([x, y, 0.0] - p_tcp), atol=0.5e-3)
    np.testing.assert_allclose(G[:3, 0], R.T @ [math.cos(th), math.sin(th), 0], atol=2e-3)
    np.testing.assert_allclose(G[:3, 2], R.T @ [0, 0, 1], atol=2e-3)
    assert G[2, 2] < -0.99
    assert h.got['grip'][-1].header.frame_id == 'tcp'


@pytest.mark.parametrize('encoding, depth_encoding', [('bgr8', '32FC1'), ('mono8', '16UC1'),
                                                      ('rgb8', '16UC1')])
def test_each_encoding_tracks(h, seq, encoding, depth_encoding):
    K, frames = seq
    h.send(frames[0], encoding, depth_encoding)
    assert h.register()[0]
    # three frame steps after the reference, as the sequence was made (16.7 Hz)
    h.send(frames[3], encoding, depth_encoding, t=h.t + 3 * 0.06)
    assert h.spin_until(lambda: h.got['pose'])
    assert _close_to(h.got['pose'][-1], frames[3].pose, trans=0.6e-3)


def test_bad_input_is_reported_and_the_node_keeps_tracking(h, seq, capfd):
    K, frames = seq
    h.send(frames[0])
    assert h.register()[0]
    h.send(frames[1], encoding='yuv422', wait=False)    # refused on arrival
    assert h.spin_until(lambda: h.node.counts['bad_colour'] == 1)
    nan_depth = type(frames[2])(frames[2].rgb, np.full_like(frames[2].depth, np.nan),
                                frames[2].T_table_cam, frames[2].pose, frames[2].mask, 0.0)
    h.send(nan_depth)                       # no depth: the last plane height is kept
    assert h.node.counts['no_depth'] == 1
    assert 'no valid depth on the object' in capfd.readouterr().err   # logged, not only counted
    assert h.spin_until(lambda: h.got['pose']) and _close_to(h.got['pose'][-1], frames[2].pose)
    n = len(h.got['pose'])
    blank = type(frames[3])(np.full_like(frames[3].rgb, 90), frames[3].depth,
                            frames[3].T_table_cam, frames[3].pose, frames[3].mask, 0.0)
    h.send(blank)
    assert h.node.counts['lost'] == 1 and len(h.got['pose']) == n   # no stale pose
    h.send(frames[4])
    assert h.spin_until(lambda: len(h.got['pose']) > n)
    assert _close_to(h.got['pose'][-1], frames[4].pose)
    # An old frame after a newer one is dropped.
    t_new = h.t
    h.send(frames[5], t=t_new - 0.5, wait=False)
    assert h.spin_until(lambda: h.node.counts['out_of_order'] == 1)
    assert h.node.counts['frames'] > 0 and h.node.tracker is not None


def test_missing_camera_info_and_a_blank_reference_are_refused(seq):
    K, frames = seq
    harness = Harness(K, frames[0].pose)
    try:
        harness.send(frames[0], info=False)
        assert harness.node.counts['no_camera_info'] == 1
        ok, body = harness.register()
        assert not ok
        blank = type(frames[0])(np.zeros_like(frames[0].rgb), frames[0].depth,
                                frames[0].T_table_cam, frames[0].pose, frames[0].mask, 0.0)
        harness.send(blank)
        ok, body = harness.register()
        assert not ok and 'nothing trackable' in body['reason']
        assert harness.node.tracker is None
    finally:
        harness.close()


def test_bursts_drop_old_frames_and_diagnostics_report(h, seq):
    K, frames = seq
    h.send(frames[0])
    assert h.register()[0]
    # Ten colour frames arrive before their depth and camera pose: the old ones are dropped
    # (by the sensor-data queue and by max_pending), the newest is tracked.
    n = h.node.counts['frames']
    times = [h.t + 0.06 * (i + 1) for i in range(10)]
    for t in times:
        h.send(frames[1], t=t, wait=False, info=False, rest=False)
    h.spin_until(lambda: False, timeout=0.3)
    assert len(h.node._colour) <= h.node.get_parameter('max_pending').value
    for t in times:
        h.send(frames[1], t=t, wait=False, info=False, colour=False)
    assert h.spin_until(lambda: h.got['pose'] and stamp_to_seconds(
        h.got['pose'][-1].header.stamp) == pytest.approx(times[-1]))
    assert h.node.counts['frames'] - n <= h.node.get_parameter('max_pending').value
    assert h.spin_until(lambda: h.got['diag'])
    status = h.got['diag'][-1].status[0]
    keys = {kv.key for kv in status.values}
    assert {'rate_hz', 'latency_ms', 'inliers', 'lost'} <= keys


def test_debug_image_only_while_subscribed(h, seq):
    K, frames = seq
    h.send(frames[0])
    assert h.register()[0]
    h.send(frames[1])
    got = []
    h.feeder.create_subscription(Image, 'pose_tracker/debug_image', got.append, 10)
    assert h.spin_until(lambda: h.node._debug_pub.get_subscription_count() > 0)
    h.send(frames[2])
    assert h.spin_until(lambda: got)
    assert got[-1].encoding == 'rgb8' and got[-1].width == 640


def test_bad_parameters_are_refused(h):
    for name, value in (('ratio', 1.5), ('scale', float('nan')), ('matcher', 'magic'),
                        ('reference.pose', [0.0, 1.0]),
                        ('object.polygon', [0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0, 1.0])):
        res = h.node.set_parameters([Parameter(name, value=value)])[0]
        assert not res.successful and name in res.reason, (name, res.reason)


def test_params_file_keys_match_the_declared_parameters():
    values = yaml.safe_load((ROOT / 'config/pose_tracker.yaml').read_text())
    values = flat_parameters(values['pose_tracker']['ros__parameters'])
    from tecpush_ros.ros.world import world_parameters
    # the node's own file and the scenario's world (tecpush_ros.ros.world) make up the table
    assert set(values) | set(world_parameters('default')['pose_tracker']) == set(PARAMETERS)
    for name, value in values.items():
        default = PARAMETERS[name][0]
        assert value == (pytest.approx(default) if not isinstance(default, str) else default)


def test_executable_in_its_own_process_answers_register(remote):
    r = remote('pose_tracker')
    body = json.loads(r.call('pose_tracker/register_reference').message)
    assert not body['success'] and 'no complete frame' in body['reason']
    assert r.proc.poll() is None


def test_reference_region_leaves_out_what_stands_above_the_top_but_not_depth_holes(seq):
    K, frames = seq
    f = frames[0]
    depth = f.depth.copy()
    patch = depth[200:240, 300:340]
    depth[200:240, 300:340] = np.median(patch[patch > 0]) - 0.02   # a finger above the top
    depth[100:110, 100:110] = np.nan    # holes
    near = near_plane_mask(depth, K, f.T_table_cam, 0.05)
    assert not near[200:240, 300:340].any()
    assert near[100:110, 100:110].all()
    inside = f.mask & (f.depth > 0)
    inside[200:240, 300:340] = False
    assert near[inside].mean() > 0.99


def test_a_clock_reset_starts_over_instead_of_dropping_every_frame(h, seq):
    K, frames = seq
    h.send(frames[0], t=50.0)
    assert h.register()[0]
    h.send(frames[1], t=50.06)
    assert h.spin_until(lambda: h.got['pose'] and stamp_to_seconds(
        h.got['pose'][-1].header.stamp) == pytest.approx(50.06))
    # sim/reset seen by a node on the system clock: frames from the earlier time in a row.
    for k, t in enumerate((0.5, 0.56, 0.62)):
        h.send(frames[2 + k], t=t, wait=False)
        h.spin_until(lambda: h.node.counts['out_of_order'] + h.node.counts['frames'] >= 3 + k)
    assert h.spin_until(lambda: stamp_to_seconds(
        h.got['pose'][-1].header.stamp) == pytest.approx(0.62))
    assert _close_to(h.got['pose'][-1], frames[4].pose)
    assert h.node.counts['out_of_order'] == 2   # the first two, before the reset was certain


def test_one_stray_early_stamp_does_not_wipe_the_buffers(h, seq):
    K, frames = seq
    h.send(frames[0], t=50.0)
    assert h.register()[0]
    h.send(frames[1], t=50.06)
    assert h.spin_until(lambda: h.got['pose'])
    h.send(frames[2], t=0.0, wait=False)   # one colour frame stamped 0
    assert h.spin_until(lambda: h.node.counts['out_of_order'] == 1)
    assert h.node.tracker.last_pose is not None   # the track goes on from where it was
    h.send(frames[3], t=50.12)
    assert h.spin_until(lambda: stamp_to_seconds(
        h.got['pose'][-1].header.stamp) == pytest.approx(50.12))
    assert _close_to(h.got['pose'][-1], frames[3].pose)


def test_a_reset_of_sim_time_is_followed_at_once_and_diagnostics_need_no_clock(seq):
    K, frames = seq
    h = Harness(K, frames[0].pose, [Parameter('use_sim_time', value=True)])
    try:
        # No /clock yet (a paused simulator): /diagnostics still comes, on the wall clock.
        assert h.spin_until(lambda: len(h.got['diag']) >= 2, timeout=5.0)
        h.pubs['clock'].publish(Clock(clock=seconds_to_stamp(50.0)))
        h.send(frames[0], t=50.0)
        assert h.register()[0]
        h.send(frames[1], t=50.06)
        assert h.spin_until(lambda: h.got['pose'])
        h.pubs['clock'].publish(Clock(clock=seconds_to_stamp(0.45)))   # sim/reset
        assert h.spin_until(lambda: h.node.get_clock().now().nanoseconds < 1e9)
        h.send(frames[2], t=0.5)
        assert h.spin_until(lambda: stamp_to_seconds(
            h.got['pose'][-1].header.stamp) == pytest.approx(0.5))
        assert h.node.counts['out_of_order'] == 0
    finally:
        h.close()


def test_reacquire_registers_again_where_depth_finds_the_footprint_and_tracking_goes_on(h, seq):
    """~/reacquire: refused before a registration; after, from the latest frame, then tracked."""
    K, frames = seq
    cli = h.feeder.create_client(Trigger, 'pose_tracker/reacquire')
    assert cli.wait_for_service(timeout_sec=5.0)

    def reacquire():
        fut = cli.call_async(Trigger.Request())
        assert h.spin_until(fut.done)
        return fut.result().success, json.loads(fut.result().message)

    ok, body = reacquire()
    assert not ok and 'no reference registered' in body['reason']
    h.send(frames[0])
    assert h.register()[0]
    for f in frames[1:4]:
        h.send(f)
    ok, body = reacquire()
    assert ok, body
    x, y, yaw = body['pose']
    truth = frames[3].pose
    assert math.hypot(x - truth[0], y - truth[1]) < 0.5e-3
    assert abs(wrap_angle(yaw - truth[2])) < math.radians(0.3)
    assert body['inlier_fraction'] >= 0.6 and body['keypoints'] >= 15   # depth has holes
    assert h.node.counts['reacquired'] == 1
    for f in frames[4:7]:                   # tracked on from the new reference
        t = h.send(f)
        assert h.spin_until(lambda: h.got['pose'] and
                            stamp_to_seconds(h.got['pose'][-1].header.stamp) == pytest.approx(t))
        assert _close_to(h.got['pose'][-1], f.pose, trans=0.6e-3, rot=math.radians(0.3))
