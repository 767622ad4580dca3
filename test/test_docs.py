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

"""doc/nodes.md: the parameter tables are the code's, and every shipped parameter is in them."""

from pathlib import Path
import re

from conftest import flat_parameters
from tecpush_ros.tools import param_docs
import yaml

ROOT = Path(__file__).resolve().parents[1]


def test_the_parameter_tables_are_made_from_the_code():
    text = (ROOT / 'doc' / 'nodes.md').read_text()
    assert param_docs.updated(text) == text, 'run python -m tecpush_ros.tools.param_docs'
    assert param_docs.main(['--check', str(ROOT / 'doc' / 'nodes.md')]) == 0


def test_every_parameter_of_the_shipped_files_is_in_its_nodes_table():
    text = (ROOT / 'doc' / 'nodes.md').read_text()
    sections = dict(re.findall(r'### `(\w+)` parameters\n\n(.*?)(?=\n### |\n<!-- END)', text,
                               re.S))
    assert set(sections) == set(param_docs.NODES)
    for node in param_docs.NODES:
        raw = yaml.safe_load((ROOT / 'config' / f'{node}.yaml').read_text())
        names = set(flat_parameters(raw[node]['ros__parameters']))
        rows = set(re.findall(r'^\| `([^`]+)` \|', sections[node], re.M))
        assert names - {'use_sim_time'} <= rows, (node, sorted(names - rows))


def test_a_stale_table_is_found(tmp_path):
    doc = tmp_path / 'nodes.md'
    doc.write_text(param_docs.generated().replace('`0.38`', '`0.5`', 1))
    assert param_docs.main(['--check', str(doc)]) == 1
    assert param_docs.main([str(doc)]) == 0 and param_docs.main(['--check', str(doc)]) == 0
