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

"""The harness's shared parts: rates and their intervals, the family, grading on the truth."""

import copy
import inspect
import math

import numpy as np
import pytest

from tecpush_ros.bench import families, grading, stats
from tecpush_ros.core.paths import rotate_pose
from tecpush_ros.core.scenario import load_scenario, scenario_from_dict

Z95 = 1.959963984540054


def _wilson(k, n):
    """Return the Wilson score interval by its closed form (an independent computation)."""
    p = k / n
    centre = (p + Z95 ** 2 / (2 * n)) / (1 + Z95 ** 2 / n)
    half = Z95 / (1 + Z95 ** 2 / n) * math.sqrt(p * (1 - p) / n + Z95 ** 2 / (4 * n * n))
    return [centre - half, centre + half]


@pytest.mark.parametrize('k, n', [(10, 10), (0, 10), (33, 36), (49, 50), (1, 3)])
def test_the_wilson_interval_is_the_closed_form(k, n):
    lo, hi = stats.wilson_interval(k, n)
    want = _wilson(k, n)
    assert lo == pytest.approx(max(0.0, want[0]), abs=1e-9)
    assert hi == pytest.approx(min(1.0, want[1]), abs=1e-9)
    assert stats.wilson_interval(0, 0) is None
    with pytest.raises(ValueError):
        stats.wilson_interval(4, 3)


def test_a_rate_target_is_met_only_at_fifty_trials():
    out = {}
    stats.put_rate(out, 'success_rate', 10, 10)
    assert out['success_rate'] == 1.0 and out['success_rate_n'] == 10
    assert not stats.meets(out, 'success_rate', '>=', 0.95)     # 10 of 10: too few
    assert stats.verdicts(out, [('success_rate', '>=', 0.95)]) == {
        'success_rate >= 0.95': 'too few trials (10 < 50)'}
    stats.put_rate(out, 'success_rate', 50, 50)
    assert stats.meets(out, 'success_rate', '>=', 0.95)
    stats.put_rate(out, 'success_rate', 47, 50)
    assert not stats.meets(out, 'success_rate', '>=', 0.95)     # 0.94
    # a figure that is no rate is judged on its value alone
    assert stats.meets({'ms': 3.0}, 'ms', '<=', 5.0)
    assert not stats.meets({'ms': float('nan')}, 'ms', '<=', 5.0)
    assert stats.verdicts({'ms': 7.0}, [('ms', '<=', 5.0), ('x', '<=', 1.0)]) == {
        'ms <= 5': 'missed', 'x <= 1': 'not measured'}


def test_the_family_is_filtered_by_where_the_object_can_be_alone():
    rng = np.random.default_rng(3)
    for _ in range(20):
        raw, redrawn = families.trial_family(rng)
        sc = scenario_from_dict(raw)
        assert families.swept_outside(sc) is None and redrawn >= 0
        ws = raw['workspace']
        start = np.asarray(sc.initial_pose)
        # the object's origin along the turn, sampled finer than the filter does
        from tecpush_ros.core.geometry import se2_apply
        c = se2_apply(tuple(start), sc.goal_centre[None])[0]
        for a in np.linspace(0.0, sc.goal_angle, 200):
            p = rotate_pose(start, c, a)
            assert ws['x'][0] - 1e-3 <= p[0] <= ws['x'][1] + 1e-3
            assert ws['y'][0] - 1e-3 <= p[1] <= ws['y'][1] + 1e-3
    # the family's code never asks the selector or the planner
    import inspect
    src = inspect.getsource(families)
    assert 'evaluate_candidates' not in src and 'plan_tec' not in src


