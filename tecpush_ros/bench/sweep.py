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
``sweep fig6|fig7|random``: the paper's two experiments, and a random family, in simulation.

Every trial is one TEC push in a fresh :class:`~tecpush_ros.sim.world.SimWorld` (the
simulator's own Coulomb friction at the feet), run by
:func:`~tecpush_ros.bench.inprocess.tec_trial` and judged by the paper's criteria (final
orientation error under 5 deg, finger slip under 5 mm, both measured by the simulator).
The trials are drawn up front from the seed (:func:`fig6_trials`, :func:`fig7_trials`,
:func:`random_trials`), each a JSON-ready dict with the scenario, the configuration and its
features (the selector's verdict and margin,
whether the normals span the required force, the distance of ``l_n1 ∩ l_n2`` from ``l_g``),
so a result depends on its trial only, not on the number of workers nor on where it ran.

- ``fig6`` (paper IV-B): the corner-feet box of the default scenario, its rotation centre,
  contact points every ``resolution`` on every pair of adjacent edges, 60 deg each.
- ``fig7`` (paper IV-C): three feet layouts, each estimated by the paper's routine (eight
  tracked single-contact pushes of 5 cm, the QP); two turning radii; the 0.38 and 0.70
  pushers.  The configurations are chosen and judged by the *estimated* friction and run
  on the true one.
- ``random``: random convex objects (3-8 sides, aspect up to 5:1), three to six feet, offset
  CoMs, mu_g 0.15-0.6, mu_p 0.2-0.8, rotation centres from inside the footprint to 1 m away,
  both directions, 15-120 deg.

Runs in this process (``--workers 1``), in parallel processes (``--workers N``, default the
machine's cores) or on a Ray cluster (``--ray ADDRESS``; ``ray`` is imported only then).
Results go, one JSON line a trial, to ``OUT/trials.jsonl`` as they arrive; a sweep started
again with the same ``OUT`` and the same trials runs only those not recorded yet (the
record does not know the code that produced it: after changing the simulator, start a new
``OUT``).  Unless ``--no-bags``, each trial is also a rosbag2 directory (``OUT/bags/ID``)
that ``trial_report`` reads.  Prints, and writes with ``--json``, the summary
(:func:`summarise`); figures go to ``OUT/EXPERIMENT.png`` (and ``OUT/verdict_roc.png``).

One module: the three families, their trials, the summary and the figures share one trial
record (the JSON-ready dict), and ``--resume`` compares records field by field.
"""

import argparse
import copy
import hashlib
import json
import math
import os
import sys
import time

import numpy as np
from tecpush_ros.bench.records import append_jsonl, read_jsonl
from tecpush_ros.core.scenario import load_scenario, PUSHER_PRESETS, scenario_from_dict
from tecpush_ros.core.tec import (ACHIEVABLE, evaluate_candidates, FINGERS_COLLIDE, NO_SPAN,
                                  REASONS, STROKE_EXCEEDED, VERDICT_RULES)
from tecpush_ros.sim.engines import ENGINE_HELP

TOL_YAW_DEG = 5.0
TOL_SLIP_MM = 5.0
FOOT_SPEED = 0.02          # [m/s] of the support farthest from the rotation centre
WORKSPACE = {'x': [-3.0, 4.0], 'y': [-3.5, 3.5], 'z': [0.002, 0.5]}   # sim only: no arm
FIG7_LAYOUTS = {           # four feet [m] (object frame); the lead blocks are the default's
    'corners': [[0.07, 0.05], [-0.07, 0.05], [-0.07, -0.05], [0.07, -0.05]],
    'inset': [[0.07, 0.05], [-0.03, 0.05], [-0.03, -0.05], [0.07, -0.05]],
    'central': [[0.03, 0.025], [-0.03, 0.025], [-0.03, -0.025], [0.03, -0.025]],
}
FIG7_CENTRES = {'large': [0.0, -0.25], 'small': [0.0, -0.12]}   # object frame [m]


# --- trials -------------------------------------------------------------------------------

def _feature_rows(cands, by_rule=None):
    """Per candidate: the features the summary and the verdict rules use (JSON-ready)."""
    ranked = cands.ranked()
    rank = np.full(len(cands), -1)
    rank[ranked] = np.arange(len(ranked))
    length = float(cands.info['length'])
    tops = {}
    for k, c in (by_rule or {}).items():
        best = c.ranked()
        if len(best):
            tops.setdefault(int(best[0]), []).append(k)
    rows = []
    for i in range(len(cands)):
        rows.append({
            'edges': [int(e) for e in cands.edges[i]],
            'intersection': [float(v) for v in cands.intersection[i]],
            'concurrency_distance': float(cands.concurrency_distance[i]),
            'margin': float(cands.margin[i]), 'code': REASONS[int(cands.code[i])],
            'force_ratio': (float(cands.force_ratio[i]) if np.isfinite(cands.force_ratio[i])
                            else None),          # None: no sticking force set (or mu_p = 0)
            'spans': bool(cands.code[i] != NO_SPAN), 'rank': int(rank[i]),
            'length': length, 'mu_p': float(cands.mu_p),
            'rule_codes': {k: REASONS[int(c.code[i])] for k, c in (by_rule or {}).items()},
            'rule_top': tops.get(i, [])})
    return rows


def executable(cands):
    """Return the indices ``(k,)`` of the candidates the gripper can make (its stroke)."""
    return np.flatnonzero((cands.code != STROKE_EXCEEDED) & (cands.code != FINGERS_COLLIDE))


def _candidates(sc, supports, weights, centre, angle, mu_p, resolution):
    from tecpush_ros.core.mechanics import twist_about
    twist = twist_about(np.asarray(centre, float), math.copysign(1.0, angle))
    by_rule = {k: evaluate_candidates(sc.polygon, supports, weights, twist, mu_p, sc.gripper,
                                      resolution=resolution, verdict=v)
               for k, v in VERDICT_RULES.items()}
    return by_rule['exists'], by_rule


def make_trial(tid, group, raw, centre, angle, cands, i, features, foot_speed, **extra):
    """Return the trial dict of candidate ``i`` of ``cands`` (its id, scene, goal, config)."""
    config = {'cp1': cands.cp1[i].tolist(), 'n1': cands.n1[i].tolist(),
              'cp2': cands.cp2[i].tolist(), 'n2': cands.n2[i].tolist(),
              'stroke': float(cands.stroke[i])}
    t = {'id': tid, 'group': group, 'scenario': raw, 'centre': [float(v) for v in centre],
         'angle': float(angle), 'foot_speed': float(foot_speed), 'config': config,
         'features': features[i], **extra}
    t['hash'] = trial_hash(t)
    return t


def trial_config(trial):
    """Return the :class:`~tecpush_ros.core.tec.TecConfig` of a trial dict."""
    from tecpush_ros.core.tec import TecConfig
    c = trial['config']
    return TecConfig(*(np.array(c[k]) for k in ('cp1', 'cp2', 'n1', 'n2')))


def trial_hash(trial):
    """Return a digest of everything that decides ``trial``'s outcome (for resuming)."""
    keep = {k: trial[k] for k in ('scenario', 'centre', 'angle', 'foot_speed', 'config')}
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]


