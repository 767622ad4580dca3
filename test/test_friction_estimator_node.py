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

"""The friction_estimator over real rclpy: eight pushes through the pusher, then the selector."""

import copy
import time

import numpy as np
from tecpush_ros.core.scenario import load_scenario, scenario_from_dict
from test_pusher_node import _start, Processes
import yaml


def test_the_estimate_finds_an_offset_com_and_the_selector_uses_it(tmp_path):
    raw = copy.deepcopy(load_scenario('default').raw)
    raw['object']['lead_blocks']['cells'] = [[0, 3], [1, 3]]     # CoM towards +x, -y
    raw['object']['texture'] = 'procedural'
    path = tmp_path / 'offset.yaml'
    path.write_text(yaml.safe_dump(raw))
    com = scenario_from_dict(raw, 'offset').com
    sim_time = ['-p', 'use_sim_time:=true']
    truth = ['-r', 'object/pose:=sim/object_pose']      # no tracker: the ground truth
    procs = [_start('pybullet_sim', '-p', f'scenario:={path}', '-p', 'camera_rate:=0.0'),
             _start('tec_selector', *sim_time),
             _start('pusher', *sim_time, *truth, '-p', 'motion.push_speed:=0.03'),
             _start('friction_estimator', *sim_time, *truth)]
    client = Processes('estimator_client', procs)
    call = client.call
    try:
        time.sleep(2.0)
        ok, est = call('friction_estimator/estimate', 400.0)
        assert ok, est
        assert len(est['pushes']) == 8 and all(p['poses'] > 20 for p in est['pushes'])
        assert np.linalg.norm(np.subtract(est['com'], com)) < 3e-3, (est['com'], com)
        time.sleep(1.0)
        ok, sel = call('tec_selector/select', 60.0)
        assert ok and sel['supports'] == 'friction/support_points', sel
    finally:
        client.close()
