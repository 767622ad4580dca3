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


def test_the_launch_description_has_the_nodes_and_arguments():
    if importlib.util.find_spec('launch_ros') is None:
        pytest.skip('launch_ros is not importable here (no ROS 2 install): on Jazzy it runs')
    from launch.actions import DeclareLaunchArgument
    from launch_ros.actions import Node
    spec = importlib.util.spec_from_file_location('reorient_launch', LAUNCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    ld = mod.generate_launch_description()
    args = {e.name for e in ld.entities if isinstance(e, DeclareLaunchArgument)}
    assert args == {'sim', 'use_sim_time', 'bag_directory', 'output_directory', 'namespace'}
    assert len([e for e in ld.entities if isinstance(e, Node)]) == len(EXECUTABLES)