def sim_raw(raw):
    """Return a copy of the scenario dict ``raw`` with the sweeps' wide workspace."""
    raw = copy.deepcopy(raw)
    raw['workspace'] = copy.deepcopy(WORKSPACE)
    return raw


def fig6_trials(resolution=0.02, angle_deg=60.0, foot_speed=FOOT_SPEED, per_pair=None, seed=0):
    """
    Return the trials of the paper's first experiment (IV-B, Fig. 6) and its scene.

    The default scenario (four corner feet, CoM at the centroid) and its rotation centre;
    contact points every ``resolution`` [m] on every pair of adjacent edges, every pair the
    gripper can make (stroke within its limits), spanning or not; ``per_pair`` (optional) keeps
    that many of each edge pair, drawn with ``seed``.  The verdict is the selector's, with
    the scenario's true friction.
    """
    sc = load_scenario('default')
    raw = sim_raw(sc.raw)
    angle = math.radians(angle_deg)
    cands, by_rule = _candidates(sc, sc.feet, sc.support_weights, sc.goal_centre, angle,
                                 sc.mu_p, resolution)
    features = _feature_rows(cands, by_rule)
    rng = np.random.default_rng(seed)
    trials = []
    idx = executable(cands)
    for pair in sorted({tuple(e) for e in cands.edges[idx].tolist()}):
        mine = [int(i) for i in idx if tuple(cands.edges[i]) == pair]
        if per_pair is not None and len(mine) > per_pair:
            mine = sorted(int(i) for i in rng.choice(mine, per_pair, replace=False))
        for i in mine:
            trials.append(make_trial(f'fig6/e{pair[0]}{pair[1]}/{i:04d}',
                                     f'e{pair[0]}{pair[1]}', raw, sc.goal_centre, angle, cands,
                                     i, features, foot_speed))
    return trials, _scene(sc, cands, sc.feet, sc.support_weights, sc.goal_centre, angle)


def _scene(sc, cands, supports, weights, centre, angle, **extra):
    """Return the figure's data of a scene: what the paper's caption lists (object frame)."""
    res = cands.info['resultant']
    line = cands.info['l_g']
    required = -np.asarray(res.force, float)
    return {'polygon': sc.polygon.vertices.tolist(), 'feet': sc.feet.tolist(),
            'com': sc.com.tolist(), 'centre': [float(v) for v in centre],
            'angle': float(angle), 'supports': np.asarray(supports).tolist(),
            'weights': np.asarray(weights, float).tolist(),
            'required_force': required.tolist(),
            'l_g': None if line is None else {'point': line.point.tolist(),
                                              'direction': line.direction.tolist()},
            'mu_p': float(cands.mu_p), 'achievable': int(cands.achievable.sum()), **extra}


def fig7_layout_scenario(layout):
    """Return the default scenario's raw dict with the feet of ``FIG7_LAYOUTS[layout]``."""
    raw = copy.deepcopy(load_scenario('default').raw)
    raw['object']['feet']['positions'] = copy.deepcopy(FIG7_LAYOUTS[layout])
    raw['name'] = f'fig7_{layout}'
    return raw


def estimate_layout(layout, track=True, push_speed=0.01):
    """
    Run the paper's estimation routine on ``layout`` in the simulator; a JSON-ready dict.

    ``points`` and ``weights`` (summing to 1) of the QP's fit on the 15 x 15 grid, its
    ``com``, the ``lost`` frames and ``wall_s``
    (:func:`~tecpush_ros.bench.inprocess.friction_routine`).
    """
    from tecpush_ros.bench.inprocess import friction_routine
    sc = scenario_from_dict(fig7_layout_scenario(layout))
    r = friction_routine(sc, track=track, push_speed=push_speed, methods=('qp',))
    est = r['estimates']['qp']
    return {'points': est.points.tolist(), 'weights': est.weights.tolist(),
            'com': est.com.tolist(), 'lost': int(r['lost']), 'wall_s': r['wall_s'],
            'track': bool(track)}


