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

"""``bench verdict``: configurations the selector calls achievable or not, pushed."""


from tecpush_ros.bench.stats import measure, meets, put_rate, verdicts, worst
from tecpush_ros.core.scenario import load_scenario


def bench_verdict(scenario='default', per_class=50, resolution=0.01, seed=0, engine='pybullet'):
    """
    Compare the selector's achievable / not verdict with simulated TEC trials on a scenario.

    ``per_class`` configurations are drawn (``seed``) from the achievable ones and as many from
    those that fail only the sticking test; each is pushed through the scenario's goal by
    :func:`tecpush_ros.bench.inprocess.tec_trial` and judged on the simulator's truth by the
    paper's criteria (yaw error under 5 deg, slip under 5 mm).  Each rate with its count and Wilson
    interval; ``sweep`` makes the study systematic over objects.  ``engine`` (``pybullet``,
    ``mujoco`` or ``both``) judges the same draws; the figures are the first engine's, with
    ``engines`` (each one's rates) and, with ``both``, ``engine_agreement`` and the trials the
    engines disagree on.
    """
    from tecpush_ros.bench.inprocess import verdict_agreement
    from tecpush_ros.bench.sweep import engine_agreement, put_rates
    from tecpush_ros.sim.engines import engines_of

    sc = load_scenario(scenario)
    engines = engines_of(engine)
    out = {'suite': 'verdict', 'scenario': sc.name, 'mu_p': sc.mu_p, 'per_class': per_class,
           'seed': seed, 'engine': engines[0]}
    runs = {}
    for e in engines:
        runs[e] = measure(out, 'study', verdict_agreement, sc, per_class, resolution,
                          seed=seed, engine=e)[0]
        out.pop('study')
    if len(engines) > 1 and all(runs.values()):
        out['engines'] = {}
        for e, run in runs.items():
            rates = put_rates({}, agreement=(t['agrees'] for t in run['trials']),
                              achievable_success_rate=(t['success'] for t in run['trials']
                                                       if t['verdict'] == 'achievable'))
            out['engines'][e] = rates
        out.update(engine_agreement(
            [{k: t[k] for k in ('index', 'verdict', 'margin')}
             for t in runs[engines[0]]['trials']], {e: runs[e]['trials'] for e in engines}))
    r = runs[engines[0]]
    if r is not None:
        out.update(r)
        trials = r['trials']
        ach = [t for t in trials if t['verdict'] == 'achievable']
        bad = [t for t in trials if t['verdict'] == 'not_sticking']
        put_rate(out, 'agreement', sum(t['agrees'] for t in trials), len(trials))
        put_rate(out, 'achievable_success_rate', sum(t['success'] for t in ach), len(ach))
        put_rate(out, 'not_sticking_failure_rate', sum(not t['success'] for t in bad),
                 len(bad))
        out['achievable_worst_yaw_error_deg'] = worst(ach, 'yaw_error_deg')[0]
        out['achievable_worst_slip_mm'] = worst(ach, 'slip_mm')[0]
    # Achievable is meant to be sufficient for sticking: every such trial should succeed.
    out['targets'] = verdicts(out, VERDICT_TARGETS)
    out['pass'] = all(meets(out, k, op, b) for k, op, b in VERDICT_TARGETS)
    return out


VERDICT_TARGETS = (('achievable_success_rate', '>=', 1.0),)
