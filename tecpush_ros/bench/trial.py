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

"""``bench trial``: whole trials, each node its own process, graded on the truth in the bag."""

import math
import os
import time

import numpy as np

from tecpush_ros.bench.records import append_jsonl, read_jsonl
from tecpush_ros.bench.stats import meets, put_rate, verdicts, worst


TRIAL_TARGETS = (('success_rate', '>=', 0.98), ('median_truth_yaw_error_deg', '<=', 0.5),
                 ('max_truth_yaw_error_deg', '<=', 1.0),
                 ('median_truth_position_error_mm', '<=', 1.0),
                 ('median_truth_slip_mm', '<=', 2.0))


def _set_domain(domains):
    """Give this worker process a ROS domain of its own (a process pool's initializer)."""
    os.environ['ROS_DOMAIN_ID'] = str(domains.get())


def _trial_job(job):
    """Run one ``bench trial`` trial and grade it on the truth (a pool's job)."""
    import yaml
    from tecpush_ros.bench.grading import check_refusal, grade_answer, outcome

    k, raw, out, refusal_top, in_process, real_time_factor = job
    path = os.path.join(out, f'scenario_{k}.yaml')
    with open(path, 'w') as f:
        yaml.safe_dump(raw, f)
    t0 = time.perf_counter()
    if in_process:     # the shipped sequencing over the nodes' core calls, one world
        from tecpush_ros.bench.loop import InProcessLoop
        from tecpush_ros.core.scenario import load_scenario
        system = InProcessLoop(path, load_scenario(path))
        try:
            res = system.trial()
            graded = system.grade(res)
            graded.update(estimate_errors(system.supports, res.get('estimate'), system.sc))
        finally:
            system.close()
    else:              # every node its own process, as make demo runs them
        from tecpush_ros.tools.demo import loop
        res, _ = loop(path, os.path.join(out, f'trial_{k}'), echo=lambda line: None,
                      real_time_factor=real_time_factor)
        graded = grade_answer(res, timing=res)   # and where its simulated time went
    corrections = res.get('corrections') or []
    row = {'trial': k, 'scenario': path, 'in_process': bool(in_process),
           'answer_success': bool(res.get('success')),
           'failed_step': res.get('failed_step'), 'reason': res.get('reason'),
           'yaw_error_deg': res.get('yaw_error_deg'), 'slip_mm': res.get('slip_mm'),
           'position_error_mm': res.get('position_error_mm'), 'margin': res.get('margin'),
           'translated': bool(res.get('translated')), 'corrections': len(corrections),
           'correction_s': sum(c.get('duration_s', 0.0) for c in corrections),
           'before_correction': {
               key: (corrections or [{}])[0].get(f'{key}_before', res.get(key))
               for key in ('yaw_error_deg', 'position_error_mm')},
           'trial_s': time.perf_counter() - t0, 'bag': res.get('bag'),
           'mu_g': raw['mu_g'], 'mu_p': raw['mu_p'], 'centre': raw['goal']['rotation_centre'],
           'angle_deg': math.degrees(raw['goal']['angle']), 'sim_s': res.get('sim_s'),
           'time': res.get('time'), 'real_time_factor_reached': res.get(
               'real_time_factor_reached')}
    row.update(graded)
    if 'truth_yaw_error_deg' in graded and row['yaw_error_deg'] is not None:
        row['tracked_minus_truth_yaw_deg'] = row['yaw_error_deg'] - graded['truth_yaw_error_deg']
    if 'truth_position_error_mm' in graded and row['position_error_mm'] is not None:
        row['tracked_minus_truth_position_mm'] = (row['position_error_mm']
                                                  - graded['truth_position_error_mm'])
    row['outcome'] = outcome(res, graded)
    if row['outcome'] == 'refused':
        row['refusal_check'] = check_refusal(raw, refusal_top)
    return row