def test_a_draw_outside_the_workspace_is_redrawn_and_counted():
    base = load_scenario('default')
    raw = copy.deepcopy(base.raw)
    # a +60 deg turn about a centre 0.30 m to the right takes the object to x = 0.24 m
    raw['workspace']['x'] = [0.30, 0.85]
    seen = []

    class Rng:
        """Draws a +60 deg turn about a centre 0.30 m, then 0.15 m, to the right."""

        def __init__(self):
            self.real = np.random.default_rng(0)
            self.sides = iter([0.30, 0.15])
            self.signs = iter([-1.0, 1.0, -1.0, 1.0])     # side, turn; side, turn

        def __getattr__(self, name):
            return getattr(self.real, name)

        def uniform(self, lo, hi, size=None):
            if (lo, hi) == (0.15, 0.30):
                seen.append(next(self.sides))
                return seen[-1]
            return self.real.uniform(lo, hi, size)

        def choice(self, a, size=None, replace=True):
            if isinstance(a, list) and a == [-1.0, 1.0]:
                return next(self.signs)
            return self.real.choice(a, size=size, replace=replace)
    from types import SimpleNamespace     # the base's goal itself is outside: only its raw
    raw_out, redrawn = families.trial_family(Rng(), SimpleNamespace(raw=raw))
    assert seen == [0.30, 0.15] and redrawn == 1
    assert raw_out['goal']['rotation_centre'][1] == -0.15


def test_grading_on_the_truth_of_a_hand_worked_turn():
    c = (0.0, -0.25)
    start = (0.5, 0.0, 0.0)
    goal = {'rotation_centre': c, 'angle': math.radians(60.0)}
    # the object turned 61 deg about the table point (0.5, -0.25), the tracked answer says 0.1
    end = rotate_pose(start, (0.5, -0.25), math.radians(61.0))
    truth = np.array([[0.0, *start], [1.0, *start], [9.0, *end]])
    slip = np.array([[0.5, 0.004], [2.0, 0.001], [8.0, 0.002]])   # 4 mm before the push
    g = grading.grade_on_truth(truth, slip, goal, 1.0)
    assert g['truth_yaw_error_deg'] == pytest.approx(1.0)
    # 1 deg of a 0.25 m radius: 2 r sin(0.5 deg) = 4.363 mm
    assert g['truth_position_error_mm'] == pytest.approx(2e3 * 0.25 * math.sin(math.radians(0.5)))
    assert g['truth_slip_mm'] == pytest.approx(2.0)               # from the push's start
    assert g['truth_success'] and g['truth_success_with_position']
    g = grading.grade_on_truth(truth, slip, goal, 0.25)            # the 4 mm counted: 4 < 5
    assert g['truth_slip_mm'] == pytest.approx(4.0) and g['truth_success']
    bad = np.array([[0.0, *start], [9.0, *rotate_pose(start, (0.5, -0.25), 0.9)]])
    g = grading.grade_on_truth(bad, slip, goal, 0.5)               # 51.6 deg: 8.4 deg short
    assert g['truth_yaw_error_deg'] == pytest.approx(math.degrees(0.9) - 60.0)
    assert not g['truth_success']
    with pytest.raises(ValueError):
        grading.grade_on_truth(truth, slip, goal, -1.0)          # no pose before the start


def test_outcomes_truth_first_then_refusals():
    assert grading.outcome({'success': False}, {'truth_success': True}) == 'succeeded'
    assert grading.outcome({'success': True}, {'truth_success': False}) == 'failed'
    assert grading.outcome({'failed_step': 'select'}, {}) == 'refused'
    assert grading.outcome({'failed_step': 'execute', 'detail': {'failed_step': 'plan'}},
                           {}) == 'refused'
    assert grading.outcome({'failed_step': 'execute', 'detail': {'failed_step': 'watch'}},
                           {}) == 'failed'
    assert grading.outcome({'failed_step': 'translate', 'detail': {'failed_step': 'plan'}},
                           {}) == 'refused'
    assert grading.outcome({'failed_step': 'estimate'}, {}) == 'failed'


def test_refusing_the_default_goal_would_be_wrong_its_best_configuration_works():
    # the default scenario's best configuration under the true friction turns the object in
    # the simulator: a refusal of this goal is not a correct one
    raw = load_scenario('default').raw
    r = grading.check_refusal(raw, top=1)
    assert len(r['tried']) == 1 and r['tried'][0]['achievable']
    assert r['tried'][0]['success'] and not r['correct']
    assert set(r['tried'][0]) >= {'yaw_error_deg', 'slip_mm', 'margin', 'index'}