def fig7_trials(estimates, resolution=0.02, per_cell=8, angle_deg=60.0, foot_speed=FOOT_SPEED,
                seed=0, layouts=None, radii=None, pushers=('kraft_paper', 'rubber')):
    """
    Return the trials of the paper's second experiment (IV-C, Fig. 7) and its scenes.

    For every layout (``estimates[layout]``: :func:`estimate_layout`), turning radius and
    pusher: the candidates from the *estimated* supports (the paper samples only edges whose
    normals can span the required force), ``per_cell`` of those the gripper can make drawn
    with ``seed``, half from the ones the estimate calls achievable where there are enough.
    Each trial's features also hold the verdict with the true friction (``true_code``).
    """
    rng = np.random.default_rng(seed)
    angle = math.radians(angle_deg)
    trials, scenes = [], {}
    for layout in layouts or FIG7_LAYOUTS:
        est = estimates[layout]
        pts, w = np.asarray(est['points']), np.asarray(est['weights'])
        for radius in radii or FIG7_CENTRES:
            centre = FIG7_CENTRES[radius]
            for pusher in pushers:
                raw = fig7_layout_scenario(layout)
                raw['mu_p'] = pusher
                sc = scenario_from_dict(raw)
                cands, by_rule = _candidates(sc, pts, w, centre, angle, sc.mu_p, resolution)
                truth, _ = _candidates(sc, sc.feet, sc.support_weights, centre, angle,
                                       sc.mu_p, resolution)
                features = _feature_rows(cands, by_rule)
                for i, f in enumerate(features):
                    f['true_code'] = REASONS[int(truth.code[i])]
                cell = f'{layout}/{radius}/{pusher}'
                idx = [int(i) for i in executable(cands) if cands.code[i] != NO_SPAN]
                ach = [i for i in idx if cands.code[i] == ACHIEVABLE]
                rest = [i for i in idx if cands.code[i] != ACHIEVABLE]
                k_ach = min(len(ach), max(per_cell // 2, per_cell - len(rest)))
                pick = list(rng.choice(ach, k_ach, replace=False)) if k_ach else []
                k_rest = min(len(rest), per_cell - k_ach)
                pick += list(rng.choice(rest, k_rest, replace=False)) if k_rest else []
                for i in sorted(int(i) for i in pick):
                    trials.append(make_trial(f'fig7/{cell}/{i:04d}', cell, sim_raw(raw),
                                             centre, angle, cands, i, features, foot_speed))
                true_res = truth.info['resultant']
                scenes[cell] = _scene(sc, cands, pts, w, centre, angle,
                                      true_required_force=(-np.asarray(true_res.force))
                                      .tolist(), true_achievable=int(truth.achievable.sum()),
                                      estimated_com=est['com'])
    return trials, scenes


def random_object(rng):
    """
    Return a random scenario dict: a convex object, its feet and CoM, friction, a goal.

    3-8 sides on an ellipse of aspect up to 5:1 (8-18 cm long, every edge at least 2 cm),
    three to six feet inside it, one or two 0.2 kg lead blocks (an offset CoM, inside the
    feet's hull), mu_g 0.15-0.6, mu_p 0.2-0.8; the rotation centre inside the footprint (a
    fifth of the draws) or 0.1-1 m from the centroid, either direction, 15-120 deg.
    """
    from tecpush_ros.core.geometry import Polygon
    base = load_scenario('default').raw
    while True:
        sides = int(rng.integers(3, 9))
        a = float(rng.uniform(0.04, 0.09))
        b = a / float(rng.uniform(1.0, 5.0))
        th = np.sort(rng.uniform(0.0, 2.0 * np.pi, sides))
        verts = np.c_[a * np.cos(th), b * np.sin(th)] @ _rot(float(rng.uniform(0, np.pi))).T
        try:
            poly = Polygon(verts)
        except ValueError:
            continue
        if poly.edge_lengths.min() < 0.02 or not poly.contains(np.zeros((1, 2)))[0]:
            continue
        verts = verts - poly.centroid
        poly = Polygon(verts)
        n_feet = int(rng.integers(3, 7))
        feet = []
        for _ in range(200):
            q = rng.uniform(-a, a, 2)
            if poly.contains(q[None] / 0.75)[0] and all(
                    np.hypot(*(q - f)) > 0.012 for f in feet):
                feet.append(q)
            if len(feet) == n_feet:
                break
        if len(feet) < 3:
            continue
        raw = copy.deepcopy(base)
        raw['name'] = 'random'
        obj = raw['object']
        obj['polygon'] = np.round(verts, 5).tolist()
        obj['feet']['positions'] = np.round(feet, 5).tolist()
        obj['feet']['radius'] = 0.004
        cells = [[int(r), int(c)] for r in range(3) for c in range(4)]
        pick = rng.choice(len(cells), size=int(rng.integers(1, 3)), replace=False)
        obj['lead_blocks']['cells'] = [cells[i] for i in pick]
        raw['mu_g'] = round(float(rng.uniform(0.15, 0.6)), 3)
        raw['mu_p'] = round(float(rng.uniform(0.2, 0.8)), 3)
        if rng.uniform() < 0.2:
            c = rng.uniform(-a, a, 2)
            if not poly.contains(c[None])[0]:
                continue
        else:
            d, phi = float(rng.uniform(0.1, 1.0)), float(rng.uniform(0, 2 * np.pi))
            c = d * np.array([np.cos(phi), np.sin(phi)])
        sign = float(rng.choice([-1.0, 1.0]))
        raw['goal'] = {'rotation_centre': np.round(c, 4).tolist(),
                       'angle': sign * math.radians(float(rng.uniform(15.0, 120.0)))}
        try:
            sc = scenario_from_dict(raw)
        except ValueError:      # a lead block outside, or a foot lifted by the CoM
            continue
        if not (poly.contains(sc.lead_positions).all() and _inside_hull(sc.com, sc.feet)):
            continue
        return raw


def _rot(t):
    return np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])


def _inside_hull(q, points, margin=0.003):
    import cv2
    hull = cv2.convexHull(np.asarray(points, np.float32))
    return cv2.pointPolygonTest(hull, (float(q[0]), float(q[1])), True) > margin


def random_trials(n=200, seed=0, resolution=0.01, per_scene=4, foot_speed=FOOT_SPEED):
    """
    Return ``n`` trials on :func:`random_object` scenes (``seed``), ``per_scene`` a scene.

    Of each scene: the selector's best configuration (when it has one), then one drawn from
    each verdict class the gripper can make (not sticking, achievable, normals not spanning)
    in turn, until ``per_scene``, then the first choice of each verdict rule
    (:data:`~tecpush_ros.core.tec.VERDICT_RULES`, its own ranking) not among them.  Verdicts
    with the true friction.
    """
    rng = np.random.default_rng(seed)
    trials, scenes, k = [], {}, 0
    while len(trials) < n:
        raw = random_object(rng)
        sc = scenario_from_dict(raw)
        cands, by_rule = _candidates(sc, sc.feet, sc.support_weights, sc.goal_centre,
                                     sc.goal_angle, sc.mu_p, resolution)
        features = _feature_rows(cands, by_rule)
        idx = executable(cands)
        ranked = cands.ranked()
        pick = [int(ranked[0])] if len(ranked) else []
        pools = [[int(i) for i in idx if cands.code[i] not in (ACHIEVABLE, NO_SPAN)],
                 [int(i) for i in idx if cands.code[i] == ACHIEVABLE],
                 [int(i) for i in idx if cands.code[i] == NO_SPAN]]
        while len(pick) < per_scene and any(pools):
            for pool in pools:
                pool[:] = [i for i in pool if i not in pick]
                if pool and len(pick) < per_scene:
                    pick.append(int(pool[int(rng.integers(len(pool)))]))
        pick += [i for i, f in enumerate(features) if f['rule_top'] and i not in pick]
        group = f's{k:03d}'
        for i in pick[:n - len(trials)]:
            trials.append(make_trial(f'random/{group}/{i:04d}', group, sim_raw(raw),
                                     sc.goal_centre, sc.goal_angle, cands, i, features,
                                     foot_speed))
        scenes[group] = {'sides': sc.polygon.n, 'feet': len(sc.feet), 'mu_g': sc.mu_g,
                         'mu_p': sc.mu_p, 'centre_distance': float(np.hypot(*(
                             sc.goal_centre - sc.polygon.centroid))),
                         'angle_deg': math.degrees(sc.goal_angle),
                         'achievable': int(cands.achievable.sum()), 'candidates': len(cands)}
        k += 1
    return trials, scenes