def estimate_errors(supports, estimate, sc):
    """
    Return how far a trial's friction estimate is from the scenario's truth (``{}`` without one).

    ``com_err_mm``: the estimated CoM's distance from the true one; ``lg_angle_err_deg`` and
    ``lg_offset_mm``: the estimated ``l_g`` against the true supports' for the goal's turn
    (:func:`~tecpush_ros.bench.friction.lg_errors`).  ``supports``: the estimate's
    ``(points, mu_g N_j)``; ``estimate``: the trial answer's (its ``com``).
    """
    from tecpush_ros.bench.friction import lg_errors
    if supports is None or not estimate or estimate.get('com') is None:
        return {}
    angle, offset = lg_errors(supports[0], supports[1], sc.feet, sc.support_loads, sc.mu_g,
                              sc.goal_centre)
    return {'com_err_mm': 1e3 * float(np.hypot(*(np.asarray(estimate['com']) - sc.com))),
            'lg_angle_err_deg': angle, 'lg_offset_mm': offset}


def trial_condition(row):
    """Return the grid condition of a ``bench trial`` row: pusher friction, side, direction."""
    side = 'left' if row['centre'][1] > 0 else 'right'
    return f'{row["mu_p"]}/{side}/{"ccw" if row["angle_deg"] > 0 else "cw"}'


def summarise_trials(rows, redrawn=0):
    """
    Return ``bench trial``'s figures from its graded rows, every outcome on the ground truth.

    ``success_rate`` is over every trial drawn (a refusal and a failed estimate count against
    it), with its count and Wilson interval (:func:`~tecpush_ros.bench.stats.put_rate`); the
    truth's errors are over the trials whose object was turned (``truth_*``); the answer's
    tracked figures stand beside them with the largest tracked-minus-truth difference (the
    tracker's error in the loop).  ``by_condition``: the rate per pusher friction, side and
    direction, the worst of them ``worst_condition``.
    """
    n = len(rows)
    out = {'trials': n, 'redrawn': int(redrawn)}
    for word in ('succeeded', 'refused', 'failed'):
        out[word] = sum(r['outcome'] == word for r in rows)
    put_rate(out, 'success_rate', out['succeeded'], n)
    put_rate(out, 'success_rate_with_position',
             sum(bool(r.get('truth_success_with_position')) for r in rows), n)
    refused = [r for r in rows if r['outcome'] == 'refused']
    out['refused_correctly'] = sum(r['refusal_check']['correct'] for r in refused)
    out['answer_disagrees_with_truth'] = sum(
        r['answer_success'] != bool(r.get('truth_success')) for r in rows)
    turned = [r for r in rows if 'truth_yaw_error_deg' in r]
    out['graded_on_truth'] = len(turned)

    def stat(fn, key):
        vals = [abs(r[key]) for r in turned if r.get(key) is not None]
        return float(fn(vals)) if vals else None
    for key in ('truth_yaw_error_deg', 'truth_position_error_mm', 'truth_slip_mm',
                'yaw_error_deg', 'position_error_mm', 'slip_mm'):
        out[f'median_{key}'] = stat(np.median, key)
        out[f'max_{key}'] = stat(np.max, key)
    for key in ('tracked_minus_truth_yaw_deg', 'tracked_minus_truth_position_mm'):
        out[f'max_abs_{key}'] = worst(turned, key)[0]
    at = worst(turned, 'truth_yaw_error_deg')[1]
    out['max_truth_yaw_error_at'] = None if at is None else at['trial']
    conds = {}
    for r in rows:
        conds.setdefault(trial_condition(r), []).append(r)
    out['by_condition'] = {}
    for name, rs in sorted(conds.items()):
        put_rate(out['by_condition'].setdefault(name, {}), 'success_rate',
                 sum(r['outcome'] == 'succeeded' for r in rs), len(rs))
    out['worst_condition'] = min(out['by_condition'], default=None,
                                 key=lambda c: out['by_condition'][c]['success_rate'])
    corrected = [r for r in rows if r['corrections']]
    out['corrected_trials'] = len(corrected)
    out['median_correction_s'] = (float(np.median([r['correction_s'] for r in corrected]))
                                  if corrected else 0.0)
    out['max_yaw_error_deg_before_correction'] = max(
        (abs(r['before_correction']['yaw_error_deg']) for r in rows
         if r['before_correction']['yaw_error_deg'] is not None), default=None)
    out['median_trial_s'] = float(np.median([r['trial_s'] for r in rows])) if rows else None
    out['translated'] = sum(r['translated'] for r in rows)
    # where the simulated time went (in-process trials: each motion's phases, issue 35)
    timed = [r['time'] for r in rows if r.get('time')]
    if timed:
        out['time_median_s'] = {k: float(np.median([t[k] for t in timed]))
                                for k in timed[0] if k.endswith('_s')}
        ratios = [t['time_over_pushing'] for t in timed if t['time_over_pushing']]
        out['time_over_pushing_median'] = float(np.median(ratios)) if ratios else None
        out['median_sim_s'] = float(np.median([r['sim_s'] for r in rows if r.get('sim_s')]))
    return out


