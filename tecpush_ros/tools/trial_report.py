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
``trial_report BAG...``: the metrics of recorded re-orientation trials, as a table and plots.

Reads each bag with ``rosbags`` (from the ``reorient`` node's recorder, or ``ros2 bag record``
of the same topics): the result from ``reorient/result``, the tracked ``object/pose`` (and the
simulator's ``sim/object_pose`` where recorded), ``pusher/state`` and ``tec/selected``.  Prints
one row a trial and writes, a trial, ``NAME_path.png`` (the object's path against the planned
circle, the selected contacts at the start) and ``NAME_time.png`` (yaw and the pusher's slip
estimate over time).  Exit code 0 when every bag was read, 2 otherwise.
"""

import argparse
import json
import math
import os
import sys

import numpy as np
from tecpush_ros.core.geometry import se2_apply
from tecpush_ros.core.paths import rotate_pose
from tecpush_ros.ros.recording import find_topic, read_bag, stamped_poses

TOPICS = ('reorient/result', 'object/pose', 'sim/object_pose', 'pusher/state', 'tec/selected')
COLUMNS = ('success', 'yaw_error_deg', 'position_error_mm', 'slip_mm', 'margin', 'duration_s',
           'failed_step')


def read_trial(path):
    """Return ``(result dict, arrays)`` of one recorded trial (``ValueError`` if none)."""
    bag = read_bag(path, skip_types=('sensor_msgs/msg/Image',))
    results = find_topic(bag, 'reorient/result')
    if not results:
        raise ValueError(f'{path}: no reorient/result: not a recorded trial')
    res = {}
    for kv in results[-1][1].values:
        try:
            res[kv.key] = json.loads(kv.value)
        except ValueError:
            res[kv.key] = kv.value
    states = []
    for t, m in find_topic(bag, 'pusher/state'):
        st = json.loads(m.data)
        states.append((t * 1e-9, st.get('slip_mm'), st.get('phase')))
    arrays = {'tracked': stamped_poses(find_topic(bag, 'object/pose')),
              'truth': stamped_poses(find_topic(bag, 'sim/object_pose')),
              'states': states,
              'selected': [(p.position.x, p.position.y)
                           for _, m in find_topic(bag, 'tec/selected')[-1:] for p in m.poses],
              'ended': bag[None].get('tecpush_ros.ended')}
    return res, arrays


def _plots(name, res, a, out):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    paths = []
    fig, ax = plt.subplots(figsize=(5.5, 4.8))
    for key, style, label in (('truth', 'k-', 'simulator (truth)'),
                              ('tracked', 'g.', 'tracked')):
        p = a[key]
        if len(p):
            ax.plot(p[:, 1], p[:, 2], style, ms=2, lw=1, label=label)
    goal, start = res.get('goal'), res.get('start_pose')
    if goal and start:
        c = se2_apply(tuple(start), np.asarray(goal['rotation_centre'], float)[None])[0]
        arc = np.array([rotate_pose(start, c, s * goal['angle'])[:2]
                        for s in np.linspace(0.0, 1.0, 60)])
        ax.plot(arc[:, 0], arc[:, 1], '--', color='orange', label='planned (sticking)')
        ax.plot(*c, 'x', color='hotpink', ms=9, mew=2, label='rotation centre')
        if a['selected']:
            sel = se2_apply(tuple(start), np.asarray(a['selected']))
            ax.plot(sel[:, 0], sel[:, 1], 'o', color='royalblue', label='selected contacts')
    ax.set_aspect('equal')
    ax.grid(alpha=0.3)
    ax.set_xlabel('x [m], table')
    ax.set_ylabel('y [m]')
    ax.legend(fontsize=7)
    ax.set_title(f'{name}: yaw error {res.get("yaw_error_deg")} deg', fontsize=9)
    fig.tight_layout()
    paths.append(os.path.join(out, f'{name}_path.png'))
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 4.8), sharex=False)
    for key, style in (('truth', 'k-'), ('tracked', 'g.')):
        p = a[key]
        if len(p):
            a1.plot(p[:, 0] - p[0, 0], np.degrees(np.unwrap(p[:, 3])), style, ms=2, lw=1,
                    label=key)
    a1.set_ylabel('yaw [deg]')
    a1.legend(fontsize=7)
    a1.grid(alpha=0.3)
    slip = [(t, s) for t, s, _ in a['states'] if s is not None]
    if slip:
        s = np.array(slip)
        a2.plot(s[:, 0] - s[0, 0], s[:, 1], 'r-', lw=1)
    a2.set_xlabel('t [s] (sim time above, bag time below)')
    a2.set_ylabel('slip estimate [mm]')
    a2.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(os.path.join(out, f'{name}_time.png'))
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)
    return paths


def report(path, out=None):
    """Read one trial and write its plots (into ``out``, else beside the bag); a dict."""
    res, a = read_trial(path)
    name = os.path.basename(os.path.normpath(str(path)))
    out = out or os.path.dirname(os.path.abspath(str(path)))
    os.makedirs(out, exist_ok=True)
    row = {k: res.get(k) for k in COLUMNS}
    row.update(bag=str(path), ended=a['ended'], tracked_poses=len(a['tracked']))
    return {'row': row, 'result': res, 'plots': _plots(name, res, a, out)}


def main(argv=None):
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('bags', nargs='+', help='rosbag2 directories of trials')
    ap.add_argument('--out', default=None, help='plot directory (default: beside each bag)')
    ap.add_argument('--json', dest='json_path', default=None, help='write the rows here')
    args = ap.parse_args(argv)
    rows, code = [], 0
    print(' | '.join(('bag',) + COLUMNS))
    for b in args.bags:
        try:
            r = report(b, args.out)
        except (ValueError, OSError, KeyError) as e:
            print(f'trial_report: {e}', file=sys.stderr)
            code = 2
            continue
        rows.append(r['row'])
        cells = [os.path.basename(os.path.normpath(b))]
        for k in COLUMNS:
            v = r['row'][k]
            cells.append(f'{v:.3f}' if isinstance(v, float) and math.isfinite(v) else str(v))
        print(' | '.join(cells))
        print('  plots: ' + ', '.join(r['plots']))
    if args.json_path:
        with open(args.json_path, 'w') as f:
            json.dump(rows, f, indent=1)
    return code


if __name__ == '__main__':
    raise SystemExit(main())
