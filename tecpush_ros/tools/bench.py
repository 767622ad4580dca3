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
``tracker``: the optimised SIFT tracker against the paper's full-frame pipeline on a sequence
made from a real photograph (:mod:`tecpush_ros.tools.sequences`), one core.  ``robust``: the
selector's point and robust choices from the same estimates on random objects, pushed in the
simulator (:func:`bench_robust`); the others are listed in :data:`SUITES`.
"""

import argparse
import copy
import json
import math
import os
import platform
import sys
import time

import numpy as np

from tecpush_ros.bench.stats import meets, put_rate, verdicts, worst
from tecpush_ros.core.geometry import cross2
from tecpush_ros.core.scenario import load_scenario, scenario_from_dict
from tecpush_ros.core.tec import evaluate_candidates, friction_cone_edges


def pair_problems(cp1, n1, cp2, n2, wrench, mu_p, ref, length):
    """
    Return the cone-edge wrenches ``(k, 3, 4)`` of ``k`` contact pairs and the wrench ``(3,)``.

    ``cp1``, ``n1``, ``cp2``, ``n2``: ``(k, 2)`` (or ``(2,)`` for one pair) contact points and
    inward normals; the moment rows are about ``ref`` and divided by ``length`` [m], as the
    selector scales them.  Built with array operations, ahead of any timed loop.
    """
    cols = []
    for cp, n in ((cp1, n1), (cp2, n2)):
        cp = np.atleast_2d(np.asarray(cp, float))
        for e in friction_cone_edges(np.atleast_2d(np.asarray(n, float)), mu_p):
            cols.append(np.stack([e[:, 0], e[:, 1], cross2(cp - ref, e) / length], axis=-1))
    w = np.array(wrench, dtype=float)
    w[2] = (w[2] - float(cross2(ref, w[:2]))) / length
    return np.stack(cols, axis=-1), w


def lp_solve_sticks(A, w):
    """Tell by one LP (scipy HiGHS) whether ``A x = w`` has ``x >= 0`` (the reference)."""
    from scipy.optimize import linprog

    res = linprog(np.zeros(A.shape[1]), A_eq=A, b_eq=w, bounds=[(0, None)] * A.shape[1],
                  method='highs')
    return res.status == 0


def nnls_solve_sticks(A, w, tol=1e-9):
    """
    Tell by non-negative least squares whether ``A x = w`` has ``x >= 0`` (the reference).

    The fastest honest per-candidate method: ``min |A x - w|, x >= 0`` (scipy ``nnls``) is zero
    exactly when the wrench is in the cone (relative residual ``tol``).
    """
    from scipy.optimize import nnls

    return nnls(A, w)[1] <= tol * float(np.linalg.norm(w))


def lp_sticks(cp1, n1, cp2, n2, wrench, mu_p, ref, length):
    """Tell by one LP whether one contact pair sticks (:func:`lp_solve_sticks`)."""
    A, w = pair_problems(cp1, n1, cp2, n2, wrench, mu_p, ref, length)
    return lp_solve_sticks(A[0], w)


def nnls_sticks(cp1, n1, cp2, n2, wrench, mu_p, ref, length, tol=1e-9):
    """Tell by NNLS whether one contact pair sticks (:func:`nnls_solve_sticks`)."""
    A, w = pair_problems(cp1, n1, cp2, n2, wrench, mu_p, ref, length)
    return nnls_solve_sticks(A[0], w, tol)


def cpu_best(fn, repeats):
    """Return ``(value of the last call, least process CPU time [s] of ``repeats`` calls)``."""
    best, value = None, None
    for _ in range(max(1, int(repeats))):
        t0 = time.process_time()
        value = fn()
        dt = time.process_time() - t0
        best = dt if best is None else min(best, dt)
    return value, max(best, 1e-9)


def bench_tec(scenario='default', resolution=0.00025, naive_samples=2000, repeats=3, seed=0,
              boundary_samples=500):
    """
    Time the vectorised evaluation against per-candidate LP and NNLS; return the JSON dict.

    Every side is timed the same way: the least process CPU time of ``repeats`` runs, the
    baselines' ``3 x 4`` problems built with array operations before their timed loops (only
    the solver calls are timed), so the ratio is against the solvers, not Python set-up.
    Agreement is checked on ``naive_samples`` random candidates and on the
    ``boundary_samples`` whose margin is closest to zero.  The verdict compared is the exact
    sticking test (full cones: force-closure pairs stick whatever their ranking margin).
    """
    sc = load_scenario(scenario)
    mu = sc.mu_p if sc.mu_p > 0 else 0.38
    args = (sc.polygon, sc.feet, sc.support_weights, sc.goal_twist(), mu, sc.gripper)
    cands, t_fast = cpu_best(lambda: evaluate_candidates(*args, resolution=resolution),
                             repeats)
    n = len(cands)
    per_s = n / t_fast
    rng = np.random.default_rng(seed)
    idx = rng.choice(n, size=min(naive_samples, n), replace=False)
    edge = np.argsort(np.abs(cands.margin))[:boundary_samples]
    info = cands.info
    fast = (cands.margin >= 0.0) | cands.force_closure

    def problems(which):
        return pair_problems(cands.cp1[which], cands.n1[which], cands.cp2[which],
                             cands.n2[which], info['wrench'], mu, info['ref'], info['length'])

    def run(solve, which):
        A, w = problems(which)
        v, t = cpu_best(lambda: np.array([solve(a, w) for a in A]), repeats)
        return v, len(which) / t

    lp, lp_per_s = run(lp_solve_sticks, idx)
    nn, nn_per_s = run(nnls_solve_sticks, idx)
    A, w = problems(edge)
    lp_edge = np.array([lp_solve_sticks(a, w) for a in A])
    nn_edge = np.array([nnls_solve_sticks(a, w) for a in A])
    agree = bool(np.all(lp == fast[idx]) and np.all(nn == fast[idx])
                 and np.all(lp_edge == fast[edge]) and np.all(nn_edge == fast[edge]))
    speedup = per_s / nn_per_s
    out = {
        'suite': 'tec', 'scenario': sc.name, 'mu_p': mu, 'resolution_m': resolution,
        'timing': f'least process CPU time of {int(repeats)} runs, every side',
        'candidates': int(n), 'cpu_seconds': t_fast,
        'candidates_per_s': per_s,
        'naive_candidates_per_s': lp_per_s, 'nnls_candidates_per_s': nn_per_s,
        'naive_samples': int(len(idx)),
        'speedup': speedup, 'speedup_vs_lp': per_s / lp_per_s,
        'agreement': float(np.mean(lp == fast[idx])),
        'nnls_agreement': float(np.mean(nn == fast[idx])),
        'boundary_samples': int(len(edge)),
        'boundary_max_abs_margin': float(np.abs(cands.margin[edge]).max()),
        'boundary_agreement': float(np.mean(lp_edge == fast[edge])),
        'boundary_nnls_agreement': float(np.mean(nn_edge == fast[edge])),
        'sticking_fraction': float(np.mean(fast)),
        'agreement_all': agree}
    out['targets'] = verdicts(out, TEC_TARGETS)
    out['pass'] = bool(agree and all(meets(out, k, op, b) for k, op, b in TEC_TARGETS))
    return out


TEC_TARGETS = (('candidates_per_s', '>=', 1e6), ('speedup', '>=', 200.0))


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


def measure(out, fields, fn, *args, **kwargs):
    """
    Run one measurement and store its value(s) under ``fields`` in ``out``.

    A measurement that fails leaves its fields ``None``, says which and why in one line on
    stderr and under ``out['errors']``, and the suite goes on with the others.
    """
    fields = (fields,) if isinstance(fields, str) else tuple(fields)
    try:
        vals = fn(*args, **kwargs)
        if len(fields) == 1:
            vals = (vals,)
    except Exception as e:   # noqa: B902 - a benchmark reports every failure and goes on
        reason = f'{type(e).__name__}: {e}'
        print(f'bench {out.get("suite", "?")}: {", ".join(fields)} failed: {reason}',
              file=sys.stderr)
        out.setdefault('errors', {})[', '.join(fields)] = reason
        vals = (None,) * len(fields)
    out.update(zip(fields, vals))
    return vals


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
               ('arm_real_time_factor', '>=', 1.0))


def bench_sim(scenario='default', sim_seconds=5.0, grid=None, creep=None, mu_p=(0.2, 0.38, 0.7),
              arm_angle_deg=None):
    """
    Measure the simulator as a judge: friction over a grid, creep, finger friction, geometry.

    Every figure comes from signals the friction code does not compute
    (:mod:`tecpush_ros.sim.fidelity`): ``friction_*_max`` are worst cases over
    :data:`~tecpush_ros.sim.fidelity.GRID` (or ``grid``), ``load_ratio_*`` the normal loads
    pybullet gave the feet while pushing over their static loads, ``creep_mm_max`` and
    ``release_jump_mm_max`` the motion under and after sub-threshold step loads (``creep``
    overrides :func:`~tecpush_ros.sim.fidelity.step_load_creep`'s arguments),
    ``finger_slip_onset_err_deg_max`` the finger's slip onset against ``atan(mu_p)`` for each
    ``mu_p``; ``pybullet_cone_friction`` is pybullet's own ground friction beside them.
    ``real_time_factor`` is the world with its 16.7 Hz RGB-D camera on one core while pushing,
    ``node_real_time_factor`` the node with every topic published over rclpy; ``arm_*`` the
    scenario's TEC push with the Panda (:func:`arm_trial`; ``arm_angle_deg`` a shorter turn).
    """
    from tecpush_ros.sim import fidelity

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
    out['targets'] = {key: f'{op} {bound:g}' for key, op, bound in SIM_TARGETS}
    out['pass'] = all(meets(out, key, op, bound) for key, op, bound in SIM_TARGETS)
    return out


def arm_trial(scenario='default', base=(0.0, 0.0, 0.0), angle=None):
    """
    Run the scenario's TEC push with the Panda carrying the gripper, the camera at 16.7 Hz.

    ``arm_tcp_err_*_p95``: the hand's pose (pybullet's state) against the arm's target during
    the push, the object in contact; ``arm_real_time_factor``: sim seconds of the push per wall
    second with the physics, the arm's IK and a 640x480 RGB-D frame each 60 ms (no tracking);
    ``arm_yaw_error_deg`` and ``arm_slip_mm`` on the ground truth.  ``angle`` [rad]: the
    scenario's unless given.
    """
    from tecpush_ros.sim.trial import pusher_trial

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
            'arm_real_time_factor': r['duration'] / r['wall_s'],
            'arm_yaw_error_deg': r['yaw_error_deg'], 'arm_slip_mm': r['slip_mm'],
            'completed': r['completed']}


def _node_process(name, *params):
    """Start an installed node as its own process (``ros2 run`` where the CLI exists)."""
    import subprocess

    from tecpush_ros.tools.launcher import node_command
    return subprocess.Popen(node_command(name, params), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def bench_verdict(scenario='default', per_class=50, resolution=0.01, seed=0):
    """
    Compare the selector's achievable / not verdict with simulated TEC trials on a scenario.

    ``per_class`` configurations are drawn (``seed``) from the achievable ones and as many from
    those that fail only the sticking test; each is pushed through the scenario's goal by
    :func:`tecpush_ros.sim.trial.tec_trial` and judged on the simulator's truth by the paper's
    criteria (yaw error under 5 deg, slip under 5 mm).  Each rate with its count and Wilson
    interval; ``sweep`` makes the study systematic over objects.
    """
    from tecpush_ros.sim.trial import verdict_agreement

    sc = load_scenario(scenario)
    out = {'suite': 'verdict', 'scenario': sc.name, 'mu_p': sc.mu_p, 'per_class': per_class,
           'seed': seed}
    r = measure(out, 'study', verdict_agreement, sc, per_class, resolution, seed=seed)[0]
    out.pop('study')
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


def bench_transport(sim_seconds=30.0, speed=0.003, startup_timeout=60.0):
    """
    Camera frames and tracked poses between separate processes, over DDS, while pushing.

    ``pybullet_sim`` and ``pose_tracker`` run as their own processes with their shipped
    parameter files (and the large-message Fast DDS profile every node loads); this process
    registers the reference, pushes the object along +x at ``speed`` [m/s] for ``sim_seconds``
    of simulated time, and counts what arrives.  ``camera_hz`` counts the colour frames by
    their ``camera_info`` (published with each frame) over the wall time of their arrival here
    (below 16.7 when the simulator falls behind real time on a loaded machine),
    ``camera_hz_sim`` over their stamps (simulated time), ``pose_frame_ratio`` is poses over
    colour frames of the push window, ``latency_ms_*`` is, per pose, its arrival here less
    the arrival of its frame's ``camera_info`` (same stamp): the tracker's queueing,
    processing and publication.
    """
    import subprocess

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import CameraInfo
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger
    from tecpush_ros.ros.conversions import pose_stamped, pose_to_pose2d, stamp_to_seconds
    from tecpush_ros.ros.conversions import tcp_to_pose
    from tecpush_ros.ros.runtime import use_large_data_profile

    profile = use_large_data_profile()
    procs = [_node_process('pybullet_sim', 'real_time_factor:=1.0'),
             _node_process('pose_tracker', 'use_sim_time:=true')]
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('bench_transport', context=context,
                             parameter_overrides=[Parameter('use_sim_time', value=True)])
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    infos, poses, truth = {}, {}, []
    cam_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(CameraInfo, 'camera/color/camera_info', lambda m: infos.setdefault(
        stamp_to_seconds(m.header.stamp), time.monotonic()), cam_qos)
    node.create_subscription(PoseStamped, 'object/pose', lambda m: poses.setdefault(
        stamp_to_seconds(m.header.stamp), time.monotonic()), 50)
    node.create_subscription(PoseStamped, 'sim/object_pose', lambda m: truth.append(
        pose_to_pose2d(m.pose)), 20)
    cmd = node.create_publisher(PoseStamped, 'pusher/command', 10)
    stroke = node.create_publisher(Float64, 'gripper/command', 10)
    register = node.create_client(Trigger, 'pose_tracker/register_reference')

    def now():
        return node.get_clock().now().nanoseconds * 1e-9

    def spin_for(sim_s, until=None, command=None):
        t_end, wall_end = now() + sim_s, time.monotonic() + 10.0 * sim_s + startup_timeout
        while now() < t_end and time.monotonic() < wall_end:
            if any(p.poll() is not None for p in procs):
                raise RuntimeError('a node process died: ' + procs[0].stderr.read()[-500:])
            if command is not None:
                cmd.publish(pose_stamped(tcp_to_pose(*command(now())), 'table', None))
            ex.spin_once(timeout_sec=0.01)
            if until is not None and until():
                return True
        return until is None

    try:
        if not spin_for(startup_timeout, until=lambda: truth and len(infos) > 3):
            raise RuntimeError('no camera frames from pybullet_sim')
        if not register.wait_for_service(timeout_sec=startup_timeout):
            raise RuntimeError('pose_tracker did not come up')
        deadline = time.monotonic() + startup_timeout
        while True:
            fut = register.call_async(Trigger.Request())
            spin_for(startup_timeout, until=fut.done)
            if fut.done() and fut.result().success:
                break
            # frames reach this node before the tracker's own subscriptions have matched:
            # asked too early, it has no complete frame yet, and is asked again
            if not (fut.done() and 'no complete frame yet' in fut.result().message
                    and time.monotonic() < deadline):
                raise RuntimeError(f'register_reference failed: {fut.result()}')
            spin_for(0.5)
        x0, y0, _ = truth[-1]
        xs = x0 - 0.095
        stroke.publish(Float64(data=0.08))
        spin_for(1.0, command=lambda t: (xs, y0, 0.1, 0.0))
        spin_for(1.0, command=lambda t: (xs, y0, 0.015, 0.0))
        t0 = now()
        spin_for(sim_seconds, command=lambda t: (xs + speed * (t - t0), y0, 0.015, 0.0))
        t1 = now()
        spin_for(0.5)   # the last frames' poses
    finally:
        # Writers first (the simulator's reliable camera topics), while their readers are
        # still there, then the tracker, then this process's node.
        codes = []
        for p in procs:
            p.terminate()
            try:
                codes.append(p.wait(timeout=20))
            except subprocess.TimeoutExpired:
                p.kill()
                codes.append(f'did not exit within 20 s of SIGTERM: killed ({p.wait()})')
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    frames = sorted(t for t in infos if t0 <= t <= t1)
    tracked = [t for t in frames if t in poses]
    lat = [1000.0 * (poses[t] - infos[t]) for t in tracked]
    wall = infos[frames[-1]] - infos[frames[0]] if len(frames) > 1 else float('nan')
    out = {'suite': 'transport', 'sim_seconds': t1 - t0, 'dds_profile': profile,
           'colour_frames': len(frames), 'poses': len(tracked),
           'camera_hz': (len(frames) - 1) / wall,
           'camera_hz_sim': (len(frames) - 1) / (frames[-1] - frames[0])
           if len(frames) > 1 else 0.0,
           'pose_hz': (len(tracked) - 1) / (poses[tracked[-1]] - poses[tracked[0]])
           if len(tracked) > 1 else 0.0,
           'pose_frame_ratio': len(tracked) / max(len(frames), 1),
           'latency_ms_median': float(np.median(lat)) if lat else None,
           'latency_ms_p95': float(np.percentile(lat, 95)) if lat else None,
           'pushed_m': float(truth[-1][0] - x0), 'exit_codes': codes,
           'targets': {'pose_frame_ratio': '>= 0.98', 'latency_ms_p95': '<= 40'}}
    out['pass'] = bool(meets(out, 'pose_frame_ratio', '>=', 0.98)
                       and meets(out, 'latency_ms_p95', '<=', 40.0) and codes == [0, 0])
    return out


TRACKER_VARIANTS = {
    # The paper's pipeline: full-frame SIFT, every keypoint, BF kNN, ratio test, RANSAC.
    'naive': {'predict': False, 'scale': 1.0, 'refine': False, 'n_features': 0,
              'robust': 'ransac', 'depth_box': False},
    'roi': {'scale': 1.0, 'refine': False, 'n_features': 0, 'robust': 'ransac',
            'depth_box': False},
    'roi_half_scale': {'scale': 0.5, 'refine': False, 'n_features': 0, 'robust': 'ransac',
                       'depth_box': False},
    # SIFT at the chosen scale, every keypoint, LK on corners at full resolution.
    'roi_coarse_refined': {'n_features': 0, 'robust': 'ransac', 'dense': False,
                           'predict_first': False},
    # SIFT first in every frame, dense alignment after it.
    'sift_first': {'predict_first': False},
    'optimised_ransac': {'robust': 'ransac'},
    'optimised': {},
    'optimised_flann': {'matcher': 'flann'},
}


def run_tracker(K, frames, polygon, stamps=None, wrong=False, **options):
    """
    Track ``frames`` with one tracker configuration through the node's own path.

    Registration is :func:`~tecpush_ros.core.tracking.register_reference` on the first frame,
    each frame is tracked with its depth and stamp (``stamps`` [s], default 16.7 Hz), as
    ``pose_tracker`` does.  A pose is false when ``wrong`` (the object shown is not the one
    registered), or more than 2 mm or 1 deg off.
    """
    from tecpush_ros.core.geometry import wrap_angle
    from tecpush_ros.core.tracking import PlanarTracker, register_reference

    stamps = [k / 16.7 for k in range(len(frames))] if stamps is None else stamps
    tracker = PlanarTracker(**options)
    f0 = frames[0]
    try:
        register_reference(tracker, f0.rgb, f0.depth, K, f0.T_table_cam, polygon, f0.pose)
    except ValueError as e:
        return {'registered': False, 'reason': str(e), 'lost_frames': len(frames) - 1,
                'lost_frames_at_most_half_occluded': sum(f.occluded <= 0.5 for f in frames[1:]),
                'false_poses': 0, 'median_ms': float('nan'), 'p95_ms': float('nan'),
                'trans_err_mm': float('nan'), 'rot_err_deg': float('nan'),
                'trans_err_mm_max': float('nan'), 'rot_err_deg_max': float('nan')}
    times, trans, rot, lost, lost_half, false = [], [], [], 0, 0, 0
    reasons = {}
    for f, t in zip(frames[1:], stamps[1:]):
        t1 = time.perf_counter()
        res = tracker.track(f.rgb, K, f.T_table_cam, depth=f.depth, stamp=t)
        times.append(1000.0 * (time.perf_counter() - t1))
        if not res.ok:
            lost += 1
            lost_half += f.occluded <= 0.5
            key = res.reason.split(':')[0].split(' (')[0][:40]
            reasons[key] = reasons.get(key, 0) + 1
            continue
        e_t = 1000.0 * float(np.hypot(res.pose[0] - f.pose[0], res.pose[1] - f.pose[1]))
        e_r = float(np.degrees(abs(wrap_angle(res.pose[2] - f.pose[2]))))
        if wrong or e_t > 2.0 or e_r > 1.0:
            false += 1
            continue
        trans.append(e_t)
        rot.append(e_r)
    return {'registered': True, 'registration': tracker.registration,
            'median_ms': float(np.median(times)), 'p95_ms': float(np.percentile(times, 95)),
            'trans_err_mm': float(np.median(trans)) if trans else float('nan'),
            'rot_err_deg': float(np.median(rot)) if rot else float('nan'),
            'trans_err_mm_max': float(np.max(trans)) if trans else float('nan'),
            'rot_err_deg_max': float(np.max(rot)) if rot else float('nan'),
            'lost_frames': int(lost), 'lost_frames_at_most_half_occluded': int(lost_half),
            'false_poses': int(false), 'lost_reasons': reasons}


def tracker_grid(conditions=None, seed=0, frames=None):
    """
    Run the optimised tracker and the paper's pipeline on each condition of the grid.

    ``conditions``: :class:`~tecpush_ros.tools.sequences.Condition` objects (default
    :data:`~tecpush_ros.tools.sequences.GRID`); ``frames`` caps each sequence's length.
    Returns ``{name: {...}}`` with the optimised figures and ``naive_*`` ones.
    """
    import dataclasses

    from tecpush_ros.tools.sequences import BOX, condition_sequence, GRID

    if conditions is None:
        conditions = GRID
    elif conditions == 'quick':
        conditions = [c for c in GRID if c.name in QUICK_CONDITIONS]
    else:
        conditions = [c if hasattr(c, 'name') else next(g for g in GRID if g.name == c)
                      for c in conditions]
    out = {}
    for cond in conditions:
        if frames is not None:
            cond = dataclasses.replace(cond, frames=min(cond.frames, frames))
        K, seq, stamps = condition_sequence(cond, seed)
        wrong = cond.shown is not None
        if wrong:   # register on the right object, then show the wrong one
            K, ref, _ = condition_sequence(dataclasses.replace(cond, shown=None), seed)
            seq = [ref[0]] + seq[1:]
        best = run_tracker(K, seq, BOX, stamps, wrong, **TRACKER_VARIANTS['optimised'])
        naive = run_tracker(K, seq, BOX, stamps, wrong, **TRACKER_VARIANTS['naive'])
        row = dict(best)
        for k in ('median_ms', 'trans_err_mm_max', 'rot_err_deg_max', 'lost_frames',
                  'false_poses', 'registered'):
            row['naive_' + k] = naive[k]
        row['speedup'] = naive['median_ms'] / best['median_ms'] \
            if best.get('registered') and naive.get('registered') else float('nan')
        row['condition'] = dataclasses.asdict(cond)
        row['frames'] = len(seq)
        row['max_occluded_fraction'] = max(f.occluded for f in seq)
        row['failures'] = grid_row_failures(cond, row)
        row['pass'] = not row['failures']
        out[cond.name] = row
    return out


QUICK_CONDITIONS = ('checkerboard_0.3m', 'coffee_0.8m', 'depth_4mm', 'wrong_object')


def grid_row_failures(cond, row):
    """
    Return the absolute targets a tracker grid row misses (empty: it passes).

    Every row: no false pose.  With the registered object shown, also: registered, no frame
    lost where at most half the object is hidden, the largest errors 0.5 mm and 0.1 deg (1.0
    and 0.2 at 0.8 m), the median time 10 ms (15 at 1280x720); and where the paper's pipeline
    tracks too (the speed-up is defined), 4 times its speed.  A row the tracker cannot meet
    fails, whether or not the paper's pipeline can.
    """
    bad = []
    if row['false_poses'] != 0:
        bad.append(f'false_poses {row["false_poses"]}')
    if cond.shown is not None:
        return bad     # the wrong object: nothing to track, every frame lost is right
    if not row['registered']:
        return bad + ['not registered']
    if row['lost_frames_at_most_half_occluded']:
        bad.append(f'lost {row["lost_frames_at_most_half_occluded"]} frames at most half '
                   'occluded')
    far = cond.height > 0.6
    for key, bound in (('trans_err_mm_max', 1.0 if far else 0.5),
                       ('rot_err_deg_max', 0.2 if far else 0.1),
                       ('median_ms', 10.0 if cond.size[0] <= 640 else 15.0)):
        if not row[key] <= bound:      # NaN (no pose at all) fails too
            bad.append(f'{key} {row[key]:.3g} > {bound:g}')
    if row['speedup'] == row['speedup'] and row['speedup'] < 4:
        bad.append(f'speedup {row["speedup"]:.2f} < 4')
    return bad


def bench_tracker(frames=90, seed=0, variants=None, grid=True, grid_frames=None,
                  conditions=None):
    """
    Time the optimised tracker against the paper's pipeline: one core, the same frames.

    The variants run on the default sequence (:func:`~tecpush_ros.tools.sequences.
    tracker_sequence`); with ``grid``, every condition of :func:`tracker_grid` too.
    """
    import cv2
    from tecpush_ros.tools.sequences import BOX, tracker_sequence

    cv2.setNumThreads(1)
    K, seq = tracker_sequence(frames, seed)
    names = list(TRACKER_VARIANTS) if variants is None else variants
    runs = {name: run_tracker(K, seq, BOX, **TRACKER_VARIANTS[name]) for name in names}
    best, naive = runs['optimised'], runs['naive']
    out = {'suite': 'tracker', 'frames': len(seq), 'image': '640x480', 'threads': 1,
           'texture': 'skimage.data.astronaut',
           'max_occluded_fraction': max(f.occluded for f in seq)}
    out.update({k: best[k] for k in ('median_ms', 'p95_ms', 'trans_err_mm', 'rot_err_deg',
                                     'lost_frames', 'false_poses')})
    out['naive_median_ms'] = naive['median_ms']
    out['speedup'] = naive['median_ms'] / best['median_ms']
    out['naive_trans_err_mm'] = naive['trans_err_mm']
    out['naive_rot_err_deg'] = naive['rot_err_deg']
    if 'optimised_flann' in runs:
        out['matcher'] = {'bf_median_ms': best['median_ms'],
                          'flann_median_ms': runs['optimised_flann']['median_ms']}
    out['variants'] = runs
    out['targets'] = {'median_ms': '<= 10', 'speedup': '>= 4', 'trans_err_mm': '<= 0.5',
                      'rot_err_deg': '<= 0.1', 'lost_frames': '0 (at most half occluded)',
                      'grid': 'every condition: false_poses 0; with the registered object: '
                              'registered, lost 0 where at most half is hidden, max error '
                              '0.5 mm / 0.1 deg (1.0 / 0.2 at 0.8 m), median 10 ms (15 at '
                              "1280x720), speedup 4 where the paper's pipeline tracks"}
    ok = bool(best['median_ms'] <= 10 and out['speedup'] >= 4
              and best['trans_err_mm'] <= 0.5 and best['rot_err_deg'] <= 0.1
              and best['lost_frames_at_most_half_occluded'] == 0)
    if grid:
        g = tracker_grid(conditions, seed, grid_frames)
        out['grid'] = g
        rows = list(g.values())
        out['grid_false_poses'] = sum(r['false_poses'] for r in rows)
        out['grid_failed'] = [name for name, r in g.items() if not r['pass']]
        for key in ('trans_err_mm_max', 'rot_err_deg_max', 'median_ms'):
            vals = [r[key] for r in rows if r[key] == r[key]]
            out[f'grid_{key}_worst'] = max(vals) if vals else None
        sp = [r['speedup'] for r in rows if r['speedup'] == r['speedup']]
        out['grid_speedup_min'] = min(sp) if sp else None
        ok = ok and not out['grid_failed']
    out['pass'] = ok
    return out


PUSHER_TARGETS = (('yaw_error_deg_max', '<=', 0.5), ('position_error_mm_max', '<=', 1.0),
                  ('slip_mm_max', '<=', 1.0), ('abort_latency_ms_max', '<=', 200.0))


def bench_pusher(scenario='default', angles_deg=(60.0, -60.0), push_speeds=(0.01, 0.02, 0.04),
                 inject_at=(0.3, 0.7), track=True):
    """
    Run the pusher's TEC push in the simulator, tracker in the loop; worst case over a grid.

    Every (angle, push speed) runs :func:`~tecpush_ros.sim.trial.pusher_trial` (selection,
    plan, check, the stream the node sends, the watch on tracked poses at 16.7 Hz) and is
    judged on the simulator's ground truth: final yaw and position against the goal, the
    finger slip, the object's path against the planned one.  Then, for every angle, a slip is
    injected at each fraction of the push in ``inject_at``; ``abort_latency_ms`` runs from the
    moment the true object-in-gripper drift passes the watch's bound to the stop.
    """
    from tecpush_ros.sim.trial import pusher_trial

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


def _lg_errors(est_points, est_weights, feet, loads, mu_g, centre):
    """Angle [deg] between the estimated and true l_g, and the true one's offset [mm]."""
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
    CoM) :func:`~tecpush_ros.sim.trial.friction_routine` pushes eight times; the QP and LP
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
    from tecpush_ros.core.estimation import estimate_weights
    from tecpush_ros.sim.trial import friction_routine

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
            errs = [_lg_errors(e.points, e.weights, sc.feet, r['loads'], sc.mu_g, c)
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
                errs = [_lg_errors(e.points, e.weights, sc.feet, sc.support_weights / sc.mu_g,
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
TRIAL_TARGETS = (('success_rate', '>=', 0.98), ('median_truth_yaw_error_deg', '<=', 0.5),
                 ('max_truth_yaw_error_deg', '<=', 1.0),
                 ('median_truth_position_error_mm', '<=', 1.0),
                 ('median_truth_slip_mm', '<=', 2.0))


def _set_domain(domains):
    """Give this worker process a ROS domain of its own (a process pool's initializer)."""
    os.environ['ROS_DOMAIN_ID'] = str(domains.get())


def _trial_job(job):
    """Run one ``bench trial`` trial in its own processes and grade it (a pool's job)."""
    import yaml
    from tecpush_ros.bench.grading import check_refusal, grade_answer, outcome
    from tecpush_ros.tools.demo import loop

    k, raw, out, refusal_top = job
    path = os.path.join(out, f'scenario_{k}.yaml')
    with open(path, 'w') as f:
        yaml.safe_dump(raw, f)
    t0 = time.perf_counter()
    res, _ = loop(path, os.path.join(out, f'trial_{k}'), echo=lambda line: None)
    corrections = res.get('corrections') or []
    row = {'trial': k, 'scenario': path, 'answer_success': bool(res.get('success')),
           'failed_step': res.get('failed_step'), 'reason': res.get('reason'),
           'yaw_error_deg': res.get('yaw_error_deg'), 'slip_mm': res.get('slip_mm'),
           'position_error_mm': res.get('position_error_mm'), 'margin': res.get('margin'),
           'translated': bool(res.get('translated')), 'corrections': len(corrections),
           'correction_s': sum(c.get('duration_s', 0.0) for c in corrections),
           'before_correction': {
               key: (corrections or [{}])[0].get(f'{key}_before', res.get(key))
               for key in ('yaw_error_deg', 'position_error_mm')},
           'trial_s': time.perf_counter() - t0, 'bag': res.get('bag'),
           'mu_g': raw['mu_g'], 'mu_p': raw['mu_p'], 'centre': raw['goal']['rotation_centre'],
           'angle_deg': math.degrees(raw['goal']['angle'])}
    graded = grade_answer(res)
    row.update(graded)
    if 'truth_yaw_error_deg' in graded and row['yaw_error_deg'] is not None:
        row['tracked_minus_truth_yaw_deg'] = row['yaw_error_deg'] - graded['truth_yaw_error_deg']
    if 'truth_position_error_mm' in graded and row['position_error_mm'] is not None:
        row['tracked_minus_truth_position_mm'] = (row['position_error_mm']
                                                  - graded['truth_position_error_mm'])
    row['outcome'] = outcome(res, graded)
    if row['outcome'] == 'refused':
        row['refusal_check'] = check_refusal(raw, refusal_top)
    return row


def trial_condition(row):
    """Return the grid condition of a ``bench trial`` row: pusher friction, side, direction."""
    side = 'left' if row['centre'][1] > 0 else 'right'
    return f'{row["mu_p"]}/{side}/{"ccw" if row["angle_deg"] > 0 else "cw"}'


def summarise_trials(rows, redrawn=0):
    """
    Return ``bench trial``'s figures from its graded rows, every outcome on the ground truth.

    ``success_rate`` is over every trial drawn (a refusal and a failed estimate count against
    it), with its count and Wilson interval (:func:`~tecpush_ros.bench.stats.put_rate`); the
    truth's errors are over the trials whose object was turned (``truth_*``); the answer's
    tracked figures stand beside them with the largest tracked-minus-truth difference (the
    tracker's error in the loop).  ``by_condition``: the rate per pusher friction, side and
    direction, the worst of them ``worst_condition``.
    """
    n = len(rows)
    out = {'trials': n, 'redrawn': int(redrawn)}
    for word in ('succeeded', 'refused', 'failed'):
        out[word] = sum(r['outcome'] == word for r in rows)
    put_rate(out, 'success_rate', out['succeeded'], n)
    put_rate(out, 'success_rate_with_position',
             sum(bool(r.get('truth_success_with_position')) for r in rows), n)
    refused = [r for r in rows if r['outcome'] == 'refused']
    out['refused_correctly'] = sum(r['refusal_check']['correct'] for r in refused)
    out['answer_disagrees_with_truth'] = sum(
        r['answer_success'] != bool(r.get('truth_success')) for r in rows)
    turned = [r for r in rows if 'truth_yaw_error_deg' in r]
    out['graded_on_truth'] = len(turned)

    def stat(fn, key):
        vals = [abs(r[key]) for r in turned if r.get(key) is not None]
        return float(fn(vals)) if vals else None
    for key in ('truth_yaw_error_deg', 'truth_position_error_mm', 'truth_slip_mm',
                'yaw_error_deg', 'position_error_mm', 'slip_mm'):
        out[f'median_{key}'] = stat(np.median, key)
        out[f'max_{key}'] = stat(np.max, key)
    for key in ('tracked_minus_truth_yaw_deg', 'tracked_minus_truth_position_mm'):
        out[f'max_abs_{key}'] = worst(turned, key)[0]
    at = worst(turned, 'truth_yaw_error_deg')[1]
    out['max_truth_yaw_error_at'] = None if at is None else at['trial']
    conds = {}
    for r in rows:
        conds.setdefault(trial_condition(r), []).append(r)
    out['by_condition'] = {}
    for name, rs in sorted(conds.items()):
        put_rate(out['by_condition'].setdefault(name, {}), 'success_rate',
                 sum(r['outcome'] == 'succeeded' for r in rs), len(rs))
    out['worst_condition'] = min(out['by_condition'], default=None,
                                 key=lambda c: out['by_condition'][c]['success_rate'])
    corrected = [r for r in rows if r['corrections']]
    out['corrected_trials'] = len(corrected)
    out['median_correction_s'] = (float(np.median([r['correction_s'] for r in corrected]))
                                  if corrected else 0.0)
    out['max_yaw_error_deg_before_correction'] = max(
        (abs(r['before_correction']['yaw_error_deg']) for r in rows
         if r['before_correction']['yaw_error_deg'] is not None), default=None)
    out['median_trial_s'] = float(np.median([r['trial_s'] for r in rows])) if rows else None
    out['translated'] = sum(r['translated'] for r in rows)
    return out


def bench_trial(trials=50, seed=0, out='out/bench_trial', workers=1, refusal_top=3,
                resume=False):
    """
    Full ``reorient`` trials from unknown friction, every node its own process, over DDS.

    ``trials`` scenarios of the trial family (:func:`~tecpush_ros.bench.families.
    trial_family`, ``seed``: drawn by physical feasibility alone, ``redrawn`` counts what that
    dropped), each run as ``make demo`` runs the default (:func:`tecpush_ros.tools.demo.loop`)
    and graded on the simulator's ground truth in its bag
    (:func:`~tecpush_ros.bench.grading.grade_bag`), never on ``reorient``'s answer; a trial
    the system refuses counts as ``refused``, and each refusal is checked by pushing the
    selector's best configurations under the true friction
    (:func:`~tecpush_ros.bench.grading.check_refusal`).  ``workers`` trials run at once, each
    on a ROS domain of its own (one trial takes about a core and a half here: more than one
    on two cores slows each to 340-490 s from 170 s).  Each row is appended to
    ``out/progress.jsonl`` as it ends (``resume``: those already there are kept, the others
    run; :func:`trial_summary` reads a stopped run).  ``reorient``'s closed-loop corrections
    are on (its defaults).  Figures: :func:`summarise_trials`.
    """
    import multiprocessing
    from concurrent.futures import as_completed, ProcessPoolExecutor
    from tecpush_ros.bench.families import trial_family

    rng = np.random.default_rng(seed)
    os.makedirs(out, exist_ok=True)
    jobs, redrawn = [], 0
    for k in range(int(trials)):
        raw, r = trial_family(rng)
        redrawn += r
        jobs.append((k, raw, out, int(refusal_top)))
    workers = int(workers or 1)
    progress = os.path.join(out, 'progress.jsonl')
    done = {r['trial']: r for r in read_progress(progress)} if resume else {}
    if not resume:
        open(progress, 'w').close()
    todo = [j for j in jobs if j[0] not in done]
    ctx = multiprocessing.get_context('spawn')
    domains = ctx.Queue()
    base = int(os.environ.get('ROS_DOMAIN_ID', '0') or 0)
    for i in range(workers):
        domains.put((base + 1 + i) % 101)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_set_domain,
                             initargs=(domains,)) as ex:
        for fut in as_completed([ex.submit(_trial_job, j) for j in todo]):
            row = fut.result()
            done[row['trial']] = row
            with open(progress, 'a') as f:     # a run stopped part-way keeps what it measured
                f.write(json.dumps(row, default=float) + '\n')
    rows = [done[k] for k in sorted(done)]
    res = {'suite': 'trial', 'seed': seed, 'workers': workers,
           **summarise_trials(rows, redrawn), 'wall_s': time.perf_counter() - t0,
           'progress': progress, 'rows': rows}
    res['targets'] = verdicts(res, TRIAL_TARGETS)
    res['pass'] = all(meets(res, k, op, b) for k, op, b in TRIAL_TARGETS)
    return res


def read_progress(path):
    """Return the rows of a ``bench trial`` ``progress.jsonl`` (a torn last line is skipped)."""
    rows = []
    if not os.path.exists(path):
        return rows
    with open(path) as f:
        for line in f:
            try:
                rows.append(json.loads(line))
            except ValueError:
                continue
    return rows


def trial_summary(path, redrawn=0):
    """
    Return ``bench trial``'s figures from a run's ``progress.jsonl`` (a stopped run too).

    ``python -c "from tecpush_ros.tools.bench import trial_summary; ..."``; ``complete`` is
    false: the run's own JSON is written only at its end.
    """
    rows = sorted(read_progress(path), key=lambda r: r['trial'])
    res = {'suite': 'trial', 'from_progress': str(path), **summarise_trials(rows, redrawn),
           'rows': rows}
    res['targets'] = verdicts(res, TRIAL_TARGETS)
    res['pass'] = all(meets(res, k, op, b) for k, op, b in TRIAL_TARGETS)
    return res


PLAN_TARGETS = (('reached_rate', '>=', 0.95), ('plan_ms_p95', '<=', 500.0))


def random_goal(rng, sc, planner):
    """
    Return an SE(2) goal ``(3,)`` drawn with ``rng``: in ``sc``'s workspace, yaw -180..180.

    Position uniform over the workspace and yaw uniform, drawn again (the count is the second
    value) until the whole footprint at the goal is inside the workspace.
    """
    ws = sc.raw['workspace']
    for k in range(10000):
        g = np.array([rng.uniform(*ws['x']), rng.uniform(*ws['y']),
                      rng.uniform(-math.pi, math.pi)])
        if planner.outside(g[None], sc.polygon.vertices) is None:
            return g, k
    raise RuntimeError('no goal fits the workspace')


def _plan_goal(job):
    """Run one ``bench plan`` goal (a process pool's job)."""
    from tecpush_ros.sim.trial import se2_trial
    raw, goal, kwargs = job
    r = se2_trial(scenario_from_dict(raw), goal, **kwargs)
    return json.loads(json.dumps(r, default=float))


def bench_plan(goals=50, seed=0, max_corrections=2, track=True, workers=None):
    """
    SE(2) goals by planned TEC turns and ZMTEP translations, in the simulator.

    ``goals`` scenarios of the default family (:func:`random_trial_scenario`, ``seed``) each
    get a goal of :func:`random_goal`; :func:`~tecpush_ros.sim.trial.se2_trial` plans from
    the initial pose with the scenario's supports, runs each step with the sticking watch
    (the wrist camera's tracked poses with ``track``) and corrects up to ``max_corrections``
    times.  Judged on the simulator's ground truth: ``reached_rate`` within 2 deg and 2 mm
    after the corrections, ``reached_rate_open_loop`` after the first plan alone;
    ``plan_ms_p95`` over every plan made (first plans and corrections, each with the
    pusher's checks of every step); ``median_steps`` of the first plans.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from tecpush_ros.bench.families import trial_family
    from tecpush_ros.core.planning import SE2Planner
    rng = np.random.default_rng(seed)
    jobs, redrawn = [], 0
    for _ in range(int(goals)):
        raw, _ = trial_family(rng)
        sc = scenario_from_dict(raw)
        ws = sc.raw['workspace']
        planner = SE2Planner(sc.polygon, sc.feet, sc.support_weights, sc.mu_p, sc.gripper,
                             (ws['x'], ws['y']))
        goal, k = random_goal(rng, sc, planner)
        redrawn += k
        jobs.append((raw, goal.tolist(), {'max_corrections': max_corrections,
                                          'track': track, 'seed': seed}))
    workers = workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context('spawn')) as ex:
        results = list(ex.map(_plan_goal, jobs))
    wall = time.perf_counter() - t0
    rows = []
    for (raw, goal, _), r in zip(jobs, results):
        rows.append({'goal': goal, 'start': raw['object']['initial_pose'],
                     'mu_g': raw['mu_g'], 'mu_p': raw['mu_p'], 'reached': r['reached'],
                     'failed': r['failed'], 'yaw_error_deg': r['yaw_error_deg'],
                     'position_error_mm': r['position_error_mm'], 'open_loop': r['open_loop'],
                     'corrections': r['corrections'], 'steps': r['steps'], 'sim_s': r['sim_s'],
                     'plans': [{k: p[k] for k in ('label', 'plan_ms', 'weakest_margin',
                                                  'path_length')}
                               | {'steps': [(s['kind'], s['margin']) for s in p['steps']]}
                               for p in r['plans']]})
    plan_ms = [p['plan_ms'] for r in rows for p in r['plans']]
    first = [len(r['plans'][0]['steps']) for r in rows if r['plans']]
    out = {'suite': 'plan', 'goals': len(rows), 'seed': seed, 'track': track,
           'max_corrections': max_corrections, 'goals_redrawn': redrawn,
           'median_steps': float(np.median(first)) if first else None,
           'plan_ms_p95': float(np.percentile(plan_ms, 95)) if plan_ms else None,
           'plan_ms_max': float(np.max(plan_ms)) if plan_ms else None,
           'yaw_error_deg_max': max(abs(r['yaw_error_deg']) for r in rows),
           'position_error_mm_max': max(r['position_error_mm'] for r in rows),
           'median_corrections': float(np.median([r['corrections'] for r in rows])),
           'median_sim_s': float(np.median([r['sim_s'] for r in rows])),
           'wall_s': wall, 'workers': workers, 'rows': rows,
           'failures': [r for r in rows if not r['reached']]}
    put_rate(out, 'reached_rate', sum(r['reached'] for r in rows), len(rows))
    put_rate(out, 'reached_rate_open_loop',
             sum(bool(r['open_loop'] and r['open_loop']['reached']) for r in rows), len(rows))
    out['targets'] = verdicts(out, PLAN_TARGETS)
    out['pass'] = all(meets(out, k, op, b) for k, op, b in PLAN_TARGETS)
    return out


ROBUST_TARGETS = (('success_rate_robust_end_to_end', '>=', 0.98),
                  ('success_rate_robust', '>=', 0.98), ('robust_minus_point', '>=', 0.0))


def _robust_scene(job):
    """Run one ``bench robust`` scene (a process pool's job): estimate, select three ways."""
    from tecpush_ros.core.estimation import bootstrap_weights, EstimationError, Fit
    from tecpush_ros.core.mechanics import twist_about
    from tecpush_ros.core.tec import evaluate_robust, REASONS
    from tecpush_ros.sim.trial import friction_routine
    from tecpush_ros.tools.sweep import make_trial, run_trial, sim_raw
    k, raw, samples, seed, resolution, foot_speed, mu_p_factors, track, push_speed = job
    sc = scenario_from_dict(raw)
    row = {'scene': k, 'sides': sc.polygon.n, 'feet': len(sc.feet), 'mu_g': sc.mu_g,
           'mu_p': sc.mu_p, 'angle_deg': math.degrees(sc.goal_angle),
           'centre_distance': float(np.hypot(*(sc.goal_centre - sc.polygon.centroid)))}
    t0 = time.perf_counter()
    try:
        r = friction_routine(sc, track=track, methods=('qp',), push_speed=push_speed)
        est = r['estimates']['qp']
        ws = bootstrap_weights(est.points, r['pushes'], samples, seed)
    except (ValueError, EstimationError) as e:   # lost tracking, a finger off its edge
        return row | {'estimated': False, 'reason': str(e),
                      'wall_s': time.perf_counter() - t0}
    fit = Fit(est, 1.0, 'parameter', samples=ws)    # the weights as they are (sum 1)
    dists = fit.distributions()
    twist = twist_about(sc.goal_centre, math.copysign(1.0, sc.goal_angle))
    cands = evaluate_robust(sc.polygon, dists, twist, sc.mu_p, sc.gripper,
                            resolution=resolution, mu_p_factors=mu_p_factors)
    boot = evaluate_robust(sc.polygon, dists, twist, sc.mu_p, sc.gripper,
                           resolution=resolution)
    truth = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights, twist, sc.mu_p,
                                sc.gripper, resolution=resolution)
    row |= {'estimated': True, 'lost_frames': int(r['lost']),
            'com_err_mm': 1e3 * float(np.hypot(*(est.com - sc.com))),
            'com_spread_mm': fit.summary()['bootstrap']['com_spread_mm'],
            'true_achievable': int(truth.achievable.sum())}
    outcome = {}
    for which, cs, rank in (('point', cands, 'point'), ('robust', cands, 'robust'),
                            ('robust_bootstrap', boot, 'robust')):
        ranked = cs.ranked(rank)
        if not len(ranked):
            row[which] = {'success': False, 'reason': 'no achievable configuration'}
            continue
        i = int(ranked[0])
        if i not in outcome:
            t = make_trial(f'robust/{k}/{i}', str(k), sim_raw(raw), sc.goal_centre,
                           sc.goal_angle, cands, i, {i: {}}, foot_speed)
            outcome[i] = run_trial(t)
        o = outcome[i]
        row[which] = {'index': i, 'margin': float(cs.margin[i]),
                      'worst_margin': float(cs.worst_margin[i]),
                      'probability': float(cs.probability[i]),
                      'true_code': REASONS[int(truth.code[i])],
                      'true_margin': float(truth.margin[i]), 'success': o['success'],
                      'yaw_error_deg': o['yaw_error_deg'], 'slip_mm': o['slip_mm'],
                      'reason': o['reason']}
    return row | {'same_choice': row['point'].get('index') == row['robust'].get('index'),
                  'wall_s': time.perf_counter() - t0}


def summarise_robust(rows):
    """
    Return ``bench robust``'s rates from its scene rows, each with its count and interval.

    ``success_rate_<choice>``: over the objects the routine estimated (conditional);
    ``success_rate_<choice>_end_to_end``: over every object drawn (one the routine could not
    estimate is a failure of the loop), for the ``point``, ``robust`` and
    ``robust_bootstrap`` choices; ``robust_minus_point`` the conditional difference.
    """
    done = [r for r in rows if r['estimated']]
    n = max(len(done), 1)

    def mean(which, key):
        vals = [r[which][key] for r in done if key in r[which]]
        return float(np.mean(vals)) if vals else None
    out = {'estimated': len(done),
           'same_choice_rate': sum(r['same_choice'] for r in done) / n,
           'predicted_probability_point': mean('point', 'probability'),
           'predicted_probability_robust': mean('robust', 'probability'),
           'median_com_err_mm': float(np.median([r['com_err_mm'] for r in done]))
           if done else None,
           'median_com_spread_mm': float(np.median([r['com_spread_mm'] for r in done]))
           if done else None,
           'not_estimated': [r for r in rows if not r['estimated']]}
    for which in ('point', 'robust', 'robust_bootstrap'):
        k = sum(r[which]['success'] for r in done)
        put_rate(out, f'success_rate_{which}', k, len(done))
        put_rate(out, f'success_rate_{which}_end_to_end', k, len(rows))
    put_rate(out, 'estimated_rate', len(done), len(rows))
    out['robust_minus_point'] = (None if not done else
                                 out['success_rate_robust'] - out['success_rate_point'])
    return out


def bench_robust(scenes=50, samples=16, seed=0, resolution=0.005, foot_speed=0.02,
                 camera_noise=4.0, mu_p_factors=(0.5,), track=True, workers=None,
                 push_speed=0.01):
    """
    Point against robust selection from the same estimates, on the ``random`` family.

    ``scenes`` objects of :func:`~tecpush_ros.tools.sweep.random_object` (``seed``; 3-8
    sides, 3-6 feet, offset CoM, mu_g and mu_p drawn, a rotation centre inside or up to 1 m
    away, 15-120 deg), each estimated by the paper's routine in the simulator with tracking
    noise (the wrist camera's frames with colour noise ``camera_noise`` [0-255] through the
    tracker; ``track`` false: the ground truth instead) and load transfer (the feet's loads
    from pybullet's compliant contact solve, not the rigid plate the selector assumes).
    :func:`bootstrap_weights` gives ``samples`` more distributions; the selector's best
    configuration by the point estimate's margin
    (``point``), by the worst margin over the set with each distribution also at ``mu_p``
    times ``mu_p_factors`` (``robust``, the ``tec_selector``'s defaults), and over the
    bootstrap alone (``robust_bootstrap``) each run in the simulator, judged on its ground
    truth (under 5 deg and 5 mm); a choice shared by two is run once.  The estimation's
    pushes go at ``push_speed`` [m/s] (the quick variant: the estimator node's 0.02).
    ``success_rate_*`` are over the scenes the routine estimated, ``success_rate_*_end_to_end``
    over every scene drawn (one the routine could not estimate fails); ``predicted_probability_*``
    the mean predicted probability of the choices, against their success rate.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from tecpush_ros.tools.sweep import random_object
    rng = np.random.default_rng(seed)
    jobs = []
    for k in range(int(scenes)):
        raw = random_object(rng)
        raw['camera']['noise'] = float(camera_noise)
        jobs.append((k, raw, int(samples), seed, resolution, foot_speed,
                     tuple(mu_p_factors), bool(track), float(push_speed)))
    workers = workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context('spawn')) as ex:
        rows = list(ex.map(_robust_scene, jobs))
    out = {'suite': 'robust', 'scenes': len(rows), 'seed': seed, 'samples': samples,
           'camera_noise': camera_noise, 'track': bool(track), 'push_speed': float(push_speed),
           'mu_p_factors': list(mu_p_factors), **summarise_robust(rows),
           'wall_s': time.perf_counter() - t0, 'workers': workers, 'rows': rows}
    out['targets'] = verdicts(out, ROBUST_TARGETS)
    done = out['estimated']
    out['pass'] = bool(done) and all(meets(out, k, op, b) for k, op, b in ROBUST_TARGETS)
    return out


def bench_soak(**kwargs):
    """Run :func:`tecpush_ros.tools.soak.bench_soak` (100 trials, then the faults)."""
    from tecpush_ros.tools.soak import bench_soak as soak
    return soak(**kwargs)


def bench_stops(**kwargs):
    """Run :func:`tecpush_ros.tools.stops.bench_stops` (each busy node stopped 100 times)."""
    from tecpush_ros.tools.stops import bench_stops as stops
    return stops(**kwargs)


SUITES = {'tec': bench_tec, 'sim': bench_sim, 'tracker': bench_tracker,
          'transport': bench_transport, 'verdict': bench_verdict, 'pusher': bench_pusher,
          'friction': bench_friction, 'friction_noise': bench_friction_noise,
          'trial': bench_trial, 'soak': bench_soak, 'plan': bench_plan,
          'robust': bench_robust, 'stops': bench_stops}
QUICK = {'tec': {'resolution': 0.002, 'naive_samples': 200, 'repeats': 1,
                 'boundary_samples': 100},
         'sim': {'sim_seconds': 1.0, 'mu_p': (0.38,),
                 'grid': {'foot_speed': (0.01,), 'mu_g': (0.3,), 'time_step': (1 / 240,),
                          'centre': ('inside', 'far')},
                 'creep': {'fractions': (0.99,), 'hold': 0.5, 'release': 0.2,
                           'time_steps': (1 / 240,)}, 'arm_angle_deg': 15.0},
         'tracker': {'frames': 24, 'variants': ['naive', 'optimised'], 'grid_frames': 12,
                     'conditions': 'quick'},
         'verdict': {'per_class': 1},
         'pusher': {'angles_deg': (60.0,), 'push_speeds': (0.05,), 'inject_at': (0.5,)},
         'friction': {'layouts': ['offset_com'], 'push_speed': 0.02},
         'friction_noise': {'levels_mm': (0.0, 0.2), 'seeds': 1},
         'trial': {'trials': 1, 'workers': 1},
         'plan': {'goals': 1, 'max_corrections': 1, 'track': False, 'workers': 1},
         'robust': {'scenes': 1, 'samples': 4, 'track': False, 'workers': 1,
                    'push_speed': 0.02},
         'soak': {'trials': 5, 'quick': True},
         'stops': {'stops': 3},
         'transport': {'sim_seconds': 4.0}}


def main(argv=None):
    """Command-line entry point."""
    ap = argparse.ArgumentParser(description='tecpush_ros benchmarks')
    ap.add_argument('suite', choices=sorted(SUITES) + ['all'])
    ap.add_argument('--json', dest='json_path', default=None, help='write results here')
    ap.add_argument('--quick', action='store_true', help='small sizes (for tests)')
    args = ap.parse_args(argv)
    suites = sorted(SUITES) if args.suite == 'all' else [args.suite]
    results, failed = {}, []
    for name in suites:
        kwargs = QUICK.get(name, {}) if args.quick else {}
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
