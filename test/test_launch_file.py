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

"""The launch file: its nodes and arguments, where launch_ros is importable (a Jazzy install)."""

import ast
import importlib.util
from pathlib import Path

import pytest

LAUNCH = Path(__file__).resolve().parents[1] / 'tecpush_ros' / 'launch' / 'reorient.launch.py'
EXECUTABLES = {'pybullet_sim', 'pose_tracker', 'tec_selector', 'pusher', 'friction_estimator',
               'reorient'}


def test_the_launch_file_names_every_installed_node():
    """Without launch_ros: the file parses and names executables that setup.py installs."""
    tree = ast.parse(LAUNCH.read_text())
    names = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
             and isinstance(n.value, str)}
    assert EXECUTABLES <= names
    setup = (LAUNCH.parents[2] / 'setup.py').read_text()
    assert all(f"'{e} = tecpush_ros.nodes.{e}:main'" in setup for e in EXECUTABLES)
    assert "'/launch', glob('tecpush_ros/launch/*.launch.py')" in setup


def test_the_launch_file_gives_every_node_the_scenarios_world():
    """Without launch_ros: each node's parameters are its file, then ``world_parameters``."""
    text = LAUNCH.read_text()
    tree = ast.parse(text)
    calls = [n.func.id for n in ast.walk(tree) if isinstance(n, ast.Call)
             and isinstance(n.func, ast.Name)]
    assert 'world_parameters' in calls and 'OpaqueFunction' in calls
    assert "DeclareLaunchArgument('scenario', default_value='default'" in text
    assert 'world[name]' in text and "world['pybullet_sim']" in text


def test_the_launch_description_has_the_nodes_and_arguments(tmp_path):
    if importlib.util.find_spec('launch_ros') is None:
        pytest.skip('launch_ros is not importable here (no ROS 2 install): on Jazzy it runs')
    import copy

    from launch import LaunchContext
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch_ros.actions import Node
    from tecpush_ros.core.scenario import load_scenario
    import yaml
    spec = importlib.util.spec_from_file_location('reorient_launch', LAUNCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    ld = mod.generate_launch_description()
    args = {e.name for e in ld.entities if isinstance(e, DeclareLaunchArgument)}
    assert args == {'scenario', 'sim', 'use_sim_time', 'bag_directory', 'output_directory',
                    'namespace'}
    assert len([e for e in ld.entities if isinstance(e, OpaqueFunction)]) == 1
    raw = copy.deepcopy(load_scenario('default').raw)
    raw['mu_p'] = 0.7
    path = tmp_path / 'rubber.yaml'
    path.write_text(yaml.safe_dump(raw))
    context = LaunchContext()
    for arg in ld.entities:
        if isinstance(arg, DeclareLaunchArgument):
            context.launch_configurations[arg.name] = ''
    context.launch_configurations.update(scenario=str(path), sim='true', use_sim_time='true')
    nodes = mod._nodes(context)
    assert all(isinstance(n, Node) for n in nodes) and len(nodes) == len(EXECUTABLES)
