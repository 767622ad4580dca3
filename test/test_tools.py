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
import math

import pytest

from tecpush_ros.bench import cli as bench, pusher as pusher_bench, simulator, stats, tracker
from tecpush_ros.tools import demo


def test_demo_prints_ranked_configurations_and_writes_plot(tmp_path, capsys):
    rc = demo.main(['--parts', '--out', str(tmp_path), '--resolution', '0.005'])
    out = capsys.readouterr().out
    assert rc == 0
    assert 'achievable' in out and 'rank' in out
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary['success'] and summary['config']['stroke'] <= 0.14
    assert (tmp_path / 'tec_default.png').stat().st_size > 10000


def test_bench_tec_quick_writes_all_fields(tmp_path):
    path = tmp_path / 'tec.json'
    bench.main(['tec', '--quick', '--json', str(path)])   # speed targets: the full run only
    res = json.loads(path.read_text())
    for key in ('candidates_per_s', 'naive_candidates_per_s', 'nnls_candidates_per_s',
                'speedup', 'speedup_vs_lp', 'agreement'):
        assert key in res
    # The closed form agrees with both per-candidate references, at random and at the boundary.
    for key in ('agreement', 'nnls_agreement', 'boundary_agreement', 'boundary_nnls_agreement'):
        assert res[key] == 1.0, key
    assert res['candidates'] > 1000 and res['naive_samples'] == 200
    assert res['boundary_samples'] == 100 and res['boundary_max_abs_margin'] < 0.01
    assert res['nnls_candidates_per_s'] > res['naive_candidates_per_s']


def test_demo_simulated_push_is_tracked(tmp_path, capsys):
    rc = demo.main(['--parts', '--out', str(tmp_path), '--resolution', '0.01'])
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 0
    sim = summary['sim']
    assert abs(sim['pushed_m'] - 0.03) < 2e-3 and sim['slip_mm'] < 1.0
    assert sim['lost_frames'] == 0 and sim['track_err_mm_median'] < 0.5
    assert (tmp_path / 'sim_default.png').stat().st_size > 10000


def test_demo_fast_runs_the_simulator_as_fast_as_it_can_and_says_the_factor(
        monkeypatch, capsys):
    seen = {}

    def fake_loop(scenario, out, angle, echo, single_process, real_time_factor):
        seen['real_time_factor'] = real_time_factor
        return {'success': True, 'real_time_factor_reached': 2.5, 'exit_codes': {}}, 0
    monkeypatch.setattr(demo, 'loop', fake_loop)
    assert demo.main(['--fast']) == 0 and seen['real_time_factor'] == 0.0
    assert 'simulated 2.50 x real time' in capsys.readouterr().out
    assert demo.main(['--real-time-factor', '2']) == 0 and seen['real_time_factor'] == 2.0
    assert demo.main([]) == 0 and seen['real_time_factor'] == 1.0
    for bad in ('nan', '-1'):
        with pytest.raises(SystemExit):
            demo.main(['--real-time-factor', bad])


def test_bench_sim_quick_meets_the_fidelity_targets(tmp_path):
    path = tmp_path / 'sim.json'
    bench.main(['sim', '--quick', '--json', str(path)])   # speed targets: the full run only
    res = json.loads(path.read_text())
    speed = set(simulator.SPEED_KEYS)
    assert {key for key, _, _ in simulator.SIM_TARGETS} >= speed
    for key, op, bound in simulator.SIM_TARGETS:
        if key in speed:      # measured, but how fast depends on what else the machine runs
            assert res[key] > 0, key
        else:
            assert stats.meets(res, key, op, bound), (key, res.get(key))
    assert len(res['paths']) == 4
    # the coupled step's cost, bounded by its tries, on a push that sticks and one that slides
    # (by the truth: the rejected configuration failed the paper's criteria)
    assert 1 <= res['friction_tries_max'] <= res['friction_max_iter'] == 8
    for name in ('sticking', 'sliding'):
        assert 1.0 <= res[f'{name}_friction_tries_mean'] <= 8.0, name
    # Load transfer shows up in the loads pybullet gave the feet while the fingers pushed.
    assert res['load_ratio_max'] > 1.05 and res['load_ratio_min'] < 0.95
    # pybullet's own friction is measured beside it: right magnitude, wrong direction.
    native = res['pybullet_cone_friction']
    assert native['foot_magnitude_err_pct_max'] < 0.1
    assert native['foot_direction_err_deg_median'] > 1 and native['friction_force_err_pct_max'] > 5


