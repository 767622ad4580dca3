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

import math
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from tecpush_ros.core.geometry import wrap_angle
from tecpush_ros.ros.conversions import pose_to_pose2d
from test_pusher_node import _start, CLOCK_2X, Processes


def test_the_readme_sequence_with_the_tracker_in_the_loop():
    """Simulator, tracker, selector, pusher as the README starts them; one execute_tec."""
    sim_time = ['-p', 'use_sim_time:=true']
    # the simulator at twice real time: the README's commands, in half the test's time
    procs = [_start('pybullet_sim', '-p', 'real_time_factor:=2.0', '-p',
                    f'clock_rate:={CLOCK_2X}'),
             _start('pose_tracker', *sim_time),
             _start('tec_selector', *sim_time),
             _start('pusher', *sim_time, '-p', 'motion.push_speed:=0.05')]
    client = Processes('readme_client', procs)
    truth, tracked = [], []
    client.node.create_subscription(PoseStamped, 'sim/object_pose', truth.append, 10)
    client.node.create_subscription(PoseStamped, 'object/pose', tracked.append, 10)
    call = client.call
    try:
        end = time.monotonic() + 30.0   # until camera frames have reached the tracker
        ok, reg = call('pose_tracker/register_reference')
        while not ok and 'no complete frame' in reg['reason'] and time.monotonic() < end:
            time.sleep(0.5)
            ok, reg = call('pose_tracker/register_reference')
        assert ok, reg
        assert call('tec_selector/select')[0]
        # discovery between this client and the simulator can take longer than the calls
        assert client.wait(lambda: len(truth) > 5, 30.0), 'no sim/object_pose'
        start = np.array(pose_to_pose2d(truth[-1].pose))
        ok, res = call('pusher/execute_tec')
        assert ok, (res.get('failed_step'), res.get('reason'))
        seen = len(truth)
        assert client.wait(lambda: len(truth) > seen, 10.0)
        end = np.array(pose_to_pose2d(truth[-1].pose))
        turned = math.degrees(wrap_angle(end[2] - start[2]))
        assert turned == pytest.approx(60.0, abs=1.0)      # ground truth
        assert abs(res['yaw_error_deg']) < 1.0 and res['slip_mm'] < 2.0   # tracked
        assert len(tracked) > 100
    finally:
        client.close()
