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

"""``bench friction`` and ``bench friction_noise``: the estimation routine against ``l_g``."""

import copy
import math

import numpy as np

from tecpush_ros.bench.stats import meets, verdicts, worst
from tecpush_ros.core.geometry import cross2
from tecpush_ros.core.scenario import load_scenario


FRICTION_TARGETS = (('solve_ms_max', '<=', 20.0), ('com_err_mm_worst', '<=', 3.0),
                    ('lg_angle_err_deg_worst', '<=', 2.0), ('lg_offset_mm_worst', '<=', 3.0))
FRICTION_LAYOUTS = {
    'corner_feet': {},
    'central_feet': {'feet': [[0.03, 0.02], [-0.03, 0.02], [-0.03, -0.02], [0.03, -0.02]]},
    'separated_feet': {'feet': [[0.07, 0.05], [0.07, -0.05], [-0.07, 0.0]]},
    'offset_com': {'cells': [[0, 3], [1, 3]]},
}
FRICTION_CENTRES = ((0.02, 0.01), (0.0, -0.06), (0.0, -0.15), (0.0, -0.4), (0.0, -1.0))


def _layout(base, spec):
    import copy
    raw = copy.deepcopy(base.raw)
    if 'feet' in spec:
        raw['object']['feet']['positions'] = spec['feet']
    if 'cells' in spec:
        raw['object']['lead_blocks']['cells'] = spec['cells']
    from tecpush_ros.core.scenario import scenario_from_dict
    return scenario_from_dict(raw, base.name)


def lg_errors(est_points, est_weights, feet, loads, mu_g, centre):
    """
    Return the angle [deg] between the estimated and the true ``l_g``, and their offset [mm].

    The estimate's supports ``(n, 2)`` with weights ``(n,)`` (any scale), the true ``feet``
    ``(m, 2)`` with their normal ``loads`` [N] at ``mu_g``, for a turn about ``centre``
    ``(2,)`` [m] (object frame); the offset is the true line's distance from the estimated
    line's point nearest the object's origin.
    """
    from tecpush_ros.core.mechanics import ground_resultant, twist_about
    tw = twist_about(centre, 1.0)
    e = ground_resultant(est_points, est_weights, tw)
    t = ground_resultant(feet, mu_g * np.asarray(loads), tw)
    ang = math.degrees(abs(math.atan2(cross2(e.force, t.force), float(e.force @ t.force))))
    le, lt = e.l_g(), t.l_g()
    # the point of the estimated l_g nearest the object's origin, and its distance to the true
    p = le.point - (le.point @ le.direction) * le.direction
    off = abs(float(cross2(lt.direction, p - lt.point)))
    return ang, 1e3 * off


def bench_friction(scenario='default', layouts=None, push_speed=0.01, track=True):
    """
    Friction estimation by the paper's routine in the simulator, tracker in the loop.

    For each layout (the paper's corner feet, central feet, three separated feet, an offset
    CoM) :func:`~tecpush_ros.bench.inprocess.friction_routine` pushes eight times; the QP and LP
    estimates are scored on the scenario's true CoM and on the true ``l_g`` (the feet with the
    loads pybullet's contact solve gave them at rest) for five rotation centres from inside the
    footprint to 1 m away.  The headline is the worst over every centre and layout
    (``*_worst``, with where: ``*_worst_at``); each layout's row has its per-centre errors
    (``centres``) and their median beside them.  ``cone_*``: the QP with the pusher's friction
    cone (the scenario's mu_p); ``scale_err_pct``: mu_g m g fitted to the wrist force-torque
    sensor's readings (the scenario's ``force_sensor``: noise, bias, rate; tared first),
    against mu_g times the feet's loads, with the sensor's noise in percent of that force
    beside it (``force_noise_pct``) and the tare's error (``tare_err_n``).
    """
    from tecpush_ros.bench.inprocess import friction_routine
    from tecpush_ros.core.estimation import estimate_weights

    base = load_scenario(scenario)
    rows = {}
    for name in layouts or FRICTION_LAYOUTS:
        sc = _layout(base, FRICTION_LAYOUTS[name])
        r = friction_routine(sc, push_speed=push_speed, track=track)
        true_scale = sc.mu_g * float(np.sum(r['loads']))
        row = {'estimate_s': r['wall_s'], 'lost_frames': r['lost'],
               'true_com': sc.com.tolist(), 'scale': r['scale'], 'true_scale': true_scale,
               'scale_misfit': r['scale_misfit'],
               'scale_err_pct': 100.0 * abs(r['scale'] - true_scale) / true_scale,
               # the wrist sensor's noise against the force it measures, and its tare's error
               'force_noise_pct': 100.0 * r['force_sensor'].noise_force / true_scale,
               'tare_err_n': None if r['force_tare'] is None else float(np.hypot(
                   *(np.asarray(r['force_tare']) - r['force_bias'])))}
        qp = r['estimates']['qp']
        ests = dict(r['estimates'])
        ests['cone'] = estimate_weights(qp.points, r['pushes'], 'qp', mu_p=sc.mu_p)
        for m, e in ests.items():
            pre = '' if m == 'qp' else f'{m}_'
            errs = [lg_errors(e.points, e.weights, sc.feet, r['loads'], sc.mu_g, c)
                    for c in FRICTION_CENTRES]
            row.update({f'{pre}solve_ms': e.solve_ms,
                        f'{pre}com_err_mm': 1e3 * float(np.linalg.norm(e.com - sc.com)),
                        f'{pre}lg_angle_err_deg': float(np.median([a for a, _ in errs])),
                        f'{pre}lg_offset_mm': float(np.median([o for _, o in errs])),
                        f'{pre}centres': [{'centre': list(c), 'lg_angle_err_deg': a,
                                           'lg_offset_mm': o}
                                          for c, (a, o) in zip(FRICTION_CENTRES, errs)],
                        f'{pre}com': e.com.tolist()})
        rows[name] = row
    out = {'suite': 'friction', 'scenario': base.name, 'tracker': track, 'layouts': rows,
           'grid_points': 225, 'pushes': 8}
    for key in ('solve_ms', 'com_err_mm', 'lg_angle_err_deg', 'lg_offset_mm', 'estimate_s',
                'scale_err_pct'):
        out[f'{key}_max'] = max(r[key] for r in rows.values())
        if key not in ('estimate_s', 'scale_err_pct'):
            for pre in ('lp', 'cone'):
                out[f'{pre}_{key}_max'] = max(r[f'{pre}_{key}'] for r in rows.values())
    for pre in ('', 'lp_', 'cone_'):
        every = [dict(c, layout=name) for name, r in rows.items() for c in r[f'{pre}centres']]
        for key in ('lg_angle_err_deg', 'lg_offset_mm'):
            v, at = worst(every, key)
            out[f'{pre}{key}_worst'] = v
            out[f'{pre}{key}_worst_at'] = None if at is None else {
                'layout': at['layout'], 'centre': at['centre']}
        v, at = worst([dict(r, layout=n) for n, r in rows.items()], f'{pre}com_err_mm')
        out[f'{pre}com_err_mm_worst'] = v
        out[f'{pre}com_err_mm_worst_at'] = None if at is None else at['layout']
    out['targets'] = verdicts(out, FRICTION_TARGETS)
    out['pass'] = all(meets(out, k, op, b) for k, op, b in FRICTION_TARGETS)
    return out