# --- running ------------------------------------------------------------------------------

def run_trial(trial, bag_dir=None, engine='pybullet'):
    """
    Run one trial (a dict of the ``*_trials`` functions) in a fresh simulator; its result.

    ``engine``: the judge, ``pybullet`` or ``mujoco`` (:func:`~tecpush_ros.sim.engines.
    make_world`); the same trial, the same :func:`~tecpush_ros.bench.inprocess.tec_trial`.

    :returns: dict ``id``, ``hash``, ``success``, ``yaw_error_deg``, ``slip_mm``, ``reason``,
        ``error`` (the summed error ``|yaw error| / 5 deg + slip / 5 mm``: under 1 on both
        for a success), ``wall_s``, ``bag`` (its path, with ``bag_dir``), ``engine``; the step's
        cost: ``sim_s``, ``cpu_s`` (this process's CPU time for the trial, the world's build
        included) and, in pybullet, ``friction_tries_mean`` / ``friction_tries_max`` (the
        coupled Coulomb step's tries, :meth:`~tecpush_ros.sim.world.SimWorld.
        friction_iteration_stats`).
    """
    from tecpush_ros.bench.inprocess import tec_trial
    from tecpush_ros.sim.engines import make_world
    t0, c0 = time.perf_counter(), time.process_time()
    world = make_world(scenario_from_dict(trial['scenario']), engine)
    record = [] if bag_dir else None
    try:
        pose0 = world.object_pose()
        r = tec_trial(world, trial_config(trial), trial['config']['stroke'],
                      np.array(trial['centre']), trial['angle'], trial['foot_speed'],
                      record=record)
        cost = {'sim_s': float(world.time), 'cpu_s': time.process_time() - c0}
        if hasattr(world, 'friction_iteration_stats'):
            tries = world.friction_iteration_stats()
            cost.update(friction_tries_mean=tries['mean'], friction_tries_max=tries['max'])
    finally:
        world.close()
    out = {'id': trial['id'], 'hash': trial['hash'], 'success': bool(r['success']),
           'yaw_error_deg': r['yaw_error_deg'], 'slip_mm': r['slip_mm'], 'reason': r['reason'],
           'error': None if r['yaw_error_deg'] is None else
           abs(r['yaw_error_deg']) / TOL_YAW_DEG + r['slip_mm'] / TOL_SLIP_MM,
           'wall_s': time.perf_counter() - t0, 'bag': None, 'engine': engine, **cost}
    if bag_dir:
        out['bag'] = write_trial_bag(os.path.join(bag_dir, trial['id'].replace('/', '_')),
                                     trial, out, pose0, record)
    return out


def write_trial_bag(path, trial, result, pose0, record):
    """
    Write one trial as a rosbag2 directory that ``trial_report`` reads; return its path.

    ``sim/object_pose`` and ``pusher/command`` (PoseStamped, sim-time stamps, the bag's times
    too), ``gripper/command`` (Float64), ``tec/selected`` (the two contacts, object frame)
    and ``reorient/result`` (the result with the trial's goal and start pose).  A bag of an
    earlier run at ``path`` is replaced.
    """
    import shutil

    from std_msgs.msg import Float64
    from tecpush_ros.ros.conversions import (pose2d_to_pose, pose_stamped, result_status,
                                             seconds_to_stamp, tcp_to_pose, tec_to_pose_array)
    from tecpush_ros.ros.recording import BagRecorder
    if os.path.exists(path):
        shutil.rmtree(path)
    bag = BagRecorder(path)
    bag.write('/tec/selected', tec_to_pose_array(trial_config(trial), 'object', None),
              latched=True)
    for t, pose, tcp, stroke in record:
        ns, stamp = int(round(t * 1e9)), seconds_to_stamp(t)
        for topic, msg in (('/sim/object_pose', pose_stamped(pose2d_to_pose(*pose), 'table',
                                                             stamp)),
                           ('/pusher/command', pose_stamped(tcp_to_pose(*tcp), 'table', stamp)),
                           ('/gripper/command', Float64(data=float(stroke)))):
            bag.write(topic, msg, stamp_ns=ns)
    res = {'success': result['success'], 'reason': result['reason'],
           'yaw_error_deg': result['yaw_error_deg'], 'slip_mm': result['slip_mm'],
           'margin': trial['features']['margin'], 'verdict': trial['features']['code'],
           'goal': {'rotation_centre': trial['centre'], 'angle': trial['angle']},
           'start_pose': [float(v) for v in pose0], 'trial': trial['id']}
    bag.write('/reorient/result', result_status(res, 'sweep'), latched=True,
              stamp_ns=int(round(record[-1][0] * 1e9)) if record else None)
    bag.close('completed')
    if bag.error:
        raise OSError(f'{path}: {bag.error}')
    return str(path)


def load_results(path):
    """Return ``{id: result}`` of a ``trials.jsonl`` (a torn last line is skipped)."""
    return {r['id']: r for r in read_jsonl(path)}


