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
``bench <suite> --json PATH``: speed and accuracy benchmarks (``make bench`` runs all).

Suites: ``tec``: every TEC candidate of the default scenario at a fine resolution, the
closed-form friction-aware test and margin against a straightforward LP per candidate.
``sim``: the simulator's ground friction against the Coulomb sum on circular paths (its own
friction model and pybullet's cone friction), and its real-time factor with the RGB-D camera.
"""

import argparse
import json
import platform
import sys
import time

import numpy as np

from tecpush_ros.core.geometry import cross2
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.core.tec import evaluate_candidates, friction_cone_edges


def lp_sticks(cp1, n1, cp2, n2, wrench, mu_p, ref, length):
    """Naive reference: one LP (scipy HiGHS) for one contact pair; True when it sticks."""
    from scipy.optimize import linprog

    cols = []
    for cp, n in ((cp1, n1), (cp2, n2)):
        for e in friction_cone_edges(n, mu_p):
            cols.append([e[0], e[1], float(cross2(cp - ref, e)) / length])
    w = np.array(wrench, dtype=float)
    w[2] = (w[2] - float(cross2(ref, w[:2]))) / length
    res = linprog(np.zeros(4), A_eq=np.array(cols).T, b_eq=w, bounds=[(0, None)] * 4,
                  method='highs')
    return res.status == 0


def bench_tec(scenario='default', resolution=0.00025, naive_samples=2000, repeats=3, seed=0):
    """Time the vectorised evaluation against the LP; return the JSON-ready dict."""
    sc = load_scenario(scenario)
    mu = sc.mu_p if sc.mu_p > 0 else 0.38
    args = (sc.polygon, sc.feet, sc.support_weights, sc.goal_twist(), mu, sc.gripper)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        cands = evaluate_candidates(*args, resolution=resolution)
        times.append(time.perf_counter() - t0)
    n = len(cands)
    per_s = n / min(times)
    rng = np.random.default_rng(seed)
    idx = rng.choice(n, size=min(naive_samples, n), replace=False)
    info = cands.info
    t0 = time.perf_counter()
    lp = np.array([lp_sticks(cands.cp1[i], cands.n1[i], cands.cp2[i], cands.n2[i],
                             info['wrench'], mu, info['ref'], info['length']) for i in idx])
    naive_s = time.perf_counter() - t0
    naive_per_s = len(idx) / naive_s
    fast = cands.margin[idx] >= 0.0
    return {
        'suite': 'tec', 'scenario': sc.name, 'mu_p': mu, 'resolution_m': resolution,
        'candidates': int(n), 'seconds': min(times),
        'candidates_per_s': per_s,
        'naive_candidates_per_s': naive_per_s, 'naive_samples': int(len(idx)),
        'speedup': per_s / naive_per_s,
        'agreement': float(np.mean(lp == fast)),
        'sticking_fraction': float(np.mean(fast)),
        'targets': {'candidates_per_s': '>= 1e6', 'speedup': '>= 200', 'agreement': '= 1.0'},
        'pass': bool(per_s >= 1e6 and per_s / naive_per_s >= 200 and np.all(lp == fast)),
    }


def bench_sim(scenario='default', angle=0.3, seconds=5.0, centres=None):
    """Friction fidelity of both friction models and the simulator's speed on one core."""
    from tecpush_ros.sim.fidelity import DEFAULT_CENTRES, friction_fidelity, speed

    sc = load_scenario(scenario)
    centres = DEFAULT_CENTRES if centres is None else centres
    out = {'suite': 'sim', 'scenario': sc.name, 'friction_model': 'coulomb'}
    coulomb = friction_fidelity(sc, centres, 'coulomb', angle)
    out.update({k: v for k, v in coulomb.items() if k != 'paths'})
    out['paths'] = coulomb['paths']
    native = friction_fidelity(sc, centres, 'pybullet', angle)
    out['pybullet_cone_friction'] = {k: v for k, v in native.items() if k != 'paths'}
    rtf, render_ms = speed(sc, seconds, render=True)
    out['real_time_factor'] = rtf
    out['render_ms'] = render_ms
    out['physics_only_real_time_factor'], _ = speed(sc, seconds, render=False)
    out['targets'] = {'friction_force_err_pct': '<= 5', 'friction_moment_err_pct': '<= 5',
                      'friction_direction_err_deg': '<= 2', 'real_time_factor': '>= 1.0'}
    out['pass'] = bool(out['friction_force_err_pct'] <= 5 and out['friction_moment_err_pct'] <= 5
                       and out['friction_direction_err_deg'] <= 2 and rtf >= 1.0)
    return out


SUITES = {'tec': bench_tec, 'sim': bench_sim}
QUICK = {'tec': {'resolution': 0.002, 'naive_samples': 200, 'repeats': 1},
         'sim': {'angle': 0.15, 'seconds': 1.0, 'centres': ((0.03, 0.02), (0.0, -0.25))}}


def main(argv=None):
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description='tecpush_ros benchmarks')
    ap.add_argument('suite', choices=sorted(SUITES) + ['all'])
    ap.add_argument('--json', dest='json_path', default=None, help='write results here')
    ap.add_argument('--quick', action='store_true', help='small sizes (for tests)')
    args = ap.parse_args(argv)
    suites = sorted(SUITES) if args.suite == 'all' else [args.suite]
    results = {}
    for name in suites:
        kwargs = QUICK.get(name, {}) if args.quick else {}
        results[name] = SUITES[name](**kwargs)
    out = results[suites[0]] if len(suites) == 1 else results
    out['host'] = {'python': sys.version.split()[0], 'machine': platform.machine()}
    text = json.dumps(out, indent=2)
    if args.json_path:
        with open(args.json_path, 'w') as f:
            f.write(text + '\n')
    print(text)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
