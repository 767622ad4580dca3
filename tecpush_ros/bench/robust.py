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

"""``bench robust``: point against robust selection from the same estimates on random objects."""

import math
import os
import time

import numpy as np

from tecpush_ros.bench.stats import meets, put_rate, verdicts
from tecpush_ros.core.scenario import scenario_from_dict
from tecpush_ros.core.tec import evaluate_candidates


#: The three ways a configuration is chosen from the same estimate.
CHOOSERS = ('point', 'robust', 'robust_bootstrap')
#: A pushed choice's outcome, as each engine judged it.
OUTCOME_KEYS = ('success', 'yaw_error_deg', 'slip_mm', 'reason')
ROBUST_TARGETS = (('success_rate_robust_end_to_end', '>=', 0.98),
                  ('success_rate_robust', '>=', 0.98), ('robust_minus_point', '>=', 0.0))


def _robust_scene(job):
    """Run one ``bench robust`` scene (a process pool's job): estimate, select three ways."""
    from tecpush_ros.bench.inprocess import friction_routine
    from tecpush_ros.bench.sweep import make_trial, run_trial, sim_raw
    from tecpush_ros.core.estimation import bootstrap_weights, EstimationError, Fit
    from tecpush_ros.core.mechanics import twist_about
    from tecpush_ros.core.tec import evaluate_robust, REASONS
    (k, raw, samples, seed, resolution, foot_speed, mu_p_factors, track, push_speed,
     engines) = job
    sc = scenario_from_dict(raw)
    row = {'scene': k, 'sides': sc.polygon.n, 'feet': len(sc.feet), 'mu_g': sc.mu_g,
           'mu_p': sc.mu_p, 'angle_deg': math.degrees(sc.goal_angle),
           'centre_distance': float(np.hypot(*(sc.goal_centre - sc.polygon.centroid)))}
    t0 = time.perf_counter()
    try:
        r = friction_routine(sc, track=track, methods=('qp',), push_speed=push_speed)
        est = r['estimates']['qp']
        ws = bootstrap_weights(est.points, r['pushes'], samples, seed)
    except (ValueError, EstimationError) as e:   # lost tracking, a finger off its edge
        return row | {'estimated': False, 'reason': str(e),
                      'wall_s': time.perf_counter() - t0}
    fit = Fit(est, 1.0, 'parameter', samples=ws)    # the weights as they are (sum 1)
    dists = fit.distributions()
    twist = twist_about(sc.goal_centre, math.copysign(1.0, sc.goal_angle))
    cands = evaluate_robust(sc.polygon, dists, twist, sc.mu_p, sc.gripper,
                            resolution=resolution, mu_p_factors=mu_p_factors)
    boot = evaluate_robust(sc.polygon, dists, twist, sc.mu_p, sc.gripper,
                           resolution=resolution)
    truth = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights, twist, sc.mu_p,
                                sc.gripper, resolution=resolution)
    row |= {'estimated': True, 'lost_frames': int(r['lost']),
            'com_err_mm': 1e3 * float(np.hypot(*(est.com - sc.com))),
            'com_spread_mm': fit.summary()['bootstrap']['com_spread_mm'],
            'true_achievable': int(truth.achievable.sum())}
    outcome = {}
    for which, cs, rank in (('point', cands, 'point'), ('robust', cands, 'robust'),
                            ('robust_bootstrap', boot, 'robust')):
        ranked = cs.ranked(rank)
        if not len(ranked):
            row[which] = {'success': False, 'reason': 'no achievable configuration'}
            continue
        i = int(ranked[0])
        if i not in outcome:
            t = make_trial(f'robust/{k}/{i}', str(k), sim_raw(raw), sc.goal_centre,
                           sc.goal_angle, cands, i, {i: {}}, foot_speed)
            outcome[i] = {e: {key: o[key] for key in OUTCOME_KEYS}
                          for e, o in ((e, run_trial(t, engine=e)) for e in engines)}
        row[which] = {'index': i, 'margin': float(cs.margin[i]),
                      'worst_margin': float(cs.worst_margin[i]),
                      'probability': float(cs.probability[i]),
                      'true_code': REASONS[int(truth.code[i])],
                      'true_margin': float(truth.margin[i]), **outcome[i][engines[0]]}
        if len(engines) > 1:
            row[which]['engines'] = outcome[i]
    return row | {'same_choice': row['point'].get('index') == row['robust'].get('index'),
                  'wall_s': time.perf_counter() - t0}


def summarise_robust(rows):
    """
    Return ``bench robust``'s rates from its scene rows, each with its count and interval.

    ``success_rate_<choice>``: over the objects the routine estimated (conditional);
    ``success_rate_<choice>_end_to_end``: over every object drawn (one the routine could not
    estimate is a failure of the loop), for the ``point``, ``robust`` and
    ``robust_bootstrap`` choices; ``robust_minus_point`` the conditional difference.
    """
    done = [r for r in rows if r['estimated']]
    n = max(len(done), 1)

    def mean(which, key):
        vals = [r[which][key] for r in done if key in r[which]]
        return float(np.mean(vals)) if vals else None
    out = {'estimated': len(done),
           'same_choice_rate': sum(r['same_choice'] for r in done) / n,
           'predicted_probability_point': mean('point', 'probability'),
           'predicted_probability_robust': mean('robust', 'probability'),
           'median_com_err_mm': float(np.median([r['com_err_mm'] for r in done]))
           if done else None,
           'median_com_spread_mm': float(np.median([r['com_spread_mm'] for r in done]))
           if done else None,
           'not_estimated': [r for r in rows if not r['estimated']]}
    for which in CHOOSERS:
        k = sum(r[which]['success'] for r in done)
        put_rate(out, f'success_rate_{which}', k, len(done))
        put_rate(out, f'success_rate_{which}_end_to_end', k, len(rows))
    put_rate(out, 'estimated_rate', len(done), len(rows))
    out['robust_minus_point'] = (None if not done else
                                 out['success_rate_robust'] - out['success_rate_point'])
    return out | engine_summary(rows)