def run_trials(trials, workers=None, ray_address=None, out=None, bags=False, progress=True,
               label='sweep', engine='pybullet'):
    """
    Run ``trials`` (resuming from ``out/trials.jsonl``); return their results in order.

    ``engine`` judges them (:func:`run_trial`); a result recorded by another engine is not
    taken.

    ``workers``: processes (default ``os.cpu_count()``; 1 runs here); ``ray_address``: run
    on Ray instead (``local`` starts one here with ``workers`` CPUs, ``auto`` the one the
    environment names, else its address).  A result recorded for the same trial (``id`` and
    ``hash``) is not run again.  The progress bar (``tqdm``, on stderr) shows trials done,
    successes and the ETA.
    """
    from tqdm import tqdm
    workers = int(workers or os.cpu_count() or 1)
    path = os.path.join(out, 'trials.jsonl') if out else None
    bag_dir = os.path.join(out, 'bags') if out and bags else None
    if out:
        os.makedirs(out, exist_ok=True)
    done = load_results(path) if path else {}
    want = {t['id']: t['hash'] for t in trials}
    done = {k: r for k, r in done.items()
            if want.get(k) == r.get('hash') and r.get('engine', 'pybullet') == engine}
    todo = [t for t in trials if t['id'] not in done]
    bar = tqdm(total=len(trials), initial=len(done), desc=label, unit='trial',
               disable=not progress, file=sys.stderr, dynamic_ncols=True)
    wins = [sum(r['success'] for r in done.values())]

    def take(r):
        done[r['id']] = r
        wins[0] += bool(r['success'])
        if path:
            append_jsonl(path, r)
        bar.set_postfix(success=f'{wins[0]}/{len(done)}')
        bar.update(1)

    try:
        if not todo:
            pass
        elif ray_address:
            _run_ray(todo, workers, ray_address, bag_dir, take, engine)
        elif workers == 1:
            for t in todo:
                take(run_trial(t, bag_dir, engine))
        else:
            import concurrent.futures as cf
            import multiprocessing as mp
            with cf.ProcessPoolExecutor(min(workers, len(todo)),
                                        mp_context=mp.get_context('spawn')) as pool:
                futures = [pool.submit(run_trial, t, bag_dir, engine) for t in todo]
                for f in cf.as_completed(futures):
                    take(f.result())
    finally:
        bar.close()
    return [done[t['id']] for t in trials]


def _run_ray(todo, workers, address, bag_dir, take, engine):
    try:
        import ray
    except ImportError:
        raise SystemExit('sweep --ray needs ray: pip install ray '
                         '(or pip install tecpush_ros[ray])') from None
    started = not ray.is_initialized()
    if started:
        try:
            if address == 'local':
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address=address, log_to_driver=False)
        except Exception as e:   # noqa: B902 - ray raises several kinds when it cannot connect
            raise SystemExit(f'sweep --ray {address}: no Ray cluster there: '
                             f'{type(e).__name__}: {e}') from None
    try:
        remote = ray.remote(num_cpus=1)(run_trial)
        pending = [remote.remote(t, bag_dir, engine) for t in todo]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            take(ray.get(ready[0]))
    finally:
        if started:
            ray.shutdown()


# --- summary ------------------------------------------------------------------------------

def verdict_rules(f):
    """
    Return ``{rule: predicted success}`` of one configuration's features ``f``.

    The rules are :data:`~tecpush_ros.core.tec.VERDICT_RULES`, each evaluated by the
    selector's own code (:func:`~tecpush_ros.core.tec.evaluate_candidates` with that
    :class:`~tecpush_ros.core.tec.Verdict`) when the trials were drawn: ``exists`` is the
    selector's default test (a sticking force set exists); ``margin>=m`` also asks the
    sticking margin for ``m``; ``mu_p*s`` runs the test with the pusher friction scaled by a
    safety factor ``s``; ``dist<=kL`` bounds the distance of ``l_n1 ∩ l_n2`` from ``l_g`` by
    ``k`` times the object's circumradius ``L``; ``+`` combines two.
    """
    return {k: code == 'achievable' for k, code in f['rule_codes'].items()}


def _spearman(x, y):
    from scipy.stats import spearmanr
    if len(x) < 3 or len(set(x)) < 2 or len(set(y)) < 2:
        return None
    return float(spearmanr(x, y).statistic)


def put_rates(out, **rates):
    """
    Store each rate of ``rates`` (``name=iterable of bools``) in ``out`` with its count.

    Each as :func:`~tecpush_ros.bench.stats.put_rate` does: the fraction, ``_k``, ``_n`` and
    the Wilson interval ``_ci``; returns ``out``.
    """
    from tecpush_ros.bench.stats import put_rate
    for name, values in rates.items():
        values = [bool(v) for v in values]
        put_rate(out, name, sum(values), len(values))
    return out


def summarise(trials, results, verdict_key='code'):
    """
    Return the summary fields of a sweep (``trials`` and their ``results``, same order).

    ``prediction_agreement``: trials whose outcome is the verdict's (achievable: success);
    ``spanning_agreement``: trials where a success had spanning normals (1.0: every
    non-spanning pair failed, every success spanned); ``top10_success``: success of the
    trials ranked in the selector's ten best of their scene; ``error_distance_spearman``:
    rank correlation, over the spanning trials, of the summed error with the distance of
    ``l_n1 ∩ l_n2`` from ``l_g``; ``rules``: each of :func:`verdict_rules` with its
    ``agreement``, ``precision`` (success of those it calls achievable), ``recall``
    (successes it calls achievable), ``false_positive_rate`` (failures it calls achievable)
    and ``top_success`` (success of the rule's own first choice, in the scenes where that was
    run: ``top_trials``).
    """
    rows = [(t['features'], r) for t, r in zip(trials, results) if r['error'] is not None]
    n = len(results)
    out = {'trials': n, 'executed': len(rows),
           'refused': n - len(rows),
           'top10_trials': sum(0 <= f['rank'] < 10 for f, _ in rows)}
    put_rates(out, success_rate=(r['success'] for r in results),
              prediction_agreement=((f[verdict_key] == 'achievable') == r['success']
                                    for f, r in rows),
              spanning_agreement=(not (r['success'] and not f['spans']) for f, r in rows),
              top10_success=(r['success'] for f, r in rows if 0 <= f['rank'] < 10))
    span = [(f['concurrency_distance'], r['error']) for f, r in rows if f['spans']]
    out['error_distance_spearman'] = _spearman([d for d, _ in span], [e for _, e in span])
    rules = {}
    for name in verdict_rules(rows[0][0]) if rows else ():
        pred = [(verdict_rules(f)[name], r['success']) for f, r in rows]
        tops = [r['success'] for f, r in rows if name in f.get('rule_top', ())]
        rules[name] = put_rates({'predicted': sum(p for p, _ in pred),
                                 'top_trials': len(tops)},
                                agreement=(p == s for p, s in pred),
                                precision=(s for p, s in pred if p),
                                recall=(p for p, s in pred if s),
                                false_positive_rate=(p for p, s in pred if not s),
                                top_success=tops)
    out['rules'] = rules
    dist = [(f['concurrency_distance'], r['success']) for f, r in rows
            if f['spans'] and f['code'] == 'achievable']
    bins = (0.0, 0.005, 0.015, 0.03, 0.06, np.inf)
    out['success_by_distance'] = [
        {'from_mm': 1e3 * lo, 'to_mm': None if hi == np.inf else 1e3 * hi,
         'trials': sum(lo <= d < hi for d, _ in dist),
         **put_rates({}, success_rate=(s for d, s in dist if lo <= d < hi))}
        for lo, hi in zip(bins[:-1], bins[1:])]
    return out


