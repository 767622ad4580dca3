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

"""The demo and bench tools (quick variants; the full benchmark runs in ``make bench``)."""

import json

from tecpush_ros.tools import bench, demo


def test_demo_prints_ranked_configurations_and_writes_plot(tmp_path, capsys):
    rc = demo.main(['--out', str(tmp_path), '--resolution', '0.005'])
    out = capsys.readouterr().out
    assert rc == 0
    assert 'achievable' in out and 'rank' in out
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary['success'] and summary['config']['stroke'] <= 0.14
    assert (tmp_path / 'tec_default.png').stat().st_size > 10000


def test_bench_tec_quick_writes_all_fields(tmp_path):
    path = tmp_path / 'tec.json'
    assert bench.main(['tec', '--quick', '--json', str(path)]) == 0
    res = json.loads(path.read_text())
    for key in ('candidates_per_s', 'naive_candidates_per_s', 'speedup', 'agreement'):
        assert key in res
    assert res['agreement'] == 1.0
    assert res['candidates'] > 1000 and res['naive_samples'] == 200
