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
``estimate_friction BAG``: the friction estimate again, offline, from a recorded routine.

Reads a rosbag2 (mcap or sqlite3; from the ``friction_estimator``'s own recorder or from
``ros2 bag record``) with ``rosbags``: the pushes announced on ``friction/push`` (contact,
normal, time window, the fit's parameters and the input topics as remapped), ``object/pose``,
``pusher/pose``, ``gripper/joint_states`` and, where recorded, ``pusher/wrench``.  It builds
the pushes and fits them as the node does
(:func:`~tecpush_ros.core.estimation.push_from_records`,
:func:`~tecpush_ros.core.estimation.fit_from_parameters`), prints one JSON object (with the
online answer from ``friction/result`` beside it, when recorded) and writes a PNG like the
paper's Fig. 7.  ``--method`` and ``--cone`` refit with other choices; ``--scenario`` draws
the true feet, CoM and ``l_g`` of a simulated object.  Exit code 0 on success, 1 when the fit
fails, 2 when the bag cannot be read or holds no routine.
"""

import argparse
import json
from pathlib import Path
import sys

import numpy as np
from tecpush_ros.core.estimation import (EstimationError, fit_from_parameters,
                                         force_magnitudes, push_from_records, push_step)
from tecpush_ros.core.geometry import Polygon
from tecpush_ros.ros.conversions import (ConversionError, joint_stroke, pose_to_pose2d,
                                         pose_to_tcp, stamp_to_seconds, wrench_planar_force)

INPUTS = ('object/pose', 'pusher/pose', 'gripper/joint_states', 'pusher/wrench',
          'friction/push', 'friction/result')


def _topic(names, suffix):
    """Return the recorded topic named ``suffix`` (under any namespace), or ``None``."""
    hits = [n for n in names if n == suffix or n == '/' + suffix or n.endswith('/' + suffix)]
    return sorted(hits, key=len)[0] if hits else None


def _rows(messages, convert):
    """Return ``(k, ...)`` rows ``(t, *convert(msg))``; messages it refuses are left out."""
    out = []
    for _, msg in messages:
        try:
            out.append((stamp_to_seconds(msg.header.stamp), *convert(msg)))
        except ConversionError:
            continue
    return np.array(out, dtype=float)


def records_from_bag(path):
    """
    Return ``(push records, arrays, online answer, custom data)`` from a recorded routine.

    ``arrays``: ``poses`` ``(m, 4)``, ``tcp`` ``(k, 4)``, ``strokes`` ``(j, 2)``, ``forces``
    ``(i, 2)`` or ``None``, as the node keeps them; the online answer from
    ``friction/result`` (or ``None``); the metadata's ``custom_data``.  Raises ``ValueError``
    when the bag holds no ``friction/push``.
    """
    from tecpush_ros.ros.recording import read_bag
    bag = read_bag(path)
    names = [n for n in bag if n is not None]
    topics = {k: _topic(names, k) for k in INPUTS}
    if topics['friction/push'] is None or not bag[topics['friction/push']]:
        raise ValueError(f'{path}: no friction/push messages: not a recording of the '
                         'estimation routine')
    records = [json.loads(m.data) for _, m in bag[topics['friction/push']]]
    params = records[0]['parameters']
    for name, topic in records[0].get('topics', {}).items():   # the node's remappings
        if name in topics and topic in bag:
            topics[name] = topic

    def get(name):
        return bag[topics[name]] if topics[name] else []
    arrays = {
        'poses': _rows(get('object/pose'), lambda m: pose_to_pose2d(m.pose)),
        'tcp': _rows(get('pusher/pose'), lambda m: (lambda p: (p[0], p[1], p[3]))(
            pose_to_tcp(m.pose, 0.1))),
        'strokes': _rows(get('gripper/joint_states'),
                         lambda m: (joint_stroke(m, params['gripper.joints']),)),
        'forces': _rows(get('pusher/wrench'), lambda m: tuple(wrench_planar_force(m))),
    }
    # the tare the routine took before its pushes (recorded with each push)
    arrays['forces'] = (force_magnitudes(arrays['forces'], records[0].get('force_tare'))
                        if len(arrays['forces']) else None)
    online = [json.loads(m.data) for _, m in get('friction/result')]
    return records, arrays, (online[-1] if online else None), bag[None]


def estimate_from_bag(path, method=None, mu_p=None):
    """
    Re-estimate a recorded routine; return ``(Fit, polygon, parameters, answer dict)``.

    ``method`` (``qp``/``lp``) and ``mu_p`` (the cone; ``0`` or more) override the recorded
    parameters.  Raises ``ValueError`` for a bag without a routine and
    :class:`~tecpush_ros.core.estimation.EstimationError` when the fit fails.
    """
    records, a, online, meta = records_from_bag(path)
    params = dict(records[0]['parameters'])
    if method is not None:
        params['method'] = method
    if mu_p is not None:
        params['cone.enabled'], params['cone.mu_p'] = True, float(mu_p)
    polygon = Polygon(np.asarray(params['object.polygon'], float).reshape(-1, 2))
    pushes = [push_from_records(a['poses'], a['tcp'], a['strokes'], r['normal'],
                                params['gripper.finger_radius'], r['t0'], r['t1'],
                                a['forces'], r.get('edge')) for r in records]
    # the pushes the routine used: one whose contact came off its edge was replaced (its
    # record says used false; recordings from before that field used every push)
    fit = fit_from_parameters(polygon, [p for r, p in zip(records, pushes)
                                        if r.get('used', True)], params)
    answer = {'success': True, **fit.summary(),
              'pushes': [{**push_step(r['contact'], p, r['duration']),
                          'used': r.get('used', True)} for r, p in zip(records, pushes)],
              'bag': str(path), 'recording_ended': meta.get('tecpush_ros.ended')}
    if online is not None:
        answer['online'] = {k: online.get(k) for k in ('success', 'com', 'mu_g_weight',
                                                       'reason')}
        if online.get('success'):
            answer['online_com_diff_m'] = float(np.linalg.norm(   # both rounded to 1 um
                np.subtract(answer['com'], online['com'])))
    return fit, polygon, params, answer


def main(argv=None):
    """Command-line entry point."""
    ap = argparse.ArgumentParser(
        description='Re-estimate friction from a rosbag2 recording of the estimation routine')
    ap.add_argument('bag', help='rosbag2 directory')
    ap.add_argument('--method', choices=('qp', 'lp'), default=None,
                    help='refit by this method (default: as recorded)')
    ap.add_argument('--cone', type=float, default=None, metavar='MU_P',
                    help="keep the pushing force in the pusher's friction cone")
    ap.add_argument('--json', dest='json_path', default=None, help='write the answer here')
    ap.add_argument('--png', default=None,
                    help='figure path (default: BAG_friction.png beside the bag)')
    ap.add_argument('--no-figure', action='store_true', help='write no figure')
    ap.add_argument('--scenario', default=None,
                    help='a scenario name or file: draw its true feet, CoM and l_g')
    args = ap.parse_args(argv)
    try:
        fit, polygon, params, answer = estimate_from_bag(args.bag, args.method, args.cone)
    except (ValueError, OSError, KeyError) as e:
        if isinstance(e, EstimationError):
            answer = {'success': False, 'reason': str(e), 'bag': args.bag}
            print(json.dumps(answer))
            return 1
        print(f'estimate_friction: {e}', file=sys.stderr)
        return 2
    if not args.no_figure:
        answer['figure'] = _figure(args, fit, polygon, params)
    text = json.dumps(answer, separators=(',', ':'))
    if args.json_path:
        Path(args.json_path).write_text(text + '\n')
    print(text)
    return 0


def _figure(args, fit, polygon, params):
    from tecpush_ros.core.plotting import plot_estimate
    png = args.png or str(Path(args.bag).resolve()) + '_friction.png'
    true = {}
    if args.scenario:
        from tecpush_ros.core.mechanics import ground_resultant, twist_about
        from tecpush_ros.core.scenario import load_scenario
        sc = load_scenario(args.scenario)
        twist = twist_about(np.asarray(params['goal.rotation_centre'], float),
                            float(np.sign(params['goal.angle'])))
        true = {'true_feet': sc.feet, 'true_com': sc.com,
                'true_l_g': ground_resultant(sc.feet, sc.support_weights, twist).l_g()}
    e = fit.estimate
    return plot_estimate(png, polygon, e.points, e.weights, e.com, fit.l_g,
                         params['goal.rotation_centre'], title=f'{Path(args.bag).name}: '
                         f'{e.method}, CoM ({1e3 * e.com[0]:.1f}, {1e3 * e.com[1]:.1f}) mm',
                         **true)


if __name__ == '__main__':
    raise SystemExit(main())
