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
``bench grip``: what the jaw does to the object during the selector's first choices.

The quasi-static model fixes the two finger forces only up to an internal force along the
line between the contacts: any squeeze the jaw adds is in none of its force sets.  This suite
measures it.  For ``sweep random``'s scenes (:func:`~tecpush_ros.bench.sweep.random_trials`,
the true friction), the selector's first choice is pushed open loop as the sweep pushes it
(:func:`~tecpush_ros.bench.inprocess.tec_trial`) while the engine's contact forces are read
every few steps with both fingers touching (``jaw_forces`` of either world): each finger's
normal force, its friction force against ``mu_p`` times the normal (``use``: 1 is sliding),
and the squeeze along the jaw.  Beside them the geometry: the corner's interior angle between
the two edges and ``psi`` of each finger, the angle between its edge's inward normal and the
jaw's axis (a squeeze alone stays in finger ``i``'s cone only if ``psi_i <= atan(mu_p)``).
Every outcome is the simulator's truth by the paper's criteria.
"""

import math

import numpy as np
from tecpush_ros.bench.stats import put_rate
from tecpush_ros.core.scenario import scenario_from_dict

SHARP_DEG = 45.0       # corners sharper than this are reported apart (sweep random's failures)
EVERY = 8              # steps between two readings of the contact forces


def jaw_geometry(config, finger_radius):
    """
    Return the corner's interior angle and each finger's ``psi`` [deg] for a configuration.

    ``config`` has ``cp1``, ``n1``, ``cp2``, ``n2`` (object frame, inward normals); the jaw runs
    from finger 1's axis to finger 2's (each ``finger_radius`` out of its contact).

    Example: a 90 deg corner touched 5 cm from its vertex on both edges: the jaw is at 45 deg
    to both normals.

    >>> from types import SimpleNamespace as C
    >>> g = jaw_geometry(C(cp1=[0.05, 0.0], n1=[0.0, 1.0], cp2=[0.0, 0.05], n2=[1.0, 0.0]),
    ...                  0.01)
    >>> [round(v, 3) for v in (g['corner_deg'], g['psi1_deg'], g['psi2_deg'])]
    [90.0, 45.0, 45.0]
    """
    n1, n2 = np.asarray(config.n1, float), np.asarray(config.n2, float)
    f1 = np.asarray(config.cp1, float) - finger_radius * n1
    f2 = np.asarray(config.cp2, float) - finger_radius * n2
    u = (f2 - f1) / np.linalg.norm(f2 - f1)

    def deg(c):
        return math.degrees(math.acos(float(np.clip(c, -1.0, 1.0))))
    return {'corner_deg': deg(-n1 @ n2), 'psi1_deg': deg(n1 @ u), 'psi2_deg': deg(-n2 @ u)}


def grip_trial(trial, engine='pybullet'):
    """
    Push one sweep trial and read the jaw's forces through it; the row of ``bench grip``.

    :returns: dict ``id``, ``success`` (truth), ``yaw_error_deg``, ``slip_mm``, ``mu_p``,
        ``cone_deg`` (``atan(mu_p)``), ``margin`` (the selector's), the
        :func:`jaw_geometry`, ``readings``, and over the readings after the first tenth (the
        close): ``normal_n_median`` ``(2,)`` [N], ``squeeze_n_median`` and
        ``squeeze_n_max`` [N], ``use_median`` ``(2,)`` (friction over ``mu_p`` normal);
        ``normal_error_deg_max`` (pybullet: the largest angle of a finger contact's normal
        from the true one, :meth:`~tecpush_ros.sim.world.SimWorld.finger_normal_errors`; else
        ``None``).
    """
    from tecpush_ros.bench.inprocess import tec_trial
    from tecpush_ros.bench.sweep import trial_config
    from tecpush_ros.sim.engines import make_world
    sc = scenario_from_dict(trial['scenario'])
    world = make_world(sc, engine)
    readings = []
    step = world.step

    normal_errors = []          # pybullet's: its contacts' normals against the true one

    def reading_step(n=1):
        for _ in range(int(n)):
            step()
            if world.steps % EVERY == 0 and all(world.fingers_in_contact()):
                j = world.jaw_forces()
                t = j.get('tangential')
                readings.append((*j['normals'], *(t if t is not None else (np.nan,) * 2),
                                 j['squeeze']))
                if hasattr(world, 'finger_normal_errors'):
                    normal_errors.extend(e for e in world.finger_normal_errors()
                                         if np.isfinite(e))
    world.step = reading_step
    config = trial_config(trial)
    try:
        r = tec_trial(world, config, trial['config']['stroke'], np.array(trial['centre']),
                      trial['angle'], trial['foot_speed'])
    finally:
        world.close()
    row = {'id': trial['id'], 'engine': engine, 'success': bool(r['success']),
           'yaw_error_deg': r['yaw_error_deg'], 'slip_mm': r['slip_mm'], 'mu_p': sc.mu_p,
           'cone_deg': math.degrees(math.atan(sc.mu_p)),
           'margin': trial['features'].get('margin'), 'readings': len(readings),
           'force_ratio': trial_force_ratio(trial),
           'normal_error_deg_max': float(max(normal_errors)) if normal_errors else None,
           **jaw_geometry(config, sc.gripper.finger_radius)}
    a = np.array(readings, float).reshape(-1, 5)[len(readings) // 10:]
    if len(a):
        with np.errstate(divide='ignore', invalid='ignore'):
            use = a[:, 2:4] / a[:, 0:2] / sc.mu_p
        row.update(normal_n_median=np.median(a[:, 0:2], axis=0).tolist(),
                   squeeze_n_median=float(np.median(a[:, 4])),
                   squeeze_n_max=float(np.max(a[:, 4])),
                   use_median=np.nanmedian(use, axis=0).tolist()
                   if np.isfinite(use).any() else None)
    return row


def summarise_grip(rows):
    """
    Return ``bench grip``'s figures from its rows, each rate with its count and interval.

    ``success_rate_sharp`` / ``success_rate_blunt`` (corners under / over
    :data:`SHARP_DEG`); ``squeeze_n_median_failed`` / ``_succeeded`` and
    ``normal_n_median_failed`` / ``_succeeded`` (medians over the trials of each outcome);
    ``squeeze_leaves_cone``: how many trials of each outcome had a ``psi`` over the cone;
    ``force_ratio_over_bound``: how many had a force ratio over the selector's bound
    (:data:`~tecpush_ros.core.tec.GRIP_FORCE_RATIO`; rows with ``force_ratio``).

    >>> rows = [{'success': False, 'corner_deg': 30.0, 'squeeze_n_median': 9.0,
    ...          'normal_n_median': [10.0, 8.0], 'psi1_deg': 31.0, 'psi2_deg': 3.0,
    ...          'cone_deg': 22.0, 'force_ratio': 70.0},
    ...         {'success': True, 'corner_deg': 90.0, 'squeeze_n_median': 0.5,
    ...          'normal_n_median': [1.0, 1.0], 'psi1_deg': 45.0, 'psi2_deg': 45.0,
    ...          'cone_deg': 22.0, 'force_ratio': 1.5}]
    >>> out = summarise_grip(rows)
    >>> out['success_rate_sharp'], out['squeeze_n_median_failed'], out['squeeze_leaves_cone']
    (0.0, 9.0, {'failed': 1, 'succeeded': 1})
    >>> out['force_ratio_over_bound']
    {'failed': 1, 'succeeded': 0}
    """
    out = {'trials': len(rows)}
    sharp = [r for r in rows if r['corner_deg'] < SHARP_DEG]
    blunt = [r for r in rows if r['corner_deg'] >= SHARP_DEG]
    put_rate(out, 'success_rate_sharp', sum(r['success'] for r in sharp), len(sharp))
    put_rate(out, 'success_rate_blunt', sum(r['success'] for r in blunt), len(blunt))
    for name, group in (('failed', [r for r in rows if not r['success']]),
                        ('succeeded', [r for r in rows if r['success']])):
        timed = [r for r in group if 'squeeze_n_median' in r]
        out[f'squeeze_n_median_{name}'] = (float(np.median([r['squeeze_n_median']
                                                            for r in timed]))
                                           if timed else None)
        out[f'normal_n_median_{name}'] = (float(np.median([max(r['normal_n_median'])
                                                           for r in timed]))
                                          if timed else None)
    out['squeeze_leaves_cone'] = {
        name: sum(1 for r in rows if r['success'] == ok
                  and max(r['psi1_deg'], r['psi2_deg']) > r['cone_deg'])
        for name, ok in (('failed', False), ('succeeded', True))}
    if all('force_ratio' in r for r in rows):
        from tecpush_ros.core.tec import GRIP_FORCE_RATIO
        out['force_ratio_over_bound'] = {
            name: sum(1 for r in rows if r['success'] == ok
                      and r['force_ratio'] > GRIP_FORCE_RATIO)
            for name, ok in (('failed', False), ('succeeded', True))}
    return out


def first_choices(trials, rule='exists'):
    """
    Return each scene's first choice under a verdict rule, of ``sweep random``'s ``trials``.

    ``exists`` (the paper's test): the scene's best achievable configuration; another name of
    :data:`~tecpush_ros.core.tec.VERDICT_RULES` (``grip``): that rule's own first choice, a
    trial of its scene.  Scenes without one are skipped.
    """
    firsts, seen = [], set()
    for t in trials:
        f = t['features']
        if rule == 'exists':
            hit = f.get('code') == 'achievable' and f.get('rank') == 0
        else:
            hit = rule in f.get('rule_top', ())
        if hit and t['group'] not in seen:
            seen.add(t['group'])
            firsts.append(t)
    return firsts


def bench_grip(scenes=50, seed=0, engine='pybullet', rule='exists'):
    """
    Measure the jaw's forces over ``scenes`` scenes' first choices of ``sweep random``.

    Each scene whose selector has an achievable configuration under ``rule`` gives its first
    choice (:func:`first_choices`; :func:`grip_trial` on ``engine``); the rows sharpest corner
    first, and :func:`summarise_grip`'s figures.  ``engine`` ``both``: each engine's under
    ``engines``, and :func:`pair_grip`'s of the same choices in each.
    """
    from tecpush_ros.bench.sweep import random_trials
    from tecpush_ros.sim.engines import engines_of
    if len(engines_of(engine)) > 1:
        runs = {e: bench_grip(scenes, seed, e, rule) for e in engines_of(engine)}
        return {'suite': 'grip', 'seed': seed, 'engine': engine, 'rule': rule,
                **pair_grip({e: r['rows'] for e, r in runs.items()}), 'engines': runs}
    trials, _ = random_trials(n=8 * scenes, seed=seed)
    rows = [grip_trial(t, engine) for t in first_choices(trials, rule)[:int(scenes)]]
    rows.sort(key=lambda r: r['corner_deg'])
    return {'suite': 'grip', 'seed': seed, 'engine': engine, 'rule': rule,
            **summarise_grip(rows), 'rows': rows}


CLEAR_MARGIN = 0.2          # a margin no small error of the model's would cross
FEW_MM = (2.0, 5.0)         # slip [mm] still a success, yet far from the 0.2 mm of a sound grip


def pair_grip(rows_by_engine, clear_margin=CLEAR_MARGIN, few_mm=FEW_MM):
    """
    Set the same first choices side by side in each engine: who reproduces whose failures.

    ``rows_by_engine``: each engine's :func:`grip_trial` rows of the same choices (the first
    engine the reference).  ``reproduced``: of the choices that failed in the reference, a rate
    of those that failed in every other engine too; ``reference_failures``: each of them, and
    ``clear_margin_slips``: each choice of margin ``clear_margin`` or more that succeeded in the
    reference with its fingers sliding ``few_mm`` [mm] along the edges, both with every
    engine's outcome, slip, the larger finger's median normal force [N] and the median squeeze
    [N].

    >>> a = {'id': 'a', 'margin': 0.3, 'success': False, 'yaw_error_deg': 9.0, 'slip_mm': 6.0,
    ...      'normal_n_median': [4.0, 1.0], 'squeeze_n_median': 3.0}
    >>> b = dict(a, id='b', success=True, yaw_error_deg=0.2, slip_mm=3.1)
    >>> out = pair_grip({'pybullet': [a, b],
    ...                  'drake': [dict(a, slip_mm=7.0), dict(b, slip_mm=0.3)]})
    >>> out['reproduced'], out['reproduced_n'], [r['id'] for r in out['clear_margin_slips']]
    (1.0, 1, ['b'])
    >>> out['clear_margin_slips'][0]['drake']
    {'success': True, 'yaw_error_deg': 0.2, 'slip_mm': 0.3, 'normal_n': 4.0, 'squeeze_n': 3.0}
    """
    names = list(rows_by_engine)
    by_id = {e: {r['id']: r for r in rows} for e, rows in rows_by_engine.items()}
    ref = rows_by_engine[names[0]]

    def figures(r):
        normal = r.get('normal_n_median')
        return {'success': r['success'], 'yaw_error_deg': r['yaw_error_deg'],
                'slip_mm': r['slip_mm'], 'normal_n': max(normal) if normal else None,
                'squeeze_n': r.get('squeeze_n_median')}

    def side_by_side(r):
        return {'id': r['id'], 'margin': r['margin'],
                **{e: figures(by_id[e][r['id']]) for e in names if r['id'] in by_id[e]}}
    failed = [r for r in ref if not r['success']]
    slips = [r for r in ref if r['success'] and (r.get('margin') or 0.0) >= clear_margin
             and r['slip_mm'] is not None and few_mm[0] <= r['slip_mm'] < few_mm[1]]
    out = {}
    put_rate(out, 'reproduced', sum(all(not by_id[e][r['id']]['success'] for e in names[1:]
                                        if r['id'] in by_id[e]) for r in failed), len(failed))
    out['reference_failures'] = [side_by_side(r) for r in failed]
    out['clear_margin_slips'] = [side_by_side(r) for r in slips]
    return out


def trial_force_ratio(trial):
    """
    Return the :func:`~tecpush_ros.core.tec.force_ratio` of a sweep trial's configuration.

    Under the scene's true friction and the trial's goal twist, with the cones the verdict
    uses (a force-closure pair's narrowed to just below closure, as
    :func:`~tecpush_ros.core.tec.evaluate_candidates` does); ``inf`` when no sticking force
    set exists.
    """
    from tecpush_ros.core.mechanics import ground_resultant, twist_about
    from tecpush_ros.core.tec import closure_angle, force_ratio
    sc = scenario_from_dict(trial['scenario'])
    twist = twist_about(np.asarray(trial['centre'], float), math.copysign(1.0, trial['angle']))
    wrench = ground_resultant(sc.feet, sc.support_weights, twist).required_wrench
    c = trial['config']
    mu = sc.mu_p
    alpha = float(closure_angle(np.asarray(c['cp1']), np.asarray(c['n1']), np.asarray(c['cp2']),
                                np.asarray(c['n2'])))
    if alpha < math.atan(mu):
        mu = math.tan(alpha) * (1.0 - 1e-9)
    return float(force_ratio(c['cp1'], c['n1'], c['cp2'], c['n2'], wrench, mu,
                             sc.polygon.centroid, sc.polygon.circumradius)[0])


def grip_rule_check(trials, results, threshold=None):
    """
    Tell what the force-ratio bound does to a sweep's pairs the paper's test calls achievable.

    Of ``trials`` (a sweep's, with ``results`` by id, each judged on the simulator's truth),
    those with the paper's verdict ``achievable``: how many the bound (``threshold``, default
    :data:`~tecpush_ros.core.tec.GRIP_FORCE_RATIO`) rejects among the successes (``lost``:
    what it costs) and among the failures (``caught``), each with its count and interval,
    and the rejected trials' ids, ratios and outcomes.
    """
    from tecpush_ros.core.tec import GRIP_FORCE_RATIO
    threshold = GRIP_FORCE_RATIO if threshold is None else float(threshold)
    rows = []
    for t in trials:
        r = results.get(t['id'])
        if r is None or t['features'].get('code') != 'achievable':
            continue
        rows.append((t['id'], trial_force_ratio(t), bool(r['success'])))
    ok = [x for x in rows if x[2]]
    bad = [x for x in rows if not x[2]]
    out = {'threshold': threshold, 'achievable': len(rows)}
    put_rate(out, 'lost', sum(x[1] > threshold for x in ok), len(ok))
    put_rate(out, 'caught', sum(x[1] > threshold for x in bad), len(bad))
    out['rejected'] = [{'id': i, 'force_ratio': round(q, 2), 'success': s}
                       for i, q, s in sorted(rows, key=lambda x: -x[1]) if q > threshold]
    return out