def test_a_bag_is_graded_on_its_simulator_topics_not_its_answer(tmp_path):
    from std_msgs.msg import Float64
    from tecpush_ros.ros.conversions import (pose2d_to_pose, pose_stamped, result_status,
                                             seconds_to_stamp)
    from tecpush_ros.ros.recording import BagRecorder
    start = (0.5, 0.0, 0.0)
    centre = (0.5, -0.25)
    bag = BagRecorder(str(tmp_path / 'trial'))
    # sim time runs from 100 s; the bag's own times are another clock (wall, from 5e9 ns)
    for k in range(101):
        t = 100.0 + 0.1 * k
        angle = math.radians(58.0) * min(1.0, max(0.0, (t - 101.0) / 8.0))
        pose = rotate_pose(start, centre, angle)
        ns = int(5e9 + 2e8 * k)
        bag.write('/sim/object_pose', pose_stamped(pose2d_to_pose(*pose), 'table',
                                                   seconds_to_stamp(t)), stamp_ns=ns)
        bag.write('/sim/slip', Float64(data=0.006 if t < 100.5 else 0.0005 * (t > 102.0)),
                  stamp_ns=ns)
    answer = {'success': True, 'yaw_error_deg': 0.1, 'slip_mm': 0.0,
              'goal': {'rotation_centre': [0.0, -0.25], 'angle': math.radians(60.0)},
              'pusher': {'start_time': 100.8}}
    bag.write('/reorient/result', result_status(answer), latched=True, stamp_ns=int(30e9))
    bag.close('completed')
    g = grading.grade_bag(str(tmp_path / 'trial'), answer)
    assert g['truth_yaw_error_deg'] == pytest.approx(-2.0, abs=1e-6)   # 58 of 60 deg
    assert g['truth_slip_mm'] == pytest.approx(0.5)    # the 6 mm before the start left out
    assert g['truth_success'] and grading.outcome(answer, g) == 'succeeded'
    assert grading.grade_bag(str(tmp_path / 'trial'), {'goal': answer['goal']}) == {
        'truth_error': 'the pusher never started toward the goal'}


def test_bench_trial_figures_count_refusals_and_take_the_truth():
    from tecpush_ros.bench.trial import summarise_trials

    def row(k, outcome, truth_yaw=None, tracked_yaw=None, mu_p='rubber', correct=None):
        r = {'trial': k, 'outcome': outcome, 'answer_success': outcome != 'refused',
             'mu_p': mu_p, 'centre': [0.0, -0.2], 'angle_deg': 60.0, 'corrections': 0,
             'correction_s': 0.0, 'translated': False, 'trial_s': 100.0 + k,
             'before_correction': {'yaw_error_deg': tracked_yaw}, 'yaw_error_deg': tracked_yaw,
             'position_error_mm': None, 'slip_mm': 0.1}
        if truth_yaw is not None:
            r.update(truth_yaw_error_deg=truth_yaw, truth_position_error_mm=0.5,
                     truth_slip_mm=0.2, truth_success=outcome == 'succeeded',
                     truth_success_with_position=outcome == 'succeeded')
        if correct is not None:
            r['refusal_check'] = {'correct': correct, 'tried': []}
        return r
    rows = [row(0, 'succeeded', 0.2, 0.1), row(1, 'succeeded', -0.4, -0.1, 'kraft_paper'),
            row(2, 'failed', 7.0, 0.3), row(3, 'refused', correct=True),
            row(4, 'refused', mu_p='kraft_paper', correct=False)]
    out = summarise_trials(rows, redrawn=2)
    assert (out['succeeded'], out['refused'], out['failed'], out['redrawn']) == (2, 2, 1, 2)
    assert out['success_rate'] == pytest.approx(2 / 5) and out['success_rate_n'] == 5
    assert out['success_rate_ci'] == pytest.approx(_wilson(2, 5))
    assert out['refused_correctly'] == 1
    # trial 2 said success on its tracked 0.3 deg; the truth says 7 deg
    assert out['answer_disagrees_with_truth'] == 1      # the refusals said no and were no
    assert out['max_truth_yaw_error_deg'] == 7.0 and out['max_truth_yaw_error_at'] == 2
    assert out['median_truth_yaw_error_deg'] == pytest.approx(0.4)
    assert out['max_yaw_error_deg'] == pytest.approx(0.3)              # tracked, beside it
    assert out['graded_on_truth'] == 3
    by = out['by_condition']
    assert by['kraft_paper/right/ccw']['success_rate'] == pytest.approx(0.5)
    assert by['rubber/right/ccw']['success_rate_k'] == 1
    assert out['worst_condition'] == 'rubber/right/ccw'                # 1 of 3


