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

"""Licence headers where ament_copyright is not installed: every Python file is Apache-2.0."""

import pathlib
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[1]
HEADER = (ROOT / 'test' / 'test_license_headers.py').read_text().split('\n\n')[0]


def _python_files():
    out = subprocess.run(['git', 'ls-files', '*.py'], cwd=ROOT, capture_output=True,
                         text=True)
    files = [ROOT / f for f in out.stdout.split()] if out.returncode == 0 else []
    return files or sorted(p for p in ROOT.rglob('*.py') if '.venv' not in p.parts)


def test_header_is_apache():
    assert 'Licensed under the Apache License, Version 2.0' in HEADER
    assert HEADER.startswith('# Copyright 2026 The tecpush_ros Authors')


def test_every_python_file_has_the_header():
    files = _python_files()
    assert len(files) > 10
    missing = [str(f.relative_to(ROOT)) for f in files if not f.read_text().startswith(HEADER)]
    assert not missing, f'files without the Apache-2.0 header: {missing}'


def test_package_xml_and_license_agree():
    assert '<license>Apache-2.0</license>' in (ROOT / 'package.xml').read_text()
    assert 'Apache License' in (ROOT / 'LICENSE').read_text()


def test_package_xml_declares_every_ros_package_the_code_imports():
    # every top-level import of a ROS package in tecpush_ros/ (the launch file's launch and
    # launch_ros included) is an exec_depend of package.xml, and the description says what
    # ships, not what is still to come
    import ast
    import xml.etree.ElementTree as ET
    root = ET.parse(ROOT / 'package.xml').getroot()
    deps = {e.text for e in root.iter('exec_depend')}
    ros = {'rclpy', 'launch', 'launch_ros', 'tf2_ros', 'message_filters', 'ament_index_python'}
    used = set()
    for f in (ROOT / 'tecpush_ros').rglob('*.py'):
        for node in ast.walk(ast.parse(f.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
            for name in names:
                top = name.split('.')[0]
                if top in ros or name.endswith(('.msg', '.srv')) or '.msg.' in name:
                    used.add(top)
    assert {'launch', 'launch_ros', 'rclpy', 'std_srvs', 'geometry_msgs'} <= used
    assert used <= deps, sorted(used - deps)
    assert 'still to come' not in root.find('description').text
