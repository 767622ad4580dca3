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

"""One source for the world: the scenario gives every node its object, gripper and goal."""

import copy
import importlib
import math
from pathlib import Path

from conftest import flat_parameters
import pytest
import rclpy
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.ros.world import main, NODES, world_arguments, world_file_text, world_parameters
import yaml

CONFIG = Path(__file__).resolve().parents[1] / 'config'


def test_the_nodes_defaults_are_the_default_scenarios_world():
    """A node started alone with its own file works on the default object."""
    for node, params in world_parameters('default').items():
        table = importlib.import_module(f'tecpush_ros.nodes.{node}').PARAMETERS
        for name, value in params.items():
            if (node, name) == ('pybullet_sim', 'scenario'):
                assert table[name][0] == 'default'
                continue
            default = table[name][0]
            if isinstance(value, list):
                assert [float(v) for v in default] == pytest.approx(value), (node, name)
            else:
                assert default == pytest.approx(value) if isinstance(value, float) else \
                    default == value, (node, name, default, value)


def test_no_node_file_holds_the_world():
    """The per-node files hold only what is the node's own."""
    for node, params in world_parameters('default').items():
        if node == 'pybullet_sim':      # its scenario is its own: which world to simulate
            continue
        doc = yaml.safe_load((CONFIG / f'{node}.yaml').read_text())
        own = flat_parameters(doc[node]['ros__parameters'])
        assert not set(own) & set(params), (node, sorted(set(own) & set(params)))


def test_a_scenario_puts_its_world_in_every_node(tmp_path):
    raw = copy.deepcopy(load_scenario('default').raw)
    raw['mu_p'] = 'rubber'
    raw['goal'] = {'rotation_centre': [0.02, 0.3], 'angle': -0.5}
    raw['object']['initial_pose'] = [0.55, -0.02, 0.3]
    raw['gripper']['finger_radius'] = 0.008
    path = tmp_path / 'other.yaml'
    path.write_text(yaml.safe_dump(raw))
    w = world_parameters(str(path))
    assert set(w) == set(NODES)
    assert w['pybullet_sim'] == {'scenario': str(path)}
    assert w['tec_selector']['mu_p'] == w['pusher']['mu_p'] == \
        w['friction_estimator']['cone.mu_p'] == 0.70                 # the preset's value
    for node in ('tec_selector', 'pusher', 'friction_estimator', 'reorient'):
        assert w[node]['goal.rotation_centre'] == [0.02, 0.3]
        assert w[node]['goal.angle'] == -0.5
    assert w['pose_tracker']['reference.pose'] == [0.55, -0.02, 0.3]
    assert w['friction_estimator']['gripper.finger_radius'] == 0.008
    assert 'mu_g_weight' not in w['friction_estimator']     # no truth a user cannot configure
    assert 'goal.angle:=-0.5' in world_arguments(str(path))['reorient']


def test_the_world_file_is_a_ros_parameter_file_a_node_takes(tmp_path, capsys):
    """The printed file is read by rcl's parser; the node then holds the scenario's values."""
    from tecpush_ros.nodes.tec_selector import TecSelector
    raw = copy.deepcopy(load_scenario('default').raw)
    raw['mu_p'] = 0.55
    raw['goal'] = {'rotation_centre': [0.0, -0.3], 'angle': math.radians(-45.0)}
    path = tmp_path / 'world_test.yaml'
    path.write_text(yaml.safe_dump(raw))
    assert main([str(path)]) == 0
    text = capsys.readouterr().out
    assert text == world_file_text(str(path)) and '&' not in text     # no YAML anchors
    world = tmp_path / 'world.yaml'
    world.write_text(text)
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = TecSelector(context=context, cli_args=[
            '--ros-args', '--params-file', str(CONFIG / 'tec_selector.yaml'),
            '--params-file', str(world)])
        try:
            assert node.get_parameter('mu_p').value == 0.55
            assert node.get_parameter('goal.angle').value == pytest.approx(math.radians(-45))
            assert list(node.get_parameter('goal.rotation_centre').value) == [0.0, -0.3]
            assert node.get_parameter('sampling.resolution').value == 0.005   # its own file
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