NOISE_LEVELS_MM = (0.0, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)


def bench_friction_noise(scenario='default', levels_mm=NOISE_LEVELS_MM, seeds=5,
                         yaw_deg_per_mm=0.2):
    """
    Estimation error against tracking noise: the curve of doc/nodes.md (friction estimator).

    Eight exact quasi-static pushes of 5 cm (:func:`~tecpush_ros.core.estimation.synthetic_push`)
    of the scenario's feet with their loads, at the routine's perimeter contacts, 61 poses
    each (a 16.7 Hz tracker at 1.4 cm/s); Gaussian noise of ``sigma`` [mm] on x and y and
    ``yaw_deg_per_mm * sigma`` [deg] on the yaw, ``seeds`` draws a level.  Scored on the true
    CoM and on the true ``l_g`` of the five rotation centres of ``bench friction`` (median over
    the centres, worst over the seeds), QP and LP.
    """
    from tecpush_ros.core.estimation import (estimate_weights, perimeter_contacts,
                                             support_grid, synthetic_push)
    sc = load_scenario(scenario)
    pts = support_grid(sc.polygon, 15)
    # the pushes are made by the true feet, which are not grid points: even without noise
    # the fit on the grid is an approximation, as it is for a real object
    feet_w = sc.support_weights / sc.support_weights.sum()
    clean = [synthetic_push(sc.feet, feet_w, cp, n) for cp, n in zip(*perimeter_contacts(
        sc.polygon, 8))]
    rng = np.random.default_rng(0)
    rows = []
    for sigma in levels_mm:
        worst = {}
        for _ in range(int(seeds)):
            noisy = []
            for p in clean:
                q = copy.deepcopy(p)
                q.poses = p.poses + rng.normal(0.0, 1.0, p.poses.shape) * [
                    1e-3 * sigma, 1e-3 * sigma, math.radians(yaw_deg_per_mm * sigma)]
                noisy.append(q)
            for m in ('qp', 'lp'):
                e = estimate_weights(pts, noisy, m)
                errs = [lg_errors(e.points, e.weights, sc.feet, sc.support_weights / sc.mu_g,
                                  sc.mu_g, c) for c in FRICTION_CENTRES]
                vals = {'com_err_mm': 1e3 * float(np.linalg.norm(e.com - sc.com)),
                        'lg_angle_err_deg': float(np.median([a for a, _ in errs])),
                        'lg_offset_mm': float(np.median([o for _, o in errs]))}
                for k, v in vals.items():
                    key = f'{m}_{k}'
                    worst[key] = max(worst.get(key, 0.0), v)
        rows.append({'sigma_mm': sigma, 'sigma_yaw_deg': yaw_deg_per_mm * sigma, **worst})
    # a curve, not a check: no target and no 'pass' (bench friction has the targets)
    return {'suite': 'friction_noise', 'scenario': sc.name, 'seeds': int(seeds),
            'pushes': 8, 'grid_points': int(len(pts)), 'levels': rows}


# graded on the simulator's ground truth (reorient's closed-loop corrections on, its defaults)
