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

"""``bench pusher``: the pusher's TEC push in the simulator, with injected slips."""

import math
import time


from tecpush_ros.bench.stats import meets
from tecpush_ros.core.scenario import load_scenario


PUSHER_TARGETS = (('yaw_error_deg_max', '<=', 0.5), ('position_error_mm_max', '<=', 1.0),
                  ('slip_mm_max', '<=', 1.0), ('abort_latency_ms_max', '<=', 200.0))


def bench_pusher(scenario='default', angles_deg=(60.0, -60.0), push_speeds=(0.01, 0.02, 0.04),
                 inject_at=(0.3, 0.7), track=True):
    """
    Run the pusher's TEC push in the simulator, tracker in the loop; worst case over a grid.

    Every (angle, push speed) runs :func:`~tecpush_ros.bench.inprocess.pusher_trial` (selection,
    plan, check, the stream the node sends, the watch on tracked poses at 16.7 Hz) and is
    judged on the simulator's ground truth: final yaw and position against the goal, the
    finger slip, the object's path against the planned one.  Then, for every angle, a slip is
    injected at each fraction of the push in ``inject_at``; ``abort_latency_ms`` runs from the
    moment the true object-in-gripper drift passes the watch's bound to the stop.
    """
    from tecpush_ros.bench.inprocess import pusher_trial

    sc = load_scenario(scenario)
    runs, aborts = [], []
    t_start = time.perf_counter()
    for a in angles_deg:
        for v in push_speeds:
            r = pusher_trial(sc, math.radians(a), v, track=track)
            runs.append({k: r[k] for k in (
                'completed', 'reason', 'yaw_error_deg', 'position_error_mm', 'slip_mm',
                'path_rms_mm', 'path_max_mm', 'truth_slip_mm', 'lost', 'plan_ms', 'config',
                'duration')} | {'angle_deg': a, 'push_speed': v})
        for f in inject_at:
            r = pusher_trial(sc, math.radians(a), push_speeds[len(push_speeds) // 2],
                             track=track, inject_at=f)
            lat = None
            if r['abort_time'] is not None and r['truth_exceeded_time'] is not None:
                lat = 1e3 * (r['abort_time'] - r['truth_exceeded_time'])
            aborts.append({'angle_deg': a, 'inject_at': f, 'stopped': not r['completed'],
                           'reason': r['reason'], 'abort_latency_ms': lat,
                           'after_injection_ms': None if r['abort_time'] is None else
                           1e3 * (r['abort_time'] - r['inject_time'])})
    done = [r for r in runs if r['completed']]

    def worst(key):
        vals = [abs(r[key]) for r in done]
        return max(vals) if vals else None
    lats = [a['abort_latency_ms'] for a in aborts]
    out = {'suite': 'pusher', 'scenario': sc.name, 'tracker': track,
           'trials': len(runs), 'completed': len(done),
           'yaw_error_deg_max': worst('yaw_error_deg'),
           'position_error_mm_max': worst('position_error_mm'),
           'slip_mm_max': worst('slip_mm'), 'path_rms_mm_max': worst('path_rms_mm'),
           'plan_ms_max': max(r['plan_ms'] for r in runs),
           'lost_frames': sum(r['lost'] for r in runs),
           'aborts_stopped': sum(a['stopped'] for a in aborts), 'aborts_tried': len(aborts),
           'abort_latency_ms_max': None if None in lats or not lats else max(lats),
           'runs': runs, 'aborts': aborts,
           'wall_s': time.perf_counter() - t_start,
           'targets': {k: f'{op} {b}' for k, op, b in PUSHER_TARGETS}}
    out['pass'] = bool(len(done) == len(runs) and out['aborts_stopped'] == len(aborts)
                       and all(meets(out, k, op, b) for k, op, b in PUSHER_TARGETS))
    return out