FIG6_TARGETS = (('spanning_agreement', '>=', 1.0), ('prediction_agreement', '>=', 0.95),
                ('top10_success', '>=', 1.0), ('error_distance_spearman', '>=', 0.6))
FIG7_TARGETS = (('lg_angle_err_deg', '<=', 3.0), ('prediction_agreement', '>=', 0.9),
                ('more_achievable_with_rubber', '>=', 1.0))
RANDOM_TARGETS = (('prediction_agreement', '>=', 0.95), ('top10_success', '>=', 0.98))


def _targets(res, targets):
    from tecpush_ros.bench.stats import meets
    res['targets'] = {k: f'{op} {b}' for k, op, b in targets}
    res['pass'] = all(meets(res, k, op, b) for k, op, b in targets)
    return res


def fig7_summary(trials, results, scenes):
    """Fig. 7's summary: ``lg_angle_err_deg``, achievable counts per pusher, agreement."""
    out = summarise(trials, results)
    out['prediction_agreement_true_friction'] = summarise(trials, results, 'true_code')[
        'prediction_agreement']
    errs, counts, more = [], {}, []
    for cell, s in scenes.items():
        a = np.asarray(s['required_force'])
        b = np.asarray(s['true_required_force'])
        ang = abs(math.degrees(math.atan2(a[0] * b[1] - a[1] * b[0], a @ b)))
        s['lg_angle_err_deg'] = ang
        errs.append(ang)
        layout, radius, pusher = cell.split('/')
        counts.setdefault(f'{layout}/{radius}', {})[pusher] = s['achievable']
    for key, c in counts.items():
        more.append(c.get('rubber', 0) > c.get('kraft_paper', 0))
    out.update(lg_angle_err_deg=max(errs) if errs else None,
               lg_angle_err_deg_each={k: s['lg_angle_err_deg'] for k, s in scenes.items()},
               achievable=counts)
    put_rates(out, more_achievable_with_rubber=more)
    return out


# --- figures ------------------------------------------------------------------------------

def _panel(ax, scene, members, title):
    """One panel of Fig. 6 / Fig. 7: what the paper's captions describe, object frame."""
    from tecpush_ros.core.geometry import circular_arc
    poly = np.asarray(scene['polygon'])
    ax.fill(*np.r_[poly, poly[:1]].T, color='0.93', ec='0.4', lw=1)
    feet = np.asarray(scene['feet'])
    ax.plot(feet[:, 0], feet[:, 1], 'o', mfc='none', mec='gold', ms=9, mew=2, label='feet')
    sup, w = np.asarray(scene['supports']), np.asarray(scene['weights'])
    if len(sup) > len(feet):      # an estimate: dots sized by weight
        ax.scatter(sup[:, 0], sup[:, 1], s=400 * w / max(w.max(), 1e-12), c='purple',
                   alpha=0.6, label='estimated supports')
        ax.plot(*scene['estimated_com'], 's', color='purple', ms=6, label='estimated CoM')
    ax.plot(*scene['com'], 's', color='limegreen', ms=7, label='CoM')
    c = np.asarray(scene['centre'])
    ax.plot(*c, 'x', color='hotpink', ms=10, mew=2, label='rotation centre')
    arc = circular_arc(c, np.asarray(scene['com']), scene['angle'], 40)
    ax.plot(arc[:, 0], arc[:, 1], '--', color='limegreen', lw=1)
    if scene['l_g'] is not None:
        p, d = np.asarray(scene['l_g']['point']), np.asarray(scene['l_g']['direction'])
        f = np.asarray(scene['required_force'])
        d = d if d @ f >= 0 else -d
        base = p - 0.06 * d
        ax.annotate('', xy=base + 0.12 * d, xytext=base,
                    arrowprops={'arrowstyle': '-|>', 'color': 'orange', 'lw': 3})
    cps = [c[k] for _, _, c in members for k in ('cp1', 'cp2')]
    if cps:
        ax.plot(*np.asarray(cps).T, '.', color='royalblue', ms=3, label='contact points')
    for f, r, _ in members:
        x = f['intersection']
        if r['success']:
            shade = min(1.0, r['error'])
            ax.plot(*x, 'o', color=(1.0, 0.65 * (1 - shade) + 0.2, 0.0), ms=5)
        else:
            ax.plot(*x, 'x', color='red', ms=5)
    ax.set_aspect('equal')
    ax.set_title(title, fontsize=8)
    ax.tick_params(labelsize=6)


def figure_fig6(path, trials, results, scene):
    """Write Fig. 6 (one panel an edge pair); return the figure's data (JSON-ready)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    groups = sorted({t['group'] for t in trials})
    fig, axes = plt.subplots(1, len(groups), figsize=(3.2 * len(groups), 3.4), squeeze=False)
    data = {'scene': scene, 'panels': {}}
    for ax, g in zip(axes[0], groups):
        members = [(t['features'], r, t['config']) for t, r in zip(trials, results)
                   if t['group'] == g and r['error'] is not None]
        _panel(ax, scene, members, f'edges {g[1]}-{g[2]}')
        data['panels'][g] = [{'intersection': f['intersection'], 'success': r['success'],
                              'error': r['error'], 'spans': f['spans'],
                              'contacts': [c['cp1'], c['cp2']]} for f, r, c in members]
    axes[0][0].legend(fontsize=5, loc='lower left')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return data


def figure_fig7(path, trials, results, scenes):
    """Write Fig. 7 (rows: pushers; columns: layout and radius); return its data."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    cols = sorted({c.rsplit('/', 1)[0] for c in scenes})
    pushers = sorted({c.rsplit('/', 1)[1] for c in scenes})
    size = (3.0 * len(cols), 3.0 * len(pushers))
    fig, axes = plt.subplots(len(pushers), len(cols), figsize=size, squeeze=False)
    data = {'scenes': scenes, 'panels': {}}
    for i, pusher in enumerate(pushers):
        for j, col in enumerate(cols):
            cell = f'{col}/{pusher}'
            members = [(t['features'], r, t['config']) for t, r in zip(trials, results)
                       if t['group'] == cell and r['error'] is not None]
            _panel(axes[i][j], scenes[cell], members,
                   f'{col} mu_p {PUSHER_PRESETS[pusher]}: {scenes[cell]["achievable"]} ach.')
            data['panels'][cell] = [{'intersection': f['intersection'],
                                     'success': r['success'], 'error': r['error'],
                                     'contacts': [c['cp1'], c['cp2']]} for f, r, c in members]
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return data