def test_the_baselines_problems_built_at_once_are_those_built_one_by_one():
    from tecpush_ros.bench.tec import (lp_solve_sticks, nnls_solve_sticks, nnls_sticks,
                                       pair_problems)
    from tecpush_ros.core.geometry import cross2
    from tecpush_ros.core.tec import friction_cone_edges
    rng = np.random.default_rng(1)
    k = 6
    cp1, cp2 = rng.uniform(-0.08, 0.08, (k, 2)), rng.uniform(-0.08, 0.08, (k, 2))
    a1, a2 = rng.uniform(-np.pi, np.pi, k), rng.uniform(-np.pi, np.pi, k)
    n1, n2 = np.c_[np.cos(a1), np.sin(a1)], np.c_[np.cos(a2), np.sin(a2)]
    wrench, ref, length, mu = (0.3, -1.2, 0.05), np.array([0.01, -0.02]), 0.1, 0.38
    A, w = pair_problems(cp1, n1, cp2, n2, wrench, mu, ref, length)
    assert A.shape == (k, 3, 4)
    for i in range(k):      # column by column, as the selector's cone edges are defined
        cols = []
        for cp, n in ((cp1[i], n1[i]), (cp2[i], n2[i])):
            for e in friction_cone_edges(n, mu):
                cols.append([e[0], e[1], float(cross2(cp - ref, e)) / length])
        assert np.allclose(A[i], np.array(cols).T)
        # both solvers give one verdict on the same problem
        assert lp_solve_sticks(A[i], w) == nnls_solve_sticks(A[i], w) == nnls_sticks(
            cp1[i], n1[i], cp2[i], n2[i], wrench, mu, ref, length)
    want = np.array(wrench)
    want[2] = (wrench[2] - float(cross2(ref, np.array(wrench[:2])))) / length
    assert np.allclose(w, want)


def test_a_tracker_grid_row_fails_its_absolute_targets_whatever_the_papers_pipeline_does():
    from types import SimpleNamespace

    from tecpush_ros.bench.tracker import grid_row_failures
    cond = SimpleNamespace(shown=None, height=0.4, size=(640, 480))
    good = {'false_poses': 0, 'registered': True, 'lost_frames_at_most_half_occluded': 0,
            'trans_err_mm_max': 0.3, 'rot_err_deg_max': 0.05, 'median_ms': 8.0,
            'speedup': float('nan'), 'naive_registered': False, 'naive_lost_frames': 30,
            'frames': 31}
    assert grid_row_failures(cond, good) == []
    # the paper's pipeline cannot track here; a tracker that loses frames still fails
    lost = dict(good, lost_frames_at_most_half_occluded=3)
    assert grid_row_failures(cond, lost) == ['lost 3 frames at most half occluded']
    far = dict(good, trans_err_mm_max=0.8)
    assert grid_row_failures(cond, far) == ['trans_err_mm_max 0.8 > 0.5']
    assert grid_row_failures(SimpleNamespace(shown=None, height=0.8, size=(640, 480)),
                             far) == []
    assert 'not registered' in grid_row_failures(cond, dict(good, registered=False))
    slow = dict(good, speedup=3.0)
    assert grid_row_failures(cond, slow) == ['speedup 3.00 < 4']
    nothing = dict(good, trans_err_mm_max=float('nan'))
    assert grid_row_failures(cond, nothing) == ['trans_err_mm_max nan > 0.5']
    wrong = SimpleNamespace(shown='other', height=0.4, size=(640, 480))
    assert grid_row_failures(wrong, dict(good, lost_frames_at_most_half_occluded=30)) == []
    assert grid_row_failures(wrong, dict(good, false_poses=2)) == ['false_poses 2']
    # a frame lost that the paper's pipeline tracked fails every row, the wrong object too
    assert grid_row_failures(cond, dict(good, lost_where_paper_tracks=1)) == [
        "lost 1 frames the paper's pipeline tracks"]
    # errors larger than the paper's on the frames both track, beyond a tenth of the bound
    worse = dict(good, trans_err_mm_max_common=0.3, naive_trans_err_mm_max_common=0.2)
    assert grid_row_failures(cond, worse) == [
        "trans_err_mm_max 0.3 > the paper's 0.2 on the same frames"]
    tiny = dict(good, trans_err_mm_max_common=0.04, naive_trans_err_mm_max_common=0.01)
    assert grid_row_failures(cond, tiny) == []
    # a low-texture top refused at registration with its reason passes; without one it fails
    logo = SimpleNamespace(shown=None, height=0.31, size=(640, 480), may_refuse=True)
    refused = dict(good, registered=False, reason='too little texture', lost_where_paper_tracks=5)
    assert grid_row_failures(logo, refused) == []
    assert grid_row_failures(cond, refused) == [
        "lost 5 frames the paper's pipeline tracks", 'not registered']
    # a repetitive top after a long loss may lose frames, never where the paper tracks
    tiles = SimpleNamespace(shown=None, height=0.31, size=(640, 480), may_lose=True)
    assert grid_row_failures(tiles, lost) == []
    assert grid_row_failures(tiles, dict(lost, lost_where_paper_tracks=2)) != []


