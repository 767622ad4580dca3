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

"""``bench sim``: the simulator as a judge (friction, creep, slip onset, speed, the arm)."""

import copy
import math
import time

import numpy as np
from tecpush_ros.bench.stats import measure, meets
from tecpush_ros.core.scenario import load_scenario, scenario_from_dict
from tecpush_ros.sim.world import SimSettings, SimWorld


def node_real_time_factor(scenario='default', sim_seconds=2.0, speed=0.02):
    """
    Sim seconds per wall second of the ``pybullet_sim`` node, flat out, while it pushes.

    The push is bounded in simulated time: ``sim_seconds`` at ``speed`` [m/s], so the finger's
    path (and the workspace it must stay in) does not depend on how fast the machine is; the
    wall clock is timed around that fixed amount of simulated work.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from tecpush_ros.nodes.pybullet_sim import PybulletSim

    context = rclpy.Context()
    rclpy.init(context=context)
    node = PybulletSim(context=context, parameter_overrides=[
        Parameter('scenario', value=scenario), Parameter('real_time_factor', value=0.0)])
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    try:
        world = node.world
        x0, y0, _ = world.object_pose()
        xs = x0 + float(world.sc.polygon.vertices[:, 0].min()) - 0.015
        x_end = xs + speed * sim_seconds
        if not world.workspace[0][0] <= x_end <= world.workspace[0][1]:
            raise ValueError(f'the push would end at x = {x_end:.3f} m, outside the workspace')
        world.command_stroke(0.08)
        for z in (0.1, 0.015):   # fingers down beside the object, as in speed()
            world.command_tcp(xs, y0, z, 0.0)
            world.step(int(0.5 / world.settings.time_step))
        ex.spin_once(timeout_sec=0.1)
        t0, s0 = time.perf_counter(), world.time
        while world.time - s0 < sim_seconds:
            world.command_tcp(xs + speed * min(world.time - s0, sim_seconds), y0, 0.015, 0.0)
            ex.spin_once(timeout_sec=0.01)
        return (world.time - s0) / (time.perf_counter() - t0)
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)


SIM_TARGETS = (('friction_force_err_pct_max', '<=', 2.0),
               ('friction_moment_err_pct_max', '<=', 2.0),
               ('friction_direction_err_deg_max', '<=', 1.0),
               ('creep_mm_max', '<=', 0.01), ('release_jump_mm_max', '<=', 0.01),
               ('finger_slip_onset_err_deg_max', '<=', 1.0),
               ('collision_gap_err_mm', '<=', 0.05), ('real_time_factor', '>=', 1.0),
               ('arm_tcp_err_mm_p95', '<=', 0.5), ('arm_tcp_err_deg_p95', '<=', 0.5),
               ('arm_friction_force_err_pct_max', '<=', 2.0),
               ('arm_friction_moment_err_pct_max', '<=', 2.0),
               ('arm_friction_direction_err_deg_max', '<=', 1.0),
               ('arm_real_time_factor', '>=', 1.5),
               ('sliding_real_time_factor', '>=', 1.0))
SPEED_KEYS = ('real_time_factor', 'arm_real_time_factor', 'sliding_real_time_factor')


def bench_sim(scenario='default', sim_seconds=5.0, grid=None, creep=None, mu_p=(0.2, 0.38, 0.7),
              arm_angle_deg=None, step_pushes=3, step_angle_deg=None):
    """
    Measure the simulator as a judge: friction over a grid, creep, finger friction, geometry.

    Every figure comes from signals the friction code does not compute
    (:mod:`tecpush_ros.bench.fidelity`): ``friction_*_max`` are worst cases over
    :data:`~tecpush_ros.bench.fidelity.GRID` (or ``grid``), ``load_ratio_*`` the normal loads
    pybullet gave the feet while pushing over their static loads, ``creep_mm_max`` and
    ``release_jump_mm_max`` the motion under and after sub-threshold step loads (``creep``
    overrides :func:`~tecpush_ros.bench.fidelity.step_load_creep`'s arguments),
    ``finger_slip_onset_err_deg_max`` the finger's slip onset against ``atan(mu_p)`` for each
    ``mu_p``; ``pybullet_cone_friction`` is pybullet's own ground friction beside them.
    ``real_time_factor`` is the world with its 16.7 Hz RGB-D camera on one core while pushing,
    ``node_real_time_factor`` the node with every topic published over rclpy; ``arm_*`` the
    scenario's TEC push with the Panda (:func:`arm_trial`; ``arm_angle_deg`` a shorter turn).
    The coupled Coulomb step's cost (:func:`step_cost`,
    ``step_pushes`` configurations the sticking test accepts and as many it rejects, turned
    by ``step_angle_deg``, default the scenario's angle):
    ``sticking_real_time_factor`` and ``sliding_real_time_factor`` (the slowest push's
    simulated seconds per CPU second, physics only), ``friction_tries_max`` (the most
    pybullet steps one step took, over the grid and these pushes; the bound is
    ``friction_max_iter``), ``friction_tries_mean`` a coupled step on the pushes.
    """
    from tecpush_ros.bench import fidelity

    sc = load_scenario(scenario)
    out = {'suite': 'sim', 'scenario': sc.name, 'friction_model': 'coulomb',
           'normal_loads': 'pybullet'}
    t0 = time.perf_counter()
    g = measure(out, 'friction_grid', fidelity.friction_grid, sc, grid)[0]
    out.pop('friction_grid')
    for key in ('friction_force_err_pct_max', 'friction_moment_err_pct_max',
                'friction_direction_err_deg_max', 'friction_force_err_pct_worst_at',
                'friction_moment_err_pct_worst_at', 'friction_direction_err_deg_worst_at',
                'load_ratio_min', 'load_ratio_max', 'paths'):
        out[key] = None if g is None else g[key]
    out['grid'] = dict(fidelity.GRID, **(grid or {}))
    c = measure(out, 'creep', fidelity.step_load_creep, sc, **(creep or {}))[0]
    out.pop('creep')
    out['creep_mm_max'] = None if c is None else c['creep_mm_max']
    out['release_jump_mm_max'] = None if c is None else c['release_jump_mm_max']

    def onset_errors():
        rows = {str(m): fidelity.finger_slip_onset(sc, m) for m in mu_p}
        err = max(abs(a - math.degrees(math.atan(float(m)))) for m, a in rows.items())
        return err, rows
    measure(out, ('finger_slip_onset_err_deg_max', 'finger_slip_onset_deg'), onset_errors)
    measure(out, 'collision_gap_err_mm', lambda: 1e3 * fidelity.collision_gap_errors(sc))
    measure(out, 'pybullet_cone_friction', fidelity.pybullet_friction, sc)
    out['fidelity_wall_s'] = time.perf_counter() - t0
    measure(out, ('real_time_factor', 'render_ms'), fidelity.speed, sc, sim_seconds,
            render=True)
    measure(out, ('physics_only_real_time_factor', 'physics_render_ms'), fidelity.speed, sc,
            sim_seconds, render=False)
    out.pop('physics_render_ms')
    measure(out, 'node_real_time_factor', node_real_time_factor, scenario, sim_seconds)
    # the judge's friction with the arm carrying the fingers (the fingers' drives of the grid)
    ga = measure(out, 'arm_grid', fidelity.friction_grid, sc,
                 dict(grid or {}, drive=('fingers',)), arm='panda')[0]
    out.pop('arm_grid')
    for key in ('friction_force_err_pct_max', 'friction_moment_err_pct_max',
                'friction_direction_err_deg_max'):
        out[f'arm_{key}'] = None if ga is None else ga[key]
    a = measure(out, 'arm', arm_trial, scenario,
                angle=None if arm_angle_deg is None else math.radians(arm_angle_deg))[0]
    out.pop('arm')
    for key in ('arm_tcp_err_mm_p95', 'arm_tcp_err_deg_p95', 'arm_real_time_factor',
                'arm_yaw_error_deg', 'arm_slip_mm'):
        out[key] = None if a is None else a[key]
    cost = measure(out, 'step_cost', step_cost, sc, step_pushes,
                   angle=None if step_angle_deg is None else math.radians(step_angle_deg))[0]
    for name in ('sticking', 'sliding'):
        group = (cost or {}).get(name) or {}
        out[f'{name}_real_time_factor'] = group.get('sim_s_per_cpu_s_min')
        out[f'{name}_friction_tries_mean'] = group.get('friction_tries_mean')
    tries = [v for v in ((g or {}).get('friction_tries_max'),
                         *(((cost or {}).get(n) or {}).get('friction_tries_max')
                           for n in ('sticking', 'sliding'))) if v is not None]
    out['friction_tries_max'] = max(tries) if tries else None
    out['friction_max_iter'] = SimSettings.from_scenario(sc).friction_max_iter
    out['targets'] = {key: f'{op} {bound:g}' for key, op, bound in SIM_TARGETS}
    out['pass'] = all(meets(out, key, op, bound) for key, op, bound in SIM_TARGETS)
    return out


def step_cost(scenario, per_class=3, resolution=0.01, foot_speed=0.02, seed=0, angle=None):
    """
    Time the coupled Coulomb step on TEC pushes that stick and on pushes that slide.

    ``per_class`` configurations of ``scenario``'s goal (seeded draws) that the sticking test
    calls achievable and as many it rejects (the fingers slide or the object turns in the
    grip) are each pushed by :func:`~tecpush_ros.bench.inprocess.tec_trial` (``angle`` [rad],
    default the scenario's), physics only.  Returns, for ``sticking`` and ``sliding`` (the
    pushes that met the paper's criteria and those that did not, by the simulator's truth),
    ``sim_s_per_cpu_s_min`` (the slowest push's simulated seconds per CPU second: its real
    time factor on one core), ``friction_tries_mean`` and ``friction_tries_max`` (each try
    one pybullet step) and ``pushes``; ``rows`` one a push.
    """
    from tecpush_ros.bench.inprocess import tec_trial
    from tecpush_ros.core.tec import ACHIEVABLE, evaluate_candidates, NOT_STICKING
    sc = scenario
    angle = sc.goal_angle if angle is None else float(angle)
    cands = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights, sc.goal_twist(),
                                sc.mu_p, sc.gripper, resolution=resolution)
    rng = np.random.default_rng(seed)
    rows = []
    for code in (ACHIEVABLE, NOT_STICKING):
        idx = np.flatnonzero(cands.code == code)
        for i in rng.choice(idx, size=min(per_class, len(idx)), replace=False):
            world = SimWorld(sc)
            try:
                c0 = time.process_time()
                r = tec_trial(world, cands.config(int(i)), float(cands.stroke[i]),
                              sc.goal_centre, angle, foot_speed)
                cpu = time.process_time() - c0
                tries = world.friction_iteration_stats()
                sim_s = world.time
            finally:
                world.close()
            rows.append({'index': int(i), 'verdict': 'achievable' if code == ACHIEVABLE
                         else 'not_sticking', 'success': bool(r['success']),
                         'slip_mm': r['slip_mm'], 'yaw_error_deg': r['yaw_error_deg'],
                         'sim_s': sim_s, 'cpu_s': cpu, 'sim_s_per_cpu_s': sim_s / cpu,
                         'friction_tries_mean': tries['mean'],
                         'friction_tries_max': tries['max'],
                         'unconverged_steps': tries['unconverged']})
    out = {'rows': rows}
    for name, group in (('sticking', [r for r in rows if r['success']]),
                        ('sliding', [r for r in rows if not r['success']])):
        out[name] = None if not group else {
            'pushes': len(group),
            'sim_s_per_cpu_s_min': min(r['sim_s_per_cpu_s'] for r in group),
            'friction_tries_mean': float(np.mean([r['friction_tries_mean'] for r in group])),
            'friction_tries_max': max(r['friction_tries_max'] for r in group)}
    return out


def arm_trial(scenario='default', base=(0.0, 0.0, 0.0), angle=None):
    """
    Run the scenario's TEC push with the Panda carrying the gripper, the camera at 16.7 Hz.

    ``arm_tcp_err_*_p95``: the hand's pose (pybullet's state) against the arm's target during
    the push, the object in contact; ``arm_real_time_factor``: sim seconds of the push per wall
    second in the world's steps (the physics, the arm's IK) and its 640x480 RGB-D frames each
    60 ms (no tracking), the bench's own bookkeeping left out (``sim_wall_s``);
    ``arm_yaw_error_deg`` and ``arm_slip_mm`` on the ground truth.  ``angle`` [rad]: the
    scenario's unless given.
    """
    from tecpush_ros.bench.inprocess import pusher_trial

    raw = copy.deepcopy(load_scenario(scenario).raw)
    raw['arm'] = {'model': 'panda', 'base': list(base)}
    sc = scenario_from_dict(raw, f'{scenario}_panda')

    def rendering(world):
        def observe(w):
            w.render()
            return w.object_pose()
        return observe
    r = pusher_trial(sc, angle, observer=rendering)
    return {'arm_tcp_err_mm_p95': r.get('arm_tcp_err_mm_p95'),
            'arm_tcp_err_deg_p95': r.get('arm_tcp_err_deg_p95'),
            'arm_real_time_factor': r['duration'] / r['sim_wall_s'],
            'arm_yaw_error_deg': r['yaw_error_deg'], 'arm_slip_mm': r['slip_mm'],
            'completed': r['completed']}