def figure_rules(path, summary, trials=(), results=()):
    """
    Write the ROC-style plot of the verdict rules: recall against false positive rate.

    A point a rule (:func:`verdict_rules`); the curve is the margin threshold swept over the
    pairs the default test calls achievable (from the trials' margins).
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.5))
    rows = [(t['features'], r['success']) for t, r in zip(trials, results)
            if r['error'] is not None]
    wins = sum(s for _, s in rows)
    losses = len(rows) - wins
    if wins and losses:
        ach = sorted((f['margin'], s) for f, s in rows if f['code'] == 'achievable')
        pts = [(sum(not s for m, s in ach if m >= lo) / losses,
                sum(s for m, s in ach if m >= lo) / wins) for lo, _ in ach] + [(0.0, 0.0)]
        ax.plot(*np.array(pts).T, '-', color='0.5', lw=1, label='exists + margin threshold')
    markers = 'osD^v<>phX*'
    for k, (name, r) in enumerate(summary['rules'].items()):
        if r['recall'] is None or r['false_positive_rate'] is None:
            continue
        ax.plot(r['false_positive_rate'], r['recall'], markers[k % len(markers)], ms=7,
                label=f'{name} (agreement {r["agreement"]:.3f})')
    ax.plot([0, 1], [0, 1], ':', color='0.6')
    ax.set_xlabel('false positive rate (failures called achievable)')
    ax.set_ylabel('recall (successes called achievable)')
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=6, loc='lower right')
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


# --- the experiments ----------------------------------------------------------------------

QUICK = {'fig6': {'resolution': 0.04, 'per_pair': 2, 'angle_deg': 20.0, 'foot_speed': 0.04},
         'fig7': {'resolution': 0.04, 'per_cell': 1, 'angle_deg': 20.0, 'foot_speed': 0.04,
                  'layouts': ['corners'], 'radii': ['large'], 'track': False,
                  'push_speed': 0.04},
         'random': {'n': 4, 'per_scene': 2, 'resolution': 0.02}}


def sweep(experiment, out='out/sweep', seed=0, workers=None, ray_address=None, bags=True,
          progress=True, n=200, engine='pybullet', **options):
    """
    Run one experiment (``fig6``, ``fig7`` or ``random``); return its JSON-ready summary.

    ``options`` go to the experiment's ``*_trials`` function (``fig7`` also takes ``track``
    and ``push_speed`` for its estimation); ``n`` is the number of ``random`` trials.
    ``engine`` (``pybullet``, ``mujoco`` or ``both``) judges the same draws: the summary is
    the first engine's, with ``engines`` (each engine's summary), and with ``both``
    :func:`engine_agreement` (MuJoCo's results in ``out/mujoco``).
    """
    from tecpush_ros.sim.engines import engines_of
    engines = engines_of(engine)
    t0 = time.perf_counter()
    os.makedirs(out, exist_ok=True)
    extra = {}
    if experiment == 'fig6':
        trials, scene = fig6_trials(seed=seed, **options)
    elif experiment == 'fig7':
        track = options.pop('track', True)
        push_speed = options.pop('push_speed', 0.01)
        layouts = options.get('layouts') or list(FIG7_LAYOUTS)
        cache = os.path.join(out, 'estimates.json')
        estimates = {}
        if os.path.exists(cache):
            with open(cache) as f:
                estimates = json.load(f)
        for layout in layouts:
            if layout not in estimates or estimates[layout].get('track') != track:
                if progress:
                    print(f'fig7: estimating the friction of layout {layout!r} (eight pushes)',
                          file=sys.stderr, flush=True)
                estimates[layout] = estimate_layout(layout, track, push_speed)
                with open(cache, 'w') as f:
                    json.dump(estimates, f)
        trials, scene = fig7_trials(estimates, seed=seed, **options)
        extra['estimates'] = {k: {'com': v['com'], 'lost': v['lost'], 'wall_s': v['wall_s']}
                              for k, v in estimates.items() if k in layouts}
    elif experiment == 'random':
        trials, scene = random_trials(n=n, seed=seed, **options)
    else:
        raise ValueError(f'unknown experiment {experiment!r}: fig6, fig7 or random')
    by_engine, summaries = {}, {}
    for e in engines:
        e_out = out if e == 'pybullet' else os.path.join(out, e)
        results = run_trials(trials, workers, ray_address, e_out, bags, progress,
                             f'{experiment} ({e})', e)
        by_engine[e] = results
        summaries[e] = _summary(experiment, trials, results, scene, e_out)
    wall = time.perf_counter() - t0
    first = engines[0]
    res, results = summaries[first], by_engine[first]
    res['engine'] = first
    if len(engines) > 1:
        res['engines'] = {e: {k: v for k, v in summaries[e].items()
                              if k not in ('rules', 'success_by_distance', 'scenes')}
                          for e in engines}
        for e in engines:
            for key in ('prediction_agreement', 'top10_success', 'success_rate'):
                if key in summaries[e]:
                    res[f'{key}_{e}'] = summaries[e][key]
        res.update(engine_agreement(
            [{'id': t['id'], 'code': t['features'].get('code'),
              'margin': t['features'].get('margin')} for t in trials], by_engine))
    trial_s = [r['wall_s'] for rs in by_engine.values() for r in rs]
    res.update(experiment=experiment, seed=seed, out=out, wall_s=wall,
               trial_wall_s_median=float(np.median(trial_s)) if trial_s else None,
               trial_wall_s_total=float(np.sum(trial_s)), **step_cost(results), **extra,
               results=[_row(t, r) for t, r in zip(trials, results)])
    return res


def step_cost(results):
    """
    Return the simulator's cost over a sweep's trial results (:func:`run_trial`'s keys).

    ``trials_per_cpu_minute`` (trials per minute of one core), ``sim_s_per_cpu_s_min`` (the
    slowest trial's simulated seconds per CPU second: under 1 it ran slower than real time on
    one core) with its ``trial`` id, ``friction_tries_mean`` and ``friction_tries_max`` over
    every coupled step of every trial (pybullet), ``None`` where the results lack them.

    >>> step_cost([{'id': 'a', 'sim_s': 6.0, 'cpu_s': 3.0, 'friction_tries_mean': 1.5,
    ...             'friction_tries_max': 4},
    ...            {'id': 'b', 'sim_s': 4.0, 'cpu_s': 5.0, 'friction_tries_mean': 2.5,
    ...             'friction_tries_max': 8}])['sim_s_per_cpu_s_min']
    {'value': 0.8, 'trial': 'b'}
    """
    timed = [r for r in results if r.get('cpu_s')]
    out = {'trials_per_cpu_minute': None, 'sim_s_per_cpu_s_min': None,
           'friction_tries_mean': None, 'friction_tries_max': None}
    if timed:
        out['trials_per_cpu_minute'] = 60.0 * len(timed) / sum(r['cpu_s'] for r in timed)
        slow = min(timed, key=lambda r: r['sim_s'] / r['cpu_s'])
        out['sim_s_per_cpu_s_min'] = {'value': round(slow['sim_s'] / slow['cpu_s'], 3),
                                      'trial': slow['id']}
    tried = [r for r in results if r.get('friction_tries_max') is not None]
    if tried:
        out['friction_tries_mean'] = float(np.mean([r['friction_tries_mean'] for r in tried]))
        out['friction_tries_max'] = max(r['friction_tries_max'] for r in tried)
    return out


def _summary(experiment, trials, results, scene, out):
    """One engine's summary of an experiment, with its figures and targets."""
    if experiment == 'fig7':
        res = fig7_summary(trials, results, scene)
        res['figure'] = figure_fig7(os.path.join(out, 'fig7.png'), trials, results, scene)
        return _targets(res, FIG7_TARGETS)
    res = summarise(trials, results)
    if experiment == 'fig6':
        res['figure'] = figure_fig6(os.path.join(out, 'fig6.png'), trials, results, scene)
        _targets(res, FIG6_TARGETS)
    else:
        res['scenes'] = scene
        _targets(res, RANDOM_TARGETS)
    figure_rules(os.path.join(out, 'verdict_roc.png'), res, trials, results)
    return res


def engine_agreement(labels, by_engine):
    """
    Return how often the engines agree on the same trials, and every trial they disagree on.

    ``labels``: a dict a trial naming it (its id, verdict, margin); ``by_engine``: each
    engine's results of the same trials, in that order.  ``engine_agreement`` (a rate with its
    count and interval): trials with the same outcome (success by the paper's criteria) in
    every engine; ``disagreements``: those trials' labels with each engine's figures.
    ``sweep`` and ``bench verdict`` report it.

    >>> t = [{'id': 'a', 'code': 'achievable', 'margin': 0.1},
    ...      {'id': 'b', 'code': 'achievable', 'margin': 0.2}]
    >>> ok = {'success': True, 'yaw_error_deg': 0.1, 'slip_mm': 0.2, 'reason': ''}
    >>> bad = {'success': False, 'yaw_error_deg': 9.0, 'slip_mm': 0.2, 'reason': 'slip'}
    >>> r = engine_agreement(t, {'pybullet': [ok, ok], 'mujoco': [ok, bad]})
    >>> r['engine_agreement'], r['engine_agreement_n'], [d['id'] for d in r['disagreements']]
    (0.5, 2, ['b'])
    """
    names = list(by_engine)
    same, rows = [], []
    for i, label in enumerate(labels):
        outs = {e: by_engine[e][i] for e in names}
        agree = len({bool(o['success']) for o in outs.values()}) == 1
        same.append(agree)
        if not agree:
            rows.append({**label,
                         **{e: {k: o[k] for k in ('success', 'yaw_error_deg', 'slip_mm',
                                                  'reason')} for e, o in outs.items()}})
    out = put_rates({}, engine_agreement=same)
    out['disagreements'] = rows
    return out


def _row(trial, result):
    keep = ('id', 'success', 'yaw_error_deg', 'slip_mm', 'error', 'reason', 'bag')
    row = {k: result[k] for k in keep}
    row['features'] = {k: trial['features'][k] for k in (
        'code', 'spans', 'rank', 'margin', 'concurrency_distance')}
    return row


def main(argv=None):
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description="the paper's experiments in simulation")
    ap.add_argument('experiment', choices=('fig6', 'fig7', 'random'))
    ap.add_argument('--json', dest='json_path', default=None, help='write the summary here')
    ap.add_argument('--out', default=None, help='trials, bags and figures (out/sweep_EXP)')
    ap.add_argument('--quick', action='store_true', help='a small grid (for tests)')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--n', type=int, default=None, help='random: the number of trials (200)')
    ap.add_argument('--workers', type=int, default=None, help='processes (the cores)')
    ap.add_argument('--ray', dest='ray_address', default=None,
                    help='run on Ray: an address, auto, or local')
    ap.add_argument('--no-bags', dest='bags', action='store_false',
                    help='the summary only, no bag a trial')
    ap.add_argument('--no-progress', dest='progress', action='store_false')
    ap.add_argument('--engine', default='pybullet', type=str,
                    help=ENGINE_HELP + ' (default pybullet)')
    args = ap.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        ap.error('--workers must be at least 1')
    if args.n is not None and args.n < 1:
        ap.error('--n must be at least 1')
    options = dict(QUICK[args.experiment]) if args.quick else {}
    n = args.n if args.n is not None else options.pop('n', 200)
    options.pop('n', None)
    res = sweep(args.experiment, args.out or f'out/sweep_{args.experiment}', args.seed,
                args.workers, args.ray_address, args.bags, args.progress, n, args.engine,
                **options)
    text = json.dumps(res, indent=1)
    if args.json_path:
        with open(args.json_path, 'w') as f:
            f.write(text + '\n')
    summary = {k: v for k, v in res.items() if k not in ('results', 'figure', 'scenes')}
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