def test_tracker_runs_are_compared_frame_by_frame_and_timed_in_thread_cpu_time(monkeypatch):
    from tecpush_ros.bench import tracker as bench
    ours = {'per_frame': [(True, 0.1, 0.01), (False, None, None), (True, 3.0, 0.1),
                          (True, 0.2, 0.05), (False, None, None)]}
    paper = {'per_frame': [(True, 0.3, 0.02), (True, 0.5, 0.2), (True, 0.4, 0.3),
                           (True, 0.1, 0.01), (False, None, None)]}
    cmp = bench.against_paper(ours, paper)
    # frames 2 (lost) and 3 (3 mm off: false) are lost where the paper tracks; 1 and 4 both
    assert cmp['lost_where_paper_tracks'] == 2 and cmp['frames_both_track'] == 2
    assert cmp['trans_err_mm_max_common'] == 0.2 and cmp['naive_trans_err_mm_max_common'] == 0.3
    assert cmp['rot_err_deg_max_common'] == 0.05
    assert bench.against_paper(ours, paper, wrong=True)['lost_where_paper_tracks'] == 0
    # every frame's cost is the thread's CPU time, never the wall clock
    ticks = iter(range(0, 10 ** 6, 2))
    monkeypatch.setattr(bench.time, 'thread_time', lambda: next(ticks) * 1e-3)
    from tecpush_ros.bench.sequences import BOX, Condition, condition_sequence
    K, frames, stamps = condition_sequence(Condition('c', frames=4), 0)
    runs = bench.run_trackers(K, frames, BOX, {'a': {}, 'b': {'predict': False}}, stamps)
    assert runs['a']['median_ms'] == runs['b']['median_ms'] == 2.0


def test_robust_rates_count_an_object_not_estimated_as_a_failure_of_the_loop():
    from tecpush_ros.bench.robust import summarise_robust

    def scene(success):
        choice = {'success': success, 'probability': 0.9}
        return {'estimated': True, 'same_choice': True, 'com_err_mm': 0.5,
                'com_spread_mm': 2.0, 'point': dict(choice), 'robust': dict(choice),
                'robust_bootstrap': dict(choice)}
    rows = [scene(True), scene(True), scene(False), {'estimated': False, 'reason': 'lost'}]
    out = summarise_robust(rows)
    assert out['success_rate_robust'] == pytest.approx(2 / 3)
    assert out['success_rate_robust_end_to_end'] == pytest.approx(2 / 4)
    assert out['success_rate_robust_end_to_end_ci'] == pytest.approx(_wilson(2, 4))
    assert out['estimated_rate'] == pytest.approx(0.75) and len(out['not_estimated']) == 1