def test_bench_pusher_quick_meets_its_targets_on_the_ground_truth(tmp_path):
    path = tmp_path / 'pusher.json'
    assert bench.main(['pusher', '--quick', '--json', str(path)]) == 0
    res = json.loads(path.read_text())
    assert res['pass'] and res['completed'] == res['trials'] == 1
    for key, op, bound in pusher_bench.PUSHER_TARGETS:
        assert stats.meets(res, key, op, bound), (key, res.get(key))
    # the injected slip was stopped by the watch on tracked poses, not by the end of the plan
    (abort,) = res['aborts']
    assert abort['stopped'] and abort['reason'].startswith('slip')


def test_bench_friction_noise_quick_grows_with_the_noise(tmp_path):
    path = tmp_path / 'noise.json'
    assert bench.main(['friction_noise', '--quick', '--json', str(path)]) == 0
    clean, noisy = json.loads(path.read_text())['levels']
    assert clean['sigma_mm'] == 0.0 and noisy['sigma_mm'] == 0.2
    # noise-free pushes of feet off the grid: the CoM exactly (the centre of friction of the
    # fitted weights), l_g within a fraction of a degree
    assert clean['qp_com_err_mm'] < 0.05 and clean['qp_lg_angle_err_deg'] < 0.3
    assert clean['qp_com_err_mm'] < noisy['qp_com_err_mm'] < 3.0
    assert noisy['qp_lg_angle_err_deg'] < 2.0


def test_bench_tracker_quick_is_accurate_and_loses_nothing(tmp_path):
    path = tmp_path / 'tracker.json'
    bench.main(['tracker', '--quick', '--json', str(path)])
    res = json.loads(path.read_text())
    for key in ('median_ms', 'p95_ms', 'naive_median_ms', 'speedup', 'trans_err_mm',
                'rot_err_deg', 'lost_frames'):
        assert key in res
    assert res['trans_err_mm'] <= 0.5 and res['rot_err_deg'] <= 0.1
    assert res['variants']['optimised']['lost_frames_at_most_half_occluded'] == 0
    assert res['naive_trans_err_mm'] <= 0.5
    # The grid's quick corner: a repetitive top, a far camera, noisy depth, a wrong object;
    # whatever else, never a confident wrong pose.
    assert set(res['grid']) == set(tracker.QUICK_CONDITIONS)
    assert res['grid_false_poses'] == 0 and res['grid_lost_where_paper_tracks'] == 0
    assert res['grid_slowest_condition'] in res['grid']
    assert res['grid_max_median_cpu_ms'] == max(r['median_ms'] for r in res['grid'].values())
    assert res['grid']['wrong_object']['lost_frames'] == res['grid']['wrong_object']['frames'] - 1
    assert res['grid']['depth_4mm']['registration']['refine']
    assert res['grid']['coffee_0.8m']['registration']['scale'] == 1.0
    # Where something can be tracked, the per-condition targets of issue 10 (a sparse texture
    # from 0.8 m: 1 mm / 0.2 deg; noisy depth from 0.3 m: 0.5 mm / 0.1 deg, nothing lost).
    far, noisy = res['grid']['coffee_0.8m'], res['grid']['depth_4mm']
    assert far['trans_err_mm_max'] <= 1.0 and far['rot_err_deg_max'] <= 0.2
    assert noisy['trans_err_mm_max'] <= 0.5 and noisy['rot_err_deg_max'] <= 0.1
    assert noisy['lost_frames'] == 0
    assert res['grid']['checkerboard_0.3m']['registration']['repetition_ncc'] >= 0.8


class _FastClock:
    """A wall clock that barely moves: the node seems to run thousands of times real time."""

    def __init__(self):
        self.t = 0.0

    def perf_counter(self):
        self.t += 1e-6
        return self.t


def test_node_real_time_factor_is_bounded_in_sim_time(monkeypatch):
    # Issue 18: the push used to last 5 *wall* seconds, so a fast machine commanded the finger
    # past the workspace (SetpointRefused).  With the clock nearly frozen the old loop never
    # ends inside the workspace; the bounded one pushes 0.5 sim seconds and returns.
    monkeypatch.setattr(simulator, 'time', _FastClock())
    rtf = simulator.node_real_time_factor('default', 0.5)
    assert rtf > 100.0


