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

Each suite is a module of :mod:`tecpush_ros.bench`; this one names them and runs them.

Suites: ``tec``: every TEC candidate of the default scenario at a fine resolution, the
closed-form friction-aware test and margin against a straightforward LP per candidate.
``sim``: the simulator's ground friction against the Coulomb sum on circular paths (its own
friction model and pybullet's cone friction), and its real-time factor with the RGB-D camera.
``tracker``: the optimised SIFT tracker against the paper's full-frame pipeline on a sequence
made from a real photograph (:mod:`tecpush_ros.bench.sequences`), one core.  ``robust``: the
selector's point and robust choices from the same estimates on random objects, pushed in the
simulator (:func:`bench_robust`).  ``mujoco``: the MuJoCo judge against closed forms
(:mod:`tecpush_ros.bench.mujoco_checks`).  ``grip``: the jaw's forces (normals, squeeze)
through ``sweep random``'s first choices (:mod:`tecpush_ros.bench.grip`).  ``--engine``
judges ``verdict``, ``grip`` and ``robust`` on the engines it names (``pybullet,drake``).
The others are listed in :data:`SUITES`.
"""

import argparse
import json
import platform
import sys

from tecpush_ros.bench.friction import bench_friction, bench_friction_noise
from tecpush_ros.bench.grip import bench_grip
from tecpush_ros.bench.mujoco_checks import bench_drake, bench_mujoco
from tecpush_ros.bench.plan import bench_plan
from tecpush_ros.bench.pusher import bench_pusher
from tecpush_ros.bench.robust import bench_robust
from tecpush_ros.bench.simulator import bench_sim
from tecpush_ros.bench.tec import bench_tec
from tecpush_ros.bench.tracker import bench_tracker
from tecpush_ros.bench.transport import bench_transport
from tecpush_ros.bench.trial import bench_family, bench_trial, bench_trial_in_process
from tecpush_ros.bench.verdict import bench_verdict
from tecpush_ros.core.tec import VERDICT_RULES
from tecpush_ros.sim.engines import ENGINE_HELP


def bench_soak(**kwargs):
    """Run :func:`tecpush_ros.bench.soak.bench_soak` (100 trials, then the faults)."""
    from tecpush_ros.bench.soak import bench_soak as soak
    return soak(**kwargs)


def bench_stops(**kwargs):
    """Run :func:`tecpush_ros.bench.stops.bench_stops` (each busy node stopped 100 times)."""
    from tecpush_ros.bench.stops import bench_stops as stops
    return stops(**kwargs)


SUITES = {'tec': bench_tec, 'sim': bench_sim, 'tracker': bench_tracker,
          'transport': bench_transport, 'verdict': bench_verdict, 'pusher': bench_pusher,
          'friction': bench_friction, 'friction_noise': bench_friction_noise,
          'trial': bench_trial, 'trial_in_process': bench_trial_in_process,
          'soak': bench_soak, 'plan': bench_plan,
          'robust': bench_robust, 'stops': bench_stops, 'mujoco': bench_mujoco,
          'drake': bench_drake,
          'grip': bench_grip,
          'family': bench_family}
#: The suites a ``--engine`` judges (the others measure one engine, or none).
ENGINE_SUITES = ('verdict', 'grip', 'robust')
COUNTED = ('family', 'trial', 'trial_in_process')     # the suites ``--n`` sizes
QUICK = {'tec': {'resolution': 0.002, 'naive_samples': 200, 'repeats': 1,
                 'boundary_samples': 100},
         'sim': {'sim_seconds': 1.0, 'mu_p': (0.38,),
                 'grid': {'foot_speed': (0.01,), 'mu_g': (0.3,), 'time_step': (1 / 240,),
                          'centre': ('inside', 'far')},
                 'creep': {'fractions': (0.99,), 'hold': 0.5, 'release': 0.2,
                           'time_steps': (1 / 240,)}, 'arm_angle_deg': 15.0,
                 'step_pushes': 1, 'step_angle_deg': 30.0},
         'tracker': {'frames': 24, 'variants': ['naive', 'optimised'], 'grid_frames': 12,
                     'conditions': 'quick'},
         'verdict': {'per_class': 1},
         'pusher': {'angles_deg': (60.0,), 'push_speeds': (0.05,), 'inject_at': (0.5,)},
         'friction': {'layouts': ['offset_com'], 'push_speed': 0.02},
         'friction_noise': {'levels_mm': (0.0, 0.2), 'seeds': 1},
         'trial': {'trials': 1, 'workers': 1},
         'trial_in_process': {'trials': 1, 'workers': 1},
         'plan': {'goals': 1, 'max_corrections': 1, 'track': False, 'workers': 1},
         'robust': {'scenes': 1, 'samples': 4, 'track': False, 'workers': 1,
                    'push_speed': 0.02},
         'soak': {'trials': 5, 'quick': True},
         'stops': {'stops': 3},
         'transport': {'sim_seconds': 4.0},
         'mujoco': {'quick': True},
         'drake': {'quick': True},
         'grip': {'scenes': 1},
         'family': {'trials': 1, 'workers': 1, 'refusal_top': 2}}


def main(argv=None):
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description='tecpush_ros benchmarks')
    ap.add_argument('suite', choices=sorted(SUITES) + ['all'])
    ap.add_argument('--json', dest='json_path', default=None, help='write results here')
    ap.add_argument('--quick', action='store_true', help='small sizes (for tests)')
    ap.add_argument('--engine', default=None, type=str,
                    help=f'{", ".join(ENGINE_SUITES)}: {ENGINE_HELP} (default pybullet)')
    ap.add_argument('--rule', default=None, choices=sorted(VERDICT_RULES),
                    help='grip: the verdict rule whose first choices are pushed (default '
                    'exists, the test of the paper)')
    ap.add_argument('--seed', type=int, default=None, help='grip: the scenes drawn (0)')
    ap.add_argument('--n', type=int, default=None,
                    help=f'{", ".join(COUNTED)}: the number of trials (default: the suite\'s)')
    args = ap.parse_args(argv)
    suites = sorted(SUITES) if args.suite == 'all' else [args.suite]
    if args.engine and not set(suites) & set(ENGINE_SUITES):
        ap.error(f'--engine is for {", ".join(ENGINE_SUITES)}')
    if (args.rule or args.seed is not None) and suites != ['grip']:
        ap.error('--rule and --seed are for grip')
    if args.n is not None and (len(suites) != 1 or suites[0] not in COUNTED or args.n < 1):
        ap.error(f'--n (at least 1) is for one of {", ".join(COUNTED)}')
    results, failed = {}, []
    for name in suites:
        kwargs = dict(QUICK.get(name, {})) if args.quick else {}
        if args.engine and name in ENGINE_SUITES:
            kwargs['engine'] = args.engine
        if args.rule:
            kwargs['rule'] = args.rule
        if args.seed is not None:
            kwargs['seed'] = args.seed
        if args.n is not None:
            kwargs['trials'] = args.n
        try:
            results[name] = SUITES[name](**kwargs)
        except Exception as e:   # noqa: B902 - one failed suite must not lose the others
            print(f'bench {name} failed: {type(e).__name__}: {e}', file=sys.stderr)
            results[name] = {'suite': name, 'error': f'{type(e).__name__}: {e}', 'pass': False}
            failed.append(name)
        if results[name].get('errors'):   # a suite with a failed measurement does not pass
            results[name]['pass'] = False
            failed.append(name)
    out = results[suites[0]] if len(suites) == 1 else results
    out['host'] = {'python': sys.version.split()[0], 'machine': platform.machine()}
    text = json.dumps(out, indent=2)
    if args.json_path:
        with open(args.json_path, 'w') as f:
            f.write(text + '\n')
    print(text)
    return 1 if failed else 0


if __name__ == '__main__':
    raise SystemExit(main())
