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

"""The demo's launcher: node command lines, and the nodes in one process (one executor)."""

import copy
import json
import os
import sys
import time

from geometry_msgs.msg import PoseArray
from rcl_interfaces.srv import GetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger
from tecpush_ros.core.scenario import load_scenario, share_directory
from tecpush_ros.ros.world import world_arguments
from tecpush_ros.tools.launcher import InProcess, node_command
import yaml

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)


def test_a_node_command_is_its_console_script_with_config_params_and_remaps():
    cmd = node_command('pusher', ['mu_p:=0.5'], ['object/pose:=x'], use_ros2=False)
    cfg = os.path.join(share_directory(), 'config', 'pusher.yaml')
    assert cmd == [os.path.join(os.path.dirname(sys.executable), 'pusher'), '--ros-args',
                   '--params-file', cfg, '-p', 'mu_p:=0.5', '-r', 'object/pose:=x']
    assert os.path.isfile(cfg)
    assert node_command('pusher', use_ros2=True)[:4] == ['ros2', 'run', 'tecpush_ros', 'pusher']


def test_the_scenarios_arm_goes_to_the_pusher(tmp_path):
    raw = copy.deepcopy(load_scenario('default').raw)
    assert 'arm.model:=none' in world_arguments('default')['pusher']
    raw['arm'] = {'model': 'panda', 'base': [0.1, -0.2, 0.5]}
    path = tmp_path / 'panda.yaml'
    path.write_text(yaml.safe_dump(raw))
    params = world_arguments(str(path))
    assert 'arm.model:=panda' in params['pusher']
    assert 'arm.base:=[0.1, -0.2, 0.5]' in params['pusher']
    assert params['pybullet_sim'] == [f'scenario:={path}']


def test_nodes_in_one_process_take_their_arguments_serve_and_stop_with_code_0():
    procs = InProcess()
    context = rclpy.Context()
    rclpy.init(context=context)
    client = rclpy.create_node('launcher_test_client', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(client)
    selected = []
    client.create_subscription(PoseArray, 'picked', selected.append, LATCHED)
    try:
        # the shipped config, a parameter override and a remap, as on a command line
        node = procs.start('tec_selector', ['mu_p:=0.55'], ['tec/selected:=picked'])
        assert node.get_parameter('mu_p').value == 0.55
        assert node.get_parameter('gripper.max_stroke').value == 0.14      # from the config
        get = client.create_client(GetParameters, 'tec_selector/get_parameters')
        select = client.create_client(Trigger, 'tec_selector/select')
        assert get.wait_for_service(timeout_sec=20.0) and select.wait_for_service(20.0)
        fut = get.call_async(GetParameters.Request(names=['mu_p']))
        while not fut.done():
            executor.spin_once(timeout_sec=0.05)
        assert fut.result().values[0].double_value == 0.55
        fut = select.call_async(Trigger.Request())
        end = time.monotonic() + 30.0
        while not (fut.done() and selected) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        assert fut.result().success, fut.result().message
        assert json.loads(fut.result().message)['achievable'] > 0
        assert len(selected[-1].poses) == 2          # the two contacts, on the remapped topic
        assert procs.dead() == {}
    finally:
        executor.shutdown()
        client.destroy_node()
        rclpy.try_shutdown(context=context)
        codes = procs.stop()
    assert codes == {'tec_selector': 0}
    assert not procs.context.ok()
