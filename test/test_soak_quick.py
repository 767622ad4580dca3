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

"""
The quick soak (``bench soak --quick``): five trials over six processes, then each fault once.

About 6 min on an idle two-core machine, beside a suite of 8: marked ``soak``, which
``setup.cfg`` leaves out of a plain ``pytest`` (and so of ``make test`` and ``colcon test``);
``make test-soak`` runs it, and ``.ci/run`` after ``make test``.  The flood's target (the
tracker's pose rate kept within 10 %) is missed on two cores and is not asserted: the README's
Benchmarks section measures why.
"""

import pytest
from tecpush_ros.bench.soak import bench_soak, FAULTS, SOAK_TARGETS
from tecpush_ros.bench.stats import is_rate, meets

pytestmark = pytest.mark.soak


def _why(row):
    return row['failed_step'], row['reason']


def test_the_quick_soak_survives_every_fault_and_loses_nothing(tmp_path):
    res = bench_soak(trials=5, quick=True, out=str(tmp_path / 'soak'))
    assert not res['interrupted']
    # graded on the simulator's ground truth; reorient's answer agreed with it every time
    assert res['trials'] == 5 and res['success_rate'] == 1.0, [_why(r) for r in res['rows']]
    assert res['success_rate_ci'][0] > 0.5 and res['answer_disagrees_with_truth'] == 0
    assert all(abs(r['truth_yaw_error_deg']) < 5.0 and r['truth_slip_mm'] < 5.0
               for r in res['rows']), res['rows']
    assert set(res['exit_codes'].values()) == {0}, res['exit_codes']
    # the soak's own targets, but the flood's (missed, above) and the drift (two trials
    # against two mean little): crashes, memory, files, bag messages lost, faults survived
    for key, op, bound in SOAK_TARGETS:
        if key in ('malformed_rate_drop_pct', 'trial_s_drift_pct'):
            continue
        if is_rate(res, key):      # a rate target is met only at n >= 50: its value here
            assert res[key] >= bound, (key, res[key])
        else:
            assert meets(res, key, op, bound), (key, res[key], res['rss_growth_mb'])
    assert res['open_fds_growth_max'] == 0, res['open_fds_growth']    # none closed either
    # every trial's bag read back by rosbags
    assert res['bags'] == res['bags_readable'] == 5
    faults = {f['fault']: f for f in res['faults']}
    assert list(faults) == list(FAULTS) and res['faults_tried'] == len(FAULTS)
    # each fault followed by a normal trial that succeeded, the nodes all alive
    assert res['faults_survived'] == len(FAULTS), {
        n: _why(f['next_trial']) for n, f in faults.items() if not f['survived']}
    # what each fault did to its own trial
    for name in ('tracker_restart', 'camera_silent'):     # the pusher's watch stopped the push
        row = faults[name]['trial']
        assert not row['success'] and row['failed_step'] == 'execute', (name, _why(row))
        assert 'tracking lost' in row['reason'], (name, row['reason'])
    assert faults['sim_pause']['trial']['success'], _why(faults['sim_pause']['trial'])
    term = faults['orchestrator_sigterm']
    assert term['exit_code'] == 0 and term['others_alive'] and term['selector_answered']
    assert term['bag_readable'] and term['bag_detail']['ended'] == 'interrupted', term
    flood = faults['malformed_flood']
    assert res['malformed_messages_sent'] == flood['flood']['sent'] > 10000, flood['flood']
    assert flood['pose_rate_before_hz'] > 5.0      # the tracker was posing before the flood
    many = faults['concurrent_clients']
    assert many['accepted'] == 1 and many['refused_busy'] == 9, many
    assert many['refusal'].startswith('busy') and many['trial']['success']