def bench_trial(trials=10, seed=0, out='out/bench_trial', workers=1, refusal_top=3,
                resume=False, in_process=False, family='trial', real_time_factor=0.0):
    """
    Full ``reorient`` trials from unknown friction, every node its own process, over DDS.

    With ``in_process`` the same trials run in one process each
    (:class:`~tecpush_ros.bench.loop.InProcessLoop`: the shipped sequencing,
    :class:`~tecpush_ros.core.trial.Trial`, over the nodes' core calls and one world, graded
    on the truth it records), a trial about 50 s of one core against about 180 s of two: the
    run of 50 (``bench trial_in_process``); the multi-process run (10 by default) is the
    check that the processes agree with it.

    ``trials`` scenarios of the trial family (:func:`~tecpush_ros.bench.families.
    trial_family`, ``seed``: drawn by physical feasibility alone, ``redrawn`` counts what that
    dropped), each run as ``make demo`` runs the default (:func:`tecpush_ros.tools.demo.loop`)
    and graded on the simulator's ground truth in its bag
    (:func:`~tecpush_ros.bench.grading.grade_bag`), never on ``reorient``'s answer; a trial
    the system refuses counts as ``refused``, and each refusal is checked by pushing the
    selector's best configurations under the true friction
    (:func:`~tecpush_ros.bench.grading.check_refusal`).  ``workers`` trials run at once, each
    on a ROS domain of its own (one trial takes about a core and a half here: more than one
    on two cores slows each to 340-490 s from 170 s).  Each row is appended to
    ``out/progress.jsonl`` as it ends (``resume``: those already there are kept, the others
    run; :func:`trial_summary` reads a stopped run).  ``reorient``'s closed-loop corrections
    are on (its defaults).  Figures: :func:`summarise_trials`.  ``family``: ``trial`` (the
    default object, its CoM, feet and frictions varied) or ``random`` (any convex object of
    ``sweep random``'s family: :func:`~tecpush_ros.bench.families.random_family`).
    ``real_time_factor``: the multi-process simulator's (0, the default: as fast as the
    processes keep up, every node on the simulator's clock, as ``demo --fast``; the trial is
    the same, it does not measure real-time behaviour: ``bench soak`` does).
    """
    import multiprocessing
    from concurrent.futures import as_completed, ProcessPoolExecutor
    from tecpush_ros.bench.families import random_family, trial_family
    draw = {'trial': trial_family, 'random': random_family}[family]

    rng = np.random.default_rng(seed)
    os.makedirs(out, exist_ok=True)
    jobs, redrawn = [], 0
    for k in range(int(trials)):
        raw, r = draw(rng)
        redrawn += r
        jobs.append((k, raw, out, int(refusal_top), bool(in_process), float(real_time_factor)))
    workers = int(workers or 1)
    progress = os.path.join(out, 'progress.jsonl')
    done = {r['trial']: r for r in read_jsonl(progress)} if resume else {}
    if not resume:
        open(progress, 'w').close()
    todo = [j for j in jobs if j[0] not in done]
    ctx = multiprocessing.get_context('spawn')
    domains = ctx.Queue()
    base = int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)
    for i in range(workers):
        domains.put((base + 1 + i) % 101)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_set_domain,
                             initargs=(domains,)) as ex:
        for fut in as_completed([ex.submit(_trial_job, j) for j in todo]):
            row = fut.result()
            done[row['trial']] = row
            append_jsonl(progress, row)     # a run stopped part-way keeps what it measured
    rows = [done[k] for k in sorted(done)]
    res = {'suite': 'trial_in_process' if in_process else 'trial', 'seed': seed,
           'workers': workers, 'in_process': bool(in_process), 'family': family,
           **summarise_trials(rows, redrawn), 'wall_s': time.perf_counter() - t0,
           'progress': progress, 'rows': rows}
    res['targets'] = verdicts(res, TRIAL_TARGETS)
    res['pass'] = all(meets(res, k, op, b) for k, op, b in TRIAL_TARGETS)
    return res