def test_the_random_family_is_any_object_filtered_by_the_workspace_alone():
    a = [families.random_family(np.random.default_rng(3)) for _ in range(2)]
    assert a[0] == a[1]                                   # seeded
    for k in range(5):
        raw, redrawn = families.random_family(np.random.default_rng(k))
        sc = scenario_from_dict(raw)
        assert families.swept_outside(sc) is None and redrawn >= 0
        assert 3 <= sc.polygon.n <= 8


def test_bench_family_counts_objects_not_estimated_and_wrong_refusals(monkeypatch):
    from tecpush_ros.bench import trial
    rows = [{'trial': 0, 'outcome': 'succeeded', 'failed_step': None, 'com_err_mm': 1.0,
             'lg_angle_err_deg': 0.5},
            {'trial': 1, 'outcome': 'failed', 'failed_step': 'estimate', 'reason': 'lost'},
            {'trial': 2, 'outcome': 'refused', 'failed_step': 'select',
             'refusal_check': {'correct': False}},
            {'trial': 3, 'outcome': 'refused', 'failed_step': 'select',
             'refusal_check': {'correct': True}, 'com_err_mm': 3.0, 'lg_angle_err_deg': 2.5}]
    seen = {}

    def fake(*args):
        seen['args'] = args
        return {'rows': rows, 'suite': 'trial_in_process'}
    monkeypatch.setattr(trial, 'bench_trial', fake)
    res = trial.bench_family(4, 7, 'out/x', 1)
    assert seen['args'][-2:] == (True, 'random') and seen['args'][4] == 10    # top ten
    assert res['suite'] == 'family' and res['estimated_rate'] == 0.75
    assert res['estimated_rate_n'] == 4 and res['wrong_refusals'] == 1
    assert res['not_estimated'] == [{'trial': 1, 'reason': 'lost'}]
    assert res['targets']['estimated_rate >= 0.98'] == 'too few trials (4 < 50)'
    assert res['pass'] is False
    # the estimates' errors over the trials that have one: medians and 90th percentiles
    assert res['com_err_mm_n'] == 2 and res['com_err_mm_median'] == pytest.approx(2.0)
    assert res['com_err_mm_p90'] == pytest.approx(2.8)          # 1 + 0.9 (3 - 1)
    assert res['lg_angle_err_deg_p90'] == pytest.approx(2.3)
    assert res['targets']['lg_angle_err_deg_p90 <= 2'] == 'missed'


def test_a_trials_estimate_is_graded_on_the_scenarios_true_com_and_l_g():
    from tecpush_ros.bench.trial import estimate_errors
    sc = load_scenario('default')
    assert estimate_errors(None, None, sc) == {}
    # the true feet and loads: no error; the CoM 3 mm and 4 mm off: 5 mm
    truth = estimate_errors((sc.feet, sc.support_weights), {'com': list(sc.com)}, sc)
    assert truth['com_err_mm'] == pytest.approx(0.0, abs=1e-9)
    assert truth['lg_angle_err_deg'] == pytest.approx(0.0, abs=1e-9)
    assert truth['lg_offset_mm'] == pytest.approx(0.0, abs=1e-6)
    off = estimate_errors((sc.feet, sc.support_weights), {'com': list(sc.com + [3e-3, 4e-3])},
                          sc)
    assert off['com_err_mm'] == pytest.approx(5.0)
    # all the weight on one foot: l_g through that foot, the turn's force at right angles to
    # the centre-foot line; against the true four feet, the angle computed by hand
    one = np.zeros(len(sc.feet))
    one[0] = 1.0
    res = estimate_errors((sc.feet, one), {'com': list(sc.feet[0])}, sc)
    d = sc.feet[0] - sc.goal_centre
    f_one = np.array([-d[1], d[0]]) / np.linalg.norm(d)          # ccw about the centre
    r = sc.feet - sc.goal_centre
    f_all = (sc.support_weights[:, None] * np.c_[-r[:, 1], r[:, 0]]
             / np.linalg.norm(r, axis=1)[:, None]).sum(axis=0)
    hand = math.degrees(math.acos(f_one @ f_all / np.linalg.norm(f_all)))
    assert res['lg_angle_err_deg'] == pytest.approx(hand, abs=1e-6)