def engine_summary(rows):
    """
    Return each engine's rates and their agreement over ``bench robust``'s pushed choices.

    Empty when the rows carry one engine; otherwise ``engines`` (each engine's
    ``success_rate_<choice>`` over the objects estimated, ``_end_to_end`` over every object)
    and :func:`~tecpush_ros.bench.sweep.engine_agreement` over the distinct configurations
    pushed (a choice shared by two choosers counts once), each labelled with its scene, index
    and margin.

    >>> ok = {'success': True, 'yaw_error_deg': 0.2, 'slip_mm': 0.1, 'reason': ''}
    >>> bad = {'success': False, 'yaw_error_deg': 7.0, 'slip_mm': 6.0, 'reason': 'slip'}
    >>> pushed = {'index': 3, 'margin': 0.1, 'engines': {'pybullet': ok, 'drake': bad}}
    >>> r = engine_summary([{'scene': 0, 'estimated': True, 'point': pushed,
    ...                      'robust': pushed, 'robust_bootstrap': pushed},
    ...                     {'scene': 1, 'estimated': False}])
    >>> r['engine_agreement_n'], r['engines']['drake']['success_rate_robust_end_to_end_n']
    (1, 2)
    """
    from tecpush_ros.bench.sweep import engine_agreement
    done = [r for r in rows if r['estimated']]
    pushed = {}
    for r in done:
        for which in CHOOSERS:
            if 'engines' in r[which]:
                pushed.setdefault((r['scene'], r[which]['index']), r[which])
    if not pushed:
        return {}
    engines = list(next(iter(pushed.values()))['engines'])
    out = {'engines': {}}
    for e in engines:
        rates = out['engines'][e] = {}
        for which in CHOOSERS:
            k = sum(r[which].get('engines', {}).get(e, {}).get('success', False)
                    for r in done)
            put_rate(rates, f'success_rate_{which}', k, len(done))
            put_rate(rates, f'success_rate_{which}_end_to_end', k, len(rows))
    labels = [{'id': f'robust/{s}/{i}', 'margin': c['margin']} for (s, i), c in pushed.items()]
    return out | engine_agreement(labels, {e: [c['engines'][e] for c in pushed.values()]
                                           for e in engines})


def bench_robust(scenes=50, samples=16, seed=0, resolution=0.005, foot_speed=0.02,
                 camera_noise=4.0, mu_p_factors=(0.5,), track=True, workers=None,
                 push_speed=0.01, engine='pybullet'):
    """
    Point against robust selection from the same estimates, on the ``random`` family.

    ``scenes`` objects of :func:`~tecpush_ros.bench.sweep.random_object` (``seed``; 3-8
    sides, 3-6 feet, offset CoM, mu_g and mu_p drawn, a rotation centre inside or up to 1 m
    away, 15-120 deg), each estimated by the paper's routine in the simulator with tracking
    noise (the wrist camera's frames with colour noise ``camera_noise`` [0-255] through the
    tracker; ``track`` false: the ground truth instead) and load transfer (the feet's loads
    from pybullet's compliant contact solve, not the rigid plate the selector assumes).
    :func:`bootstrap_weights` gives ``samples`` more distributions; the selector's best
    configuration by the point estimate's margin
    (``point``), by the worst margin over the set with each distribution also at ``mu_p``
    times ``mu_p_factors`` (``robust``, the ``tec_selector``'s defaults), and over the
    bootstrap alone (``robust_bootstrap``) each run in the simulator, judged on its ground
    truth (under 5 deg and 5 mm); a choice shared by two is run once.  The estimation's
    pushes go at ``push_speed`` [m/s] (the quick variant: the estimator node's 0.02).
    ``success_rate_*`` are over the scenes the routine estimated, ``success_rate_*_end_to_end``
    over every scene drawn (one the routine could not estimate fails); ``predicted_probability_*``
    the mean predicted probability of the choices, against their success rate.

    ``engine`` (:data:`~tecpush_ros.sim.engines.ENGINE_HELP`) judges the pushed choices: the
    estimation runs in pybullet (the one engine with the arm's camera), each configuration
    chosen from it is pushed in every engine named; the rates are the first engine's, with
    :func:`engine_summary`'s with more than one.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from tecpush_ros.bench.sweep import random_object
    from tecpush_ros.sim.engines import engines_of
    engines = engines_of(engine)
    rng = np.random.default_rng(seed)
    jobs = []
    for k in range(int(scenes)):
        raw = random_object(rng)
        raw['camera']['noise'] = float(camera_noise)
        jobs.append((k, raw, int(samples), seed, resolution, foot_speed,
                     tuple(mu_p_factors), bool(track), float(push_speed), engines))
    workers = workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context('spawn')) as ex:
        rows = list(ex.map(_robust_scene, jobs))
    out = {'suite': 'robust', 'scenes': len(rows), 'seed': seed, 'samples': samples,
           'camera_noise': camera_noise, 'track': bool(track), 'push_speed': float(push_speed),
           'mu_p_factors': list(mu_p_factors), 'engine': engines[0],
           **summarise_robust(rows),
           'wall_s': time.perf_counter() - t0, 'workers': workers, 'rows': rows}
    out['targets'] = verdicts(out, ROBUST_TARGETS)
    done = out['estimated']
    out['pass'] = bool(done) and all(meets(out, k, op, b) for k, op, b in ROBUST_TARGETS)
    return out