def trial_summary(path, redrawn=0):
    """
    Return ``bench trial``'s figures from a run's ``progress.jsonl`` (a stopped run too).

    ``python -c "from tecpush_ros.bench.trial import trial_summary; ..."``; ``complete`` is
    false: the run's own JSON is written only at its end.
    """
    rows = sorted(read_jsonl(path), key=lambda r: r['trial'])
    res = {'suite': 'trial', 'from_progress': str(path), **summarise_trials(rows, redrawn),
           'rows': rows}
    res['targets'] = verdicts(res, TRIAL_TARGETS)
    res['pass'] = all(meets(res, k, op, b) for k, op, b in TRIAL_TARGETS)
    return res


def bench_trial_in_process(trials=50, seed=0, out='out/bench_trial_in_process', workers=2,
                           resume=False):
    """Run :func:`bench_trial` in process: 50 trials of the family, two at a time."""
    return bench_trial(trials, seed, out, workers, resume=resume, in_process=True)


FAMILY_TARGETS = (('success_rate', '>=', 0.95), ('estimated_rate', '>=', 0.98),
                  ('wrong_refusals', '<=', 0), ('com_err_mm_median', '<=', 1.5),
                  ('com_err_mm_p90', '<=', 3.0), ('lg_angle_err_deg_p90', '<=', 2.0))


def bench_family(trials=100, seed=0, out='out/bench_family', workers=2, resume=False,
                 refusal_top=10):
    """
    Run the whole loop in process on ``trials`` objects of the random family; graded on truth.

    :func:`bench_trial` with ``family='random'`` and ``in_process``: any convex object, unknown
    friction, estimation, selection, execution, correction.  ``estimated_rate`` counts the
    trials whose estimation routine ended with a fit (of every object drawn); a refusal is
    correct only when none of the true model's ``refusal_top`` configurations succeeds in the
    simulator (``wrong_refusals`` counts the others).  The ten-trial multi-process
    ``bench trial`` is the check that the processes agree with the in-process sequencing.
    """
    res = bench_trial(trials, seed, out, workers, refusal_top, resume, True, 'random')
    rows = res['rows']
    res['suite'] = 'family'
    put_rate(res, 'estimated_rate', sum(r.get('failed_step') != 'estimate' for r in rows),
             len(rows))
    res['wrong_refusals'] = sum(not r['refusal_check']['correct'] for r in rows
                                if r['outcome'] == 'refused')
    res['not_estimated'] = [{'trial': r['trial'], 'reason': r.get('reason')} for r in rows
                            if r.get('failed_step') == 'estimate']
    for key in ('com_err_mm', 'lg_angle_err_deg'):     # over the trials with an estimate
        vals = [r[key] for r in rows if r.get(key) is not None]
        res[f'{key}_median'] = float(np.median(vals)) if vals else None
        res[f'{key}_p90'] = float(np.percentile(vals, 90)) if vals else None
        res[f'{key}_n'] = len(vals)
    res['targets'] = verdicts(res, FAMILY_TARGETS)
    res['pass'] = all(meets(res, k, op, b) for k, op, b in FAMILY_TARGETS)
    return res
