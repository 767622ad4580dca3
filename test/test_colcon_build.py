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

"""``colcon build`` installs every console script, the share files and the ament marker."""

import configparser
import os
import pathlib
import re
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def console_scripts():
    text = (ROOT / 'setup.py').read_text()
    return re.findall(r"'(\w+) = tecpush_ros\.", text)


def test_setup_cfg_puts_scripts_where_ros2_run_looks():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / 'setup.cfg')
    assert cfg['develop']['script_dir'] == '$base/lib/tecpush_ros'
    assert cfg['install']['install_scripts'] == '$base/lib/tecpush_ros'


def test_colcon_build_installs_package(tmp_path):
    colcon = shutil.which('colcon', path=os.path.dirname(sys.executable)) or shutil.which(
        'colcon')
    if colcon is None:
        pytest.skip('colcon is not installed')
    src = tmp_path / 'src' / 'tecpush_ros'
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        '.venv', '.git', 'build', 'install', 'log', 'out', '__pycache__', '*.egg-info',
        '.pytest_cache', '.hypothesis'))
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep
               + os.environ.get('PATH', ''))
    proc = subprocess.run(
        [colcon, 'build', '--base-paths', str(tmp_path / 'src'),
         '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install'),
         '--event-handlers', 'console_direct-'],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    prefix = tmp_path / 'install' / 'tecpush_ros'
    scripts = console_scripts()
    assert {'tec_selector', 'pybullet_sim', 'pose_tracker', 'demo', 'bench'} <= set(scripts)
    for name in scripts:
        exe = prefix / 'lib' / 'tecpush_ros' / name
        assert exe.is_file() and os.access(exe, os.X_OK), f'{exe} missing'
    share = prefix / 'share' / 'tecpush_ros'
    assert (share / 'package.xml').is_file()
    for node in ('tec_selector', 'pybullet_sim', 'pose_tracker'):
        assert (share / 'config' / f'{node}.yaml').is_file()
    assert (share / 'config' / 'scenarios' / 'default.yaml').is_file()
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'tecpush_ros'
    assert marker.is_file()