def test_a_failed_measurement_keeps_the_other_fields(tmp_path, monkeypatch, capsys):
    # bench sim's harness: the measurements stood in for by known answers (the real ones run
    # in test_bench_sim_quick_meets_the_fidelity_targets), two of them failing
    from tecpush_ros.bench import fidelity

    def broken(*args, **kwargs):
        raise RuntimeError('simulated failure')

    grid = {'friction_force_err_pct_max': 0.4, 'friction_moment_err_pct_max': 0.5,
            'friction_direction_err_deg_max': 0.2, 'friction_force_err_pct_worst_at': 'a',
            'friction_moment_err_pct_worst_at': 'b', 'friction_direction_err_deg_worst_at': 'c',
            'load_ratio_min': 0.9, 'load_ratio_max': 1.1, 'paths': [{}], 'friction_tries_max': 3}
    monkeypatch.setattr(fidelity, 'friction_grid', lambda *a, **k: dict(grid))
    monkeypatch.setattr(fidelity, 'step_load_creep', lambda *a, **k: {
        'creep_mm_max': 0.001, 'release_jump_mm_max': 0.002})
    monkeypatch.setattr(fidelity, 'finger_slip_onset',
                        lambda sc, mu_p: math.degrees(math.atan(float(mu_p))) + 0.1)
    monkeypatch.setattr(fidelity, 'collision_gap_errors', lambda sc: 2e-6)
    monkeypatch.setattr(fidelity, 'pybullet_friction', lambda sc: {'foot_magnitude_err_pct_max':
                                                                   0.01})
    monkeypatch.setattr(fidelity, 'speed', lambda sc, s, render: (3.0 if render else 9.0, 12.0))
    monkeypatch.setattr(simulator, 'step_cost', lambda *a, **k: {
        name: {'sim_s_per_cpu_s_min': 2.0, 'friction_tries_mean': 1.5,
               'friction_tries_max': 5} for name in ('sticking', 'sliding')})
    monkeypatch.setattr(simulator, 'node_real_time_factor', broken)
    monkeypatch.setattr(simulator, 'arm_trial', broken)
    path = tmp_path / 'sim.json'
    rc = bench.main(['sim', '--quick', '--json', str(path)])
    res = json.loads(path.read_text())
    assert rc == 1 and res['pass'] is False
    assert res['node_real_time_factor'] is None and res['arm_tcp_err_mm_p95'] is None
    assert 'simulated failure' in res['errors']['node_real_time_factor']
    assert 'simulated failure' in res['errors']['arm']
    assert set(res['errors']) == {'node_real_time_factor', 'arm'}
    # every other field as its measurement gave it
    assert res['real_time_factor'] == 3.0 and res['render_ms'] == 12.0
    assert res['physics_only_real_time_factor'] == 9.0
    assert res['friction_force_err_pct_max'] == 0.4 and res['load_ratio_max'] == 1.1
    assert res['arm_friction_force_err_pct_max'] == 0.4
    assert res['creep_mm_max'] == 0.001 and res['collision_gap_err_mm'] == pytest.approx(2e-3)
    assert res['finger_slip_onset_err_deg_max'] == pytest.approx(0.1)
    assert res['sticking_real_time_factor'] == 2.0 and res['friction_tries_max'] == 5
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ['bench sim: node_real_time_factor failed: RuntimeError: simulated failure',
                   'bench sim: arm failed: RuntimeError: simulated failure']


def test_bench_transport_quick_delivers_every_frame_across_processes(tmp_path):
    path = tmp_path / 'transport.json'
    rc = bench.main(['transport', '--quick', '--json', str(path)])
    res = json.loads(path.read_text())
    assert rc == 0, res
    for key in ('camera_hz', 'pose_hz', 'pose_frame_ratio', 'latency_ms_p95'):
        assert res[key] is not None
    # The rate by the frames' stamps: the wall rate (camera_hz) depends on how fast this
    # machine runs the simulator, so it is reported by the bench and not asserted here.
    assert res['colour_frames'] >= 50 and res['camera_hz'] > 0
    assert res['camera_hz_sim'] == pytest.approx(16.7, rel=0.02)
    assert res['pose_frame_ratio'] >= 0.95   # the 0.98 target is the full run's (make bench)
    assert res['pushed_m'] > 0.005 and res['exit_codes'] == [0, 0]


def test_bench_verdict_quick_pushes_one_configuration_of_each_verdict(tmp_path):
    path = tmp_path / 'verdict.json'
    assert bench.main(['verdict', '--quick', '--json', str(path)]) == 0
    res = json.loads(path.read_text())
    assert [t['verdict'] for t in res['trials']] == ['achievable', 'not_sticking']
    assert res['achievable_success_rate'] == 1.0 and res['achievable_success_rate_n'] == 1
    assert res['agreement'] == sum(t['agrees'] for t in res['trials']) / 2
    # one trial a class: the rate target is not called met under 50 trials
    assert not res['pass'] and res['targets'] == {
        'achievable_success_rate >= 1': 'too few trials (1 < 50)'}


def test_bench_plan_quick_reaches_its_goal_on_the_truth(tmp_path):
    path = tmp_path / 'plan.json'
    assert bench.main(['plan', '--quick', '--json', str(path)]) == 0
    out = json.loads(path.read_text())
    assert out['goals'] == 1 and out['reached_rate'] == 1.0
    row = out['rows'][0]
    assert row['reached'] and row['position_error_mm'] < 2.0 and abs(row['yaw_error_deg']) < 2
    assert row['plans'] and all(m > 0 for _, m in row['plans'][0]['steps'])
    assert out['plan_ms_p95'] > 0 and out['median_steps'] >= 1


