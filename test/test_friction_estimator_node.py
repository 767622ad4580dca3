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
import json
import os
import subprocess
import sys
import time

import numpy as np
from std_msgs.msg import String
from std_srvs.srv import Trigger
from tecpush_ros.core.scenario import load_scenario, scenario_from_dict
from tecpush_ros.nodes.params import LATCHED
from tecpush_ros.recording import read_bag
from tecpush_ros.tools.estimate_friction import estimate_from_bag
from test_pusher_node import _start, Processes
from visualization_msgs.msg import MarkerArray
import yaml


def test_the_estimate_finds_an_offset_com_and_the_selector_uses_it(tmp_path):
    raw = copy.deepcopy(load_scenario('default').raw)
    raw['object']['lead_blocks']['cells'] = [[0, 3], [1, 3]]     # CoM towards +x, -y
    raw['object']['texture'] = 'procedural'
    path = tmp_path / 'offset.yaml'
    path.write_text(yaml.safe_dump(raw))
    sc = scenario_from_dict(raw, 'offset')
    com = sc.com
    sim_time = ['-p', 'use_sim_time:=true']
    truth = ['-r', 'object/pose:=sim/object_pose']      # no tracker: the ground truth
    procs = [_start('pybullet_sim', '-p', f'scenario:={path}', '-p', 'camera_rate:=0.0'),
             _start('tec_selector', *sim_time),
             _start('pusher', *sim_time, *truth, '-p', 'motion.push_speed:=0.03'),
             _start('friction_estimator', *sim_time, *truth,
                    '-r', 'pusher/wrench:=sim/contact_wrench',
                    '-p', f'bag.directory:={tmp_path / "bags"}',
                    '-p', f'figure:={tmp_path / "fig7.png"}')]
    client = Processes('estimator_client', procs)
    call = client.call
    pushes, markers = [], []
    client.node.create_subscription(String, 'friction/push', pushes.append, 10)
    client.node.create_subscription(MarkerArray, 'friction/markers', markers.append, LATCHED)
    try:
        time.sleep(2.0)
        ok, est = call('friction_estimator/estimate', 400.0)
        assert ok, est
        assert len(est['pushes']) == 8 and all(p['poses'] > 20 for p in est['pushes'])
        assert np.linalg.norm(np.subtract(est['com'], com)) < 3e-3, (est['com'], com)
        # mu_g m g from the simulator's contact force, against the scenario's mu_g m g
        assert est['scale_source'] == 'force'
        true_scale = sc.mu_g * sc.total_mass * 9.80665
        assert abs(est['mu_g_weight'] - true_scale) < 0.1 * true_scale, est['mu_g_weight']
        assert client.wait(lambda: len(pushes) == 8 and markers, 10.0)
        assert {m.ns for m in markers[-1].markers} >= {'object', 'supports', 'com', 'l_g'}
        assert open(est['figure'], 'rb').read(8) == b'\x89PNG\r\n\x1a\n'
        time.sleep(1.0)
        ok, sel = call('tec_selector/select', 60.0)
        assert ok and sel['supports'] == 'friction/support_points', sel
    finally:
        client.close()
    # the recording: what the node took in and sent out, and the same estimate offline
    bag = read_bag(est['bag'])
    assert bag[None]['tecpush_ros.ended'] == 'completed'
    assert len(bag['/friction/push']) == 8 and len(bag['/friction/support_points']) == 1
    for topic in ('/sim/object_pose', '/pusher/pose', '/gripper/joint_states',
                  '/sim/contact_wrench'):
        stamps = [t for t, _ in bag[topic]]
        assert len(stamps) > 100 and stamps == sorted(stamps), topic
    fit, _, _, offline = estimate_from_bag(est['bag'])
    assert offline['com'] == est['com'] and offline['mu_g_weight'] == est['mu_g_weight']
    assert offline['residuals_mm'] == est['residuals_mm']
    assert offline['pushes'] == est['pushes'], (offline['pushes'], est['pushes'])
    assert offline['online_com_diff_m'] < 1e-12
    # and through the command line, with Lynch's LP instead: close, not equal
    exe = os.path.join(os.path.dirname(sys.executable), 'estimate_friction')
    run = subprocess.run([exe, est['bag'], '--method', 'lp', '--scenario', str(path)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    lp = json.loads(run.stdout)
    assert lp['method'] == 'lp' and np.linalg.norm(np.subtract(lp['com'], com)) < 3e-3
    assert os.path.getsize(lp['figure']) > 10000


def test_a_routine_stopped_by_sigterm_leaves_a_readable_bag(tmp_path):
    sim_time = ['-p', 'use_sim_time:=true']
    truth = ['-r', 'object/pose:=sim/object_pose']
    procs = [_start('pybullet_sim', '-p', 'camera_rate:=0.0'),
             _start('pusher', *sim_time, *truth, '-p', 'motion.push_speed:=0.05'),
             _start('friction_estimator', *sim_time, *truth,
                    '-p', f'bag.directory:={tmp_path}', '-p', 'bag.storage:=sqlite3')]
    client = Processes('estimator_sigterm_client', procs)
    pushes = []
    client.node.create_subscription(String, 'friction/push', pushes.append, 10)
    try:
        time.sleep(2.0)
        cli = client.node.create_client(Trigger, 'friction_estimator/estimate')
        assert cli.wait_for_service(timeout_sec=30.0)
        fut = cli.call_async(Trigger.Request())
        assert client.wait(lambda: pushes, 120.0), fut.result() if fut.done() else 'no push'
        procs[2].terminate()
        assert procs[2].wait(timeout=20) == 0
    finally:
        client.close()
    bags = list(tmp_path.glob('friction_*'))
    assert len(bags) == 1
    bag = read_bag(bags[0])
    assert bag[None]['tecpush_ros.ended'] == 'interrupted'
    assert len(bag['/friction/push']) >= 1 and len(bag['/sim/object_pose']) > 20
    assert '/friction/support_points' not in bag