def test_a_multi_process_trials_time_is_added_up_from_its_bag(tmp_path):
    """
    10 s of truth; the pusher's state at 50 Hz (sim) for a 2 s push, then a 1 s retreat.

    The bag's own clock is another (wall, 0.8 s a simulated second): the phases are mapped
    to sim time through the truth's stamps.  Pushing 2.0 s, approach and retreat 1.0 s, the
    other 7.0 s (no motion between), 5 times the pushing.
    """
    import json

    from std_msgs.msg import String
    from tecpush_ros.ros.conversions import pose2d_to_pose, pose_stamped, seconds_to_stamp
    from tecpush_ros.ros.recording import BagRecorder
    bag = BagRecorder(str(tmp_path / 'trial'))

    def ns(t):
        return int(1e9 * (50.0 + 0.8 * (t - 100.0)))
    # the truth at 20 Hz, sim time 100-110 s; 102-105 s: 100 ticks of push, 50 of retreat,
    # the last one; written in the order of their times, as a recorder does
    truth = [(100.0 + 0.05 * k, 'truth') for k in range(201)]
    ticks = [(102.0 + 0.02 * k, 'push' if k < 100 else 'retreat') for k in range(151)]
    for t, what in sorted(truth + ticks):
        if what == 'truth':
            bag.write('/sim/object_pose', pose_stamped(pose2d_to_pose(0.5, 0.0, 0.0), 'table',
                                                       seconds_to_stamp(t)), stamp_ns=ns(t))
        else:
            bag.write('/pusher/state', String(data=json.dumps({'kind': 'tec', 'phase': what})),
                      stamp_ns=ns(t))
    bag.close('completed')
    b = grading.bag_time_breakdown(str(tmp_path / 'trial'))
    assert b['sim_s'] == pytest.approx(10.0)
    t = b['time']
    assert t['pushing_s'] == pytest.approx(2.0) and t['approach_retreat_s'] == pytest.approx(1.0)
    assert t['other_s'] == pytest.approx(7.0) and t['time_over_pushing'] == pytest.approx(5.0)


def test_the_multi_process_trial_runs_the_simulator_as_fast_as_it_can_unless_told(monkeypatch,
                                                                                  tmp_path):
    """``bench trial``'s processes run at ``real_time_factor`` 0 by default, as asked else."""
    import tecpush_ros.tools.demo as demo
    from tecpush_ros.bench import trial
    seen = []

    def loop(path, out, echo=print, real_time_factor=1.0):
        seen.append(real_time_factor)
        return {'success': False, 'failed_step': 'estimate', 'reason': 'canned',
                'real_time_factor_reached': 0.7}, 1
    monkeypatch.setattr(demo, 'loop', loop)
    monkeypatch.setattr(grading, 'grade_answer',
                        lambda res, timing=None: {'truth_error': 'canned'})
    raw, _ = families.trial_family(np.random.default_rng(0))
    row = trial._trial_job((0, raw, str(tmp_path), 1, False, 0.0))
    assert seen == [0.0] and row['real_time_factor_reached'] == 0.7
    trial._trial_job((1, raw, str(tmp_path), 1, False, 1.0))
    assert seen == [0.0, 1.0]
    assert inspect.signature(trial.bench_trial).parameters['real_time_factor'].default == 0.0


def test_bench_n_sizes_the_trial_suites_and_no_other(monkeypatch, capsys):
    """``bench family --n 7`` runs seven trials; ``--n`` elsewhere, or under 1, is refused."""
    from tecpush_ros.bench import cli
    seen = {}

    def family(**kw):
        seen.update(kw)
        return {'suite': 'family', 'pass': True}
    monkeypatch.setitem(cli.SUITES, 'family', family)
    assert cli.main(['family', '--n', '7']) == 0 and seen == {'trials': 7}
    for argv in (['grip', '--n', '3'], ['family', '--n', '0'], ['all', '--n', '2']):
        with pytest.raises(SystemExit):
            cli.main(argv)
    capsys.readouterr()
