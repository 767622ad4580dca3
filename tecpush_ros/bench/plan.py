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

"""``bench plan``: SE(2) goals reached by planned steps in the simulator."""

import json
import math
import os
import time

import numpy as np

from tecpush_ros.bench.stats import meets, put_rate, verdicts
from tecpush_ros.core.scenario import scenario_from_dict


PLAN_TARGETS = (('reached_rate', '>=', 0.95), ('plan_ms_p95', '<=', 500.0))


def random_goal(rng, sc, planner):
    """
    Return an SE(2) goal ``(3,)`` drawn with ``rng``: in ``sc``'s workspace, yaw -180..180.

    Position uniform over the workspace and yaw uniform, drawn again (the count is the second
    value) until the whole footprint at the goal is inside the workspace.
    """
    ws = sc.raw['workspace']
    for k in range(10000):
        g = np.array([rng.uniform(*ws['x']), rng.uniform(*ws['y']),
                      rng.uniform(-math.pi, math.pi)])
        if planner.outside(g[None], sc.polygon.vertices) is None:
            return g, k
    raise RuntimeError('no goal fits the workspace')


def _plan_goal(job):
    """Run one ``bench plan`` goal (a process pool's job)."""
    from tecpush_ros.bench.inprocess import se2_trial
    raw, goal, kwargs = job
    r = se2_trial(scenario_from_dict(raw), goal, **kwargs)
    return json.loads(json.dumps(r, default=float))


def bench_plan(goals=50, seed=0, max_corrections=2, track=True, workers=None):
    """
    SE(2) goals by planned TEC turns and ZMTEP translations, in the simulator.

    ``goals`` scenarios of the default family (:func:`random_trial_scenario`, ``seed``) each
    get a goal of :func:`random_goal`; :func:`~tecpush_ros.bench.inprocess.se2_trial` plans from
    the initial pose with the scenario's supports, runs each step with the sticking watch
    (the wrist camera's tracked poses with ``track``) and corrects up to ``max_corrections``
    times.  Judged on the simulator's ground truth: ``reached_rate`` within 2 deg and 2 mm
    after the corrections, ``reached_rate_open_loop`` after the first plan alone;
    ``plan_ms_p95`` over every plan made (first plans and corrections, each with the
    pusher's checks of every step); ``median_steps`` of the first plans.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from tecpush_ros.bench.families import trial_family
    from tecpush_ros.core.planning import SE2Planner
    rng = np.random.default_rng(seed)
    jobs, redrawn = [], 0
    for _ in range(int(goals)):
        raw, _ = trial_family(rng)
        sc = scenario_from_dict(raw)
        ws = sc.raw['workspace']
        planner = SE2Planner(sc.polygon, sc.feet, sc.support_weights, sc.mu_p, sc.gripper,
                             (ws['x'], ws['y']))
        goal, k = random_goal(rng, sc, planner)
        redrawn += k
        jobs.append((raw, goal.tolist(), {'max_corrections': max_corrections,
                                          'track': track, 'seed': seed}))
    workers = workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context('spawn')) as ex:
        results = list(ex.map(_plan_goal, jobs))
    wall = time.perf_counter() - t0
    rows = []
    for (raw, goal, _), r in zip(jobs, results):
        rows.append({'goal': goal, 'start': raw['object']['initial_pose'],
                     'mu_g': raw['mu_g'], 'mu_p': raw['mu_p'], 'reached': r['reached'],
                     'failed': r['failed'], 'yaw_error_deg': r['yaw_error_deg'],
                     'position_error_mm': r['position_error_mm'], 'open_loop': r['open_loop'],
                     'corrections': r['corrections'], 'steps': r['steps'], 'sim_s': r['sim_s'],
                     'plans': [{k: p[k] for k in ('label', 'plan_ms', 'weakest_margin',
                                                  'path_length')}
                               | {'steps': [(s['kind'], s['margin']) for s in p['steps']]}
                               for p in r['plans']]})
    plan_ms = [p['plan_ms'] for r in rows for p in r['plans']]
    first = [len(r['plans'][0]['steps']) for r in rows if r['plans']]
    out = {'suite': 'plan', 'goals': len(rows), 'seed': seed, 'track': track,
           'max_corrections': max_corrections, 'goals_redrawn': redrawn,
           'median_steps': float(np.median(first)) if first else None,
           'plan_ms_p95': float(np.percentile(plan_ms, 95)) if plan_ms else None,
           'plan_ms_max': float(np.max(plan_ms)) if plan_ms else None,
           'yaw_error_deg_max': max(abs(r['yaw_error_deg']) for r in rows),
           'position_error_mm_max': max(r['position_error_mm'] for r in rows),
           'median_corrections': float(np.median([r['corrections'] for r in rows])),
           'median_sim_s': float(np.median([r['sim_s'] for r in rows])),
           'wall_s': wall, 'workers': workers, 'rows': rows,
           'failures': [r for r in rows if not r['reached']]}
    put_rate(out, 'reached_rate', sum(r['reached'] for r in rows), len(rows))
    put_rate(out, 'reached_rate_open_loop',
             sum(bool(r['open_loop'] and r['open_loop']['reached']) for r in rows), len(rows))
    out['targets'] = verdicts(out, PLAN_TARGETS)
    out['pass'] = all(meets(out, k, op, b) for k, op, b in PLAN_TARGETS)
    return out
