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

"""The README's closed loop: simulator, tracker, selector and pusher as separate processes."""

import json
import math
import subprocess
import threading
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger
from tecpush_ros.conversions import pose_to_pose2d
from tecpush_ros.core.geometry import wrap_angle
from test_pusher_node import _start


def test_the_readme_sequence_with_the_tracker_in_the_loop():
    """Simulator, tracker, selector, pusher as the README starts them; one execute_tec."""
    sim_time = ['-p', 'use_sim_time:=true']
    procs = [_start('pybullet_sim'), _start('pose_tracker', *sim_time),
             _start('tec_selector', *sim_time),
             _start('pusher', *sim_time, '-p', 'motion.push_speed:=0.05')]
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('readme_client', context=context)
    truth, tracked = [], []
    node.create_subscription(PoseStamped, 'sim/object_pose', truth.append, 10)
    node.create_subscription(PoseStamped, 'object/pose', tracked.append, 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()

    def call(service, timeout=120.0):
        cli = node.create_client(Trigger, service)
        assert cli.wait_for_service(timeout_sec=30.0), service
        fut = cli.call_async(Trigger.Request())
        end = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < end:
            time.sleep(0.05)
        assert fut.done(), f'{service} did not answer'
        return fut.result().success, json.loads(fut.result().message)
    try:
        end = time.monotonic() + 30.0   # until camera frames have reached the tracker
        ok, reg = call('pose_tracker/register_reference')
        while not ok and 'no complete frame' in reg['reason'] and time.monotonic() < end:
            time.sleep(0.5)
            ok, reg = call('pose_tracker/register_reference')
        assert ok, reg
        assert call('tec_selector/select')[0]
        time.sleep(1.0)
        start = np.array(pose_to_pose2d(truth[-1].pose))
        ok, res = call('pusher/execute_tec')
        assert ok, (res.get('failed_step'), res.get('reason'))
        end = np.array(pose_to_pose2d(truth[-1].pose))
        turned = math.degrees(wrap_angle(end[2] - start[2]))
        assert turned == pytest.approx(60.0, abs=1.0)      # ground truth
        assert abs(res['yaw_error_deg']) < 1.0 and res['slip_mm'] < 2.0   # tracked
        assert len(tracked) > 100
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        thread.join(timeout=10)
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