def test_bench_robust_quick_selects_three_ways_from_one_estimate_judged_on_the_truth(tmp_path):
    path = tmp_path / 'robust.json'
    bench.main(['robust', '--quick', '--json', str(path)])
    out = json.loads(path.read_text())
    assert out['scenes'] == 1 and out['estimated'] == 1, out.get('not_estimated')
    assert out['push_speed'] == 0.02      # the estimator node's speed, not the bench's 0.01
    row = out['rows'][0]
    assert row['com_err_mm'] < 5.0 and row['com_spread_mm'] >= 0.0
    for which in ('point', 'robust', 'robust_bootstrap'):
        r = row[which]
        assert 0.0 < r['probability'] <= 1.0 and r['worst_margin'] <= max(r['margin'], 0.0)
        # the simulator's truth judges it: under 5 deg and 5 mm
        assert r['success'] == (abs(r['yaw_error_deg']) < 5.0 and r['slip_mm'] < 5.0)
    # robust ranks by positive worst margin, then probability: never below the point choice
    rob, pt = row['robust'], row['point']
    assert (max(rob['worst_margin'], 0.0), rob['probability']) >= (
        max(pt['worst_margin'], 0.0), pt['probability'])
    assert out['success_rate_robust'] == float(row['robust']['success'])
    assert out['robust_minus_point'] == out['success_rate_robust'] - out['success_rate_point']


def test_bench_grip_quick_reads_the_jaws_forces_through_a_first_choice(tmp_path):
    path = tmp_path / 'grip.json'
    assert bench.main(['grip', '--quick', '--json', str(path)]) == 0
    out = json.loads(path.read_text())
    (row,) = out['rows']
    assert out['trials'] == 1 and row['readings'] > 100
    # graded on the simulator's truth by the paper's criteria
    assert row['success'] == (abs(row['yaw_error_deg']) < 5.0 and row['slip_mm'] < 5.0)
    assert 0.0 < row['corner_deg'] < 180.0 and 0.0 <= row['psi1_deg'] <= 90.0
    assert row['cone_deg'] == pytest.approx(math.degrees(math.atan(row['mu_p'])))
    assert min(row['normal_n_median']) > 0.0 and 0.0 <= row['squeeze_n_median']
    assert row['squeeze_n_median'] <= row['squeeze_n_max'] <= 40.0     # the drives' force
    assert all(0.0 <= u <= 1.0 + 1e-6 for u in row['use_median'])      # within the cone
    assert out['rule'] == 'exists' and row['force_ratio'] >= 1.0


def test_bench_grip_quick_pushes_the_first_choice_of_the_rule_asked_for(tmp_path):
    from tecpush_ros.core.tec import GRIP_FORCE_RATIO
    path = tmp_path / 'grip.json'
    assert bench.main(['grip', '--quick', '--rule', 'grip', '--seed', '1', '--json',
                       str(path)]) == 0
    out = json.loads(path.read_text())
    (row,) = out['rows']
    assert out['rule'] == 'grip' and out['seed'] == 1
    assert 1.0 <= row['force_ratio'] <= GRIP_FORCE_RATIO       # the rule's bound holds
    assert row['success'] == (abs(row['yaw_error_deg']) < 5.0 and row['slip_mm'] < 5.0)
    with pytest.raises(SystemExit):
        bench.main(['trial', '--rule', 'grip'])                # grip's option only


def test_bench_stops_quick_every_busy_stop_is_clean_and_its_bags_readable(tmp_path):
    # Each node asked its waiting service with nobody to answer, fed junk and a jumping
    # /clock, then stopped by SIGINT, SIGINT twice and SIGTERM: every exit 0 (the full run of
    # make bench stops each 100 times; before the shutdown fixes 2 of 65 stops crashed).
    path = tmp_path / 'stops.json'
    rc = bench.main(['stops', '--quick', '--json', str(path)])
    res = json.loads(path.read_text())
    assert rc == 0 and res['pass'], res
    assert res['nodes'] == ['friction_estimator', 'reorient'] and res['stops'] == 3
    for name in res['nodes']:
        assert res['exit_codes'][name] == {'0': 3}, res['failures']
        assert res['service_called'][name] == 3, res   # each stop found its node busy
    assert res['crashes'] == 0 and res['bags_unreadable'] == []
    assert res['bags'] == {'friction_estimator': 3, 'reorient': 3}   # each one's, read back
    # with the trial's result in it, and no error of the shutdown in any log (before: the
    # result published after the signal had shut the context down, 'never retrieved')
    assert res['bags_without_result'] == [] and res['unclean_logs'] == [], res['failures']
