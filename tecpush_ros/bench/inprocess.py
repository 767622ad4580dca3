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
One simulated TEC trial, judged by the paper's criteria, and the selector's verdict against it.

:func:`tec_trial` puts the open gripper beside the object, closes in on the two contacts of a
configuration, turns the TCP about the rotation centre (:func:`~tecpush_ros.core.paths.
circular_path`) and reports the final orientation error and the largest finger slip that the
simulator measured (success: under 5 deg and 5 mm, paper IV).  :func:`verdict_agreement`
compares the selector's achievable / not achievable with such trials.
"""

import math
import time

import numpy as np
from tecpush_ros.bench.observer import tracked_observer
from tecpush_ros.bench.timing import add_phase_times
from tecpush_ros.core.execution import MotionRun
from tecpush_ros.core.geometry import se2_apply, se2_compose, wrap_angle
from tecpush_ros.core.mechanics import twist_about
from tecpush_ros.core.motions import plan_motion, run_se2_steps
from tecpush_ros.core.paths import circular_path, rotate_pose
from tecpush_ros.core.pusher import (check_plan, MotionOptions, object_in_gripper,
                                     path_deviation, PlanLimits, PlanRefused, StickingWatch)
from tecpush_ros.core.tec import ACHIEVABLE, evaluate_candidates, NOT_STICKING
from tecpush_ros.core.tracking import reacquired_summary
from tecpush_ros.sim.engines import make_world
from tecpush_ros.sim.world import SetpointRefused, SimWorld

YAW_TOL_DEG = 5.0
SLIP_TOL_MM = 5.0


def tec_trial(world, config, stroke, centre, angle, foot_speed=0.02, standoff=0.01,
              z=MotionOptions.push_height, record=None, record_period=1.0 / 16.7):
    """
    Run one TEC push in ``world`` (at its initial state) and judge it.

    :param config: :class:`~tecpush_ros.core.tec.TecConfig` (object frame).
    :param stroke: gripper stroke [m] of the configuration.
    :param centre: ``(2,)`` rotation centre [m], object frame at the start.
    :param angle: rotation [rad]; ``foot_speed`` [m/s] of the support farthest from the centre.
    :param standoff: distance [m] from which the fingers close in on the contacts.
    :param z: fingertip height [m] while pushing (the pusher's ``motion.push_height``).
    :param record: a list that gets, every ``record_period`` [s] of sim time while pushing,
        ``(t [s], object pose (x, y, yaw), commanded TCP (x, y, z, yaw), stroke [m])``.
    :returns: dict with ``success``, ``yaw_error_deg``, ``slip_mm``, ``reason``.
    """
    sc, h = world.sc, world.settings.time_step
    g = sc.gripper
    pose0 = world.object_pose()
    tcp = g.tcp_pose(config.cp1, config.n1, config.cp2, config.n2)
    out = np.asarray(-(np.asarray(config.n1) + config.n2), dtype=float)
    out /= np.linalg.norm(out)
    start = se2_compose(pose0, (tcp[0] + standoff * out[0], tcp[1] + standoff * out[1], tcp[2]))
    contact = se2_compose(pose0, tcp)
    c_tab = se2_apply(pose0, np.asarray(centre, dtype=float)[None])[0]
    reach = float(np.max(np.linalg.norm(sc.feet - np.asarray(centre, dtype=float), axis=1)))
    result = {'success': False, 'yaw_error_deg': None, 'slip_mm': None, 'reason': ''}
    try:
        world.place_gripper(start[0], start[1], z, start[2], stroke)
        world.step(int(0.1 / h))
        n = int(math.ceil(standoff / 0.01 / h))
        for k in range(1, n + 1):    # close in at 1 cm/s
            p = np.asarray(start) + (np.asarray(contact) - start) * min(1.0, k / n)
            world.command_tcp(p[0], p[1], z, p[2])
            world.step()
        slip, next_rec = 0.0, world.time
        for p in circular_path(contact, c_tab, angle, foot_speed, h, reach):
            world.command_tcp(p[0], p[1], z, p[2])
            world.step()
            slip = max(slip, world.slip())
            if record is not None and world.time + 1e-9 >= next_rec:
                next_rec += record_period
                record.append((world.time, tuple(world.object_pose()), (p[0], p[1], z, p[2]),
                               stroke))
        world.step(int(0.2 / h))
    except SetpointRefused as e:
        result['reason'] = f'path leaves the workspace: {e}'
        return result
    err = math.degrees(wrap_angle(world.object_pose()[2] - (pose0[2] + angle)))
    result.update(yaw_error_deg=err, slip_mm=1e3 * slip)
    result['success'] = bool(abs(err) < YAW_TOL_DEG and 1e3 * slip < SLIP_TOL_MM)
    if not result['success']:
        result['reason'] = 'orientation error' if abs(err) >= YAW_TOL_DEG else 'slip'
    return result


def execute_plan(world, plan, watch=None, observe_period=0.06, observe=None, opts=None,
                 events=(), record=None, answer_start=None):
    """
    Stream a :class:`~tecpush_ros.core.pusher.MotionPlan` into ``world``, as the node does.

    The executor is the ``pusher`` node's own (:class:`~tecpush_ros.core.execution.
    MotionRun`) on this loop's clock: every physics step ticks it for the TCP and stroke at
    that time, every observation goes to its watch.  Every ``observe_period`` [s]
    ``observe(world)`` gives the object's pose (default the ground truth; ``None`` for a
    lost frame); during the push (and the hold after it) a
    :class:`~tecpush_ros.core.pusher.StickingWatch` (``watch``) compares it, with the measured
    TCP, to a sticking object's; when it fires (slip, or tracking lost), the motion stops and
    :func:`~tecpush_ros.core.pusher.plan_abort` takes the gripper out.  ``events`` are
    ``(t, fn)`` pairs: ``fn(world)`` runs once at plan time ``t`` [s] (a fault to inject).
    ``record`` (a list) gets ``(t, observed pose or None, finger axes (2, 2), the wrist
    sensor's planar force (2,) [N], TCP frame, untared)`` at every observation in that
    window, watched or not.  With ``answer_start`` (the tracked object pose the motion was
    planned from) ``answer`` is the pusher node's answer of the motion
    (:meth:`~tecpush_ros.core.execution.MotionRun.result`, the end pose observed after it).

    :returns: dict ``completed``, ``reason``, ``failed_phase``, ``abort_time`` [s],
        ``slip_mm`` (the simulator's finger slip, largest), ``path_rms_mm`` and
        ``path_max_mm`` (the object's origin from the path a sticking object takes, push
        phase; a distance from the curve, whatever the arm's delay), ``truth_slip_mm`` and
        ``truth_slip_deg`` (the watch's measure on the ground truth, largest),
        ``truth_exceeded_time`` [s] (when that first passed the watch's bounds), ``lost``
        (frames ``observe`` lost while watched), ``start_pose``, ``end_pose``, ``duration``,
        ``phase_s`` (simulated seconds in each phase of the motion, ``settle`` the 0.2 s after),
        ``sim_wall_s`` (wall time in the world's steps and ``observe``: without this loop's).
    """
    h = world.settings.time_step
    phase_s = {}
    observe = observe or (lambda w: w.object_pose())
    push = plan.phase_times('push')
    watched = plan.watched_times()
    events = sorted(events, key=lambda e: e[0])
    out = {'completed': True, 'reason': '', 'failed_phase': None, 'abort_time': None,
           'truth_exceeded_time': None, 'lost': 0}
    start_pose = world.object_pose()
    t, next_obs, positions, slip, ref, at_contact = 0.0, 0.0, [], 0.0, None, None
    truth = [0.0, 0.0]
    arm_err = []
    sim_wall, clock = 0.0, time.perf_counter
    # the pusher node's own executor, on this loop's clock (plan time from 0)
    run = MotionRun(plan, 0.0, watch, world.sc.gripper, opts)
    while not run.done:
        while events and events[0][0] <= t:
            events.pop(0)[1](world)
        sp = run.tick(t)
        if sp is not None:      # a tick that stops gives no setpoint, as the node's
            world.command_tcp(*sp.tcp)
            world.command_stroke(sp.stroke)
            phase_s[sp.phase] = phase_s.get(sp.phase, 0.0) + h
        c0 = clock()
        world.step()
        sim_wall += clock() - c0
        t += h
        slip = max(slip, world.slip())
        if run.active is plan and push and watched[0] <= t <= watched[1]:
            x, y, _, yaw = world.tcp_pose()
            g = np.asarray(object_in_gripper((x, y, yaw), world.object_pose()))
            if ref is None:
                at_contact = world.object_pose()
                ref = g
            positions.append(world.object_pose()[:2])
            if world.panda is not None:   # the hand (pybullet's state) against the arm's target
                d = np.subtract(world.tcp_pose(), world.tcp_target())
                arm_err.append((float(np.linalg.norm(d[:3])), abs(float(wrap_angle(d[3])))))
            truth = [max(truth[0], float(np.hypot(*(g[:2] - ref[:2])))),
                     max(truth[1], abs(float(wrap_angle(g[2] - ref[2]))))]
            if out['truth_exceeded_time'] is None and watch is not None and (
                    truth[0] > watch.abort_position or truth[1] > watch.abort_yaw):
                out['truth_exceeded_time'] = t
            if (watch is not None or record is not None) and t + 1e-9 >= next_obs:
                next_obs = t + observe_period
                c0 = clock()
                pose = observe(world)
                sim_wall += clock() - c0
                if pose is None:
                    out['lost'] += 1
                if record is not None:
                    record.append((t, pose, world.finger_centres(), world.sensed_wrench()[:2]))
                if pose is not None:
                    run.observe(t, (x, y, yaw), pose, t)
    if run.abort_reason is not None:
        out.update(completed=False, reason=run.abort_reason, failed_phase=run.failed_phase,
                   abort_time=run.abort_time)
    world.step(int(0.2 / h))
    phase_s['settle'] = phase_s.get('settle', 0.0) + int(0.2 / h) * h
    out['phase_s'] = phase_s
    if answer_start is not None:
        out['answer'] = run.result(answer_start, observe(world))
    e = path_deviation(plan, positions, at_contact) if positions else np.zeros(1)
    out.update(slip_mm=1e3 * slip, path_rms_mm=1e3 * float(np.sqrt(np.mean(e ** 2))),
               path_max_mm=1e3 * float(e.max()), truth_slip_mm=1e3 * truth[0],
               truth_slip_deg=math.degrees(truth[1]), start_pose=list(start_pose),
               end_pose=list(world.object_pose()), duration=t, sim_wall_s=sim_wall)
    if arm_err:
        a = np.array(arm_err)
        out.update(arm_tcp_err_mm_p95=1e3 * float(np.percentile(a[:, 0], 95)),
                   arm_tcp_err_deg_p95=math.degrees(float(np.percentile(a[:, 1], 95))))
    return out


def pusher_trial(scenario, angle=None, push_speed=0.02, track=True, inject_at=None,
                 settings=None, resolution=0.005, observer=None):
    """
    Select, plan and run one TEC push of the default goal as the nodes do, judged on the truth.

    The configuration is the selector's best for ``scenario``'s rotation centre and ``angle``
    [rad] (default the scenario's); the plan is the pusher node's (:func:`~tecpush_ros.core.
    motions.plan_motion`), checked against the workspace; the watch sees the tracked pose at
    16.7 Hz (``track``) or the ground truth.  ``inject_at`` (a fraction of the push) drops both
    fingers' friction to zero and shoves the object off both fingers (3.5 N for 0.1 s) there:
    an injected slip.

    ``observer(world)`` (optional) makes the ``observe`` of :func:`execute_plan` instead.

    :returns: the :func:`execute_plan` dict plus ``yaw_error_deg`` and ``position_error_mm``
        (final pose against the goal, ground truth), ``plan_ms``, ``config``, ``wall_s``
        (the plan's execution); with an arm ``arm_tcp_err_mm_p95`` / ``arm_tcp_err_deg_p95``
        (the hand's pose against the arm's target during the push).
    """
    sc = scenario
    angle = sc.goal_angle if angle is None else float(angle)
    cands = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights,
                                twist_about(sc.goal_centre, math.copysign(1.0, angle)), sc.mu_p,
                                sc.gripper, resolution=resolution)
    ranked = cands.ranked()
    if not len(ranked):
        raise ValueError('no achievable configuration')
    i = int(ranked[0])
    world = SimWorld(sc, settings)
    try:
        x, y, z, yaw = world.tcp_pose()
        pose0 = world.object_pose()
        ws = sc.raw['workspace']
        limits = PlanLimits((tuple(ws['x']), tuple(ws['y']), tuple(ws['z'])), sc.gripper,
                            world.settings.max_speed, world.settings.max_angular_speed,
                            world.reach)     # the arm's reach, where the scenario has one
        opts = MotionOptions(push_speed=push_speed)
        t0 = time.perf_counter()
        plan, _ = plan_motion('tec', None, (x, y, z, yaw), world.stroke(), pose0, sc.polygon,
                              sc.feet, sc.support_weights, sc.gripper, opts,
                              lambda p: check_plan(p, limits, sc.polygon.transformed(pose0),
                                                   sc.height),
                              (cands.config(i), float(cands.stroke[i])), (sc.goal_centre, angle))
        plan_ms = 1e3 * (time.perf_counter() - t0)
        events = []
        if inject_at is not None:
            p0, p1 = plan.phase_times('push')

            def slip_fault(w):
                for j in (0, 1):
                    w.p.changeDynamics(w.hand, j, lateralFriction=0.0)
                R = w.object_matrix()[:2, :2]
                away = R @ (cands.n1[i] + cands.n2[i])
                away = np.r_[3.5 * away / np.linalg.norm(away), 0.0]
                for _ in range(int(0.1 / w.settings.time_step)):   # shoved off both fingers
                    w.apply_external_wrench(away, w.object_matrix()[:3, 3])
                    w.step()
            events.append((p0 + inject_at * (p1 - p0), slip_fault))
        observe = observer(world) if observer else tracked_observer(world) if track else None
        t1 = time.perf_counter()
        r = execute_plan(world, plan, StickingWatch(), 1.0 / 16.7, observe, opts, events)
        r['wall_s'] = time.perf_counter() - t1
        r['inject_time'] = events[0][0] if events else None
    finally:
        world.close()
    goal = rotate_pose(pose0, se2_apply(pose0, np.asarray(sc.goal_centre)[None])[0], angle)
    r.update(yaw_error_deg=math.degrees(wrap_angle(r['end_pose'][2] - goal[2])),
             position_error_mm=1e3 * math.hypot(r['end_pose'][0] - goal[0],
                                                r['end_pose'][1] - goal[1]),
             plan_ms=plan_ms, config=int(i), angle=angle, push_speed=push_speed)
    return r


def _stroke(world):
    """Return the measured stroke within the gripper's range (as the pusher node takes it)."""
    g = world.sc.gripper
    return min(max(world.stroke(), g.effective_min_stroke), g.max_stroke)


def se2_trial(scenario, goal, max_corrections=0, yaw_tolerance=math.radians(0.3),
              position_tolerance=7e-4, supports=None, push_speed=0.02, track=False,
              settings=None, planner_options=None, seed=0, disturb=None):
    """
    Put ``scenario``'s object at the SE(2) ``goal`` ``(3,)`` by planned steps, as ``reorient``.

    From the object's initial pose, :class:`~tecpush_ros.core.planning.SE2Planner` (the true
    supports, or ``supports`` ``(points (n, 2), weights (n,))``; ``planner_options`` go to it)
    plans the steps, each checked as the pusher checks them
    (:func:`~tecpush_ros.core.planning.check_motions`); every step's motion is planned from
    the object's observed pose and run with the sticking watch (:func:`execute_plan`).  Then,
    while the observed pose misses the goal by more than ``yaw_tolerance`` [rad] or
    ``position_tolerance`` [m] and corrections are left (``max_corrections``), a correction is
    planned from there the same way.  Observed: the ground truth, or with ``track`` the
    wrist camera's tracked pose (:func:`tracked_observer`); judged on the ground truth.
    ``disturb(world)`` (optional) runs once after the first plan: an injected error;
    ``seed`` the world's (its sensors' noise and bias).

    :returns: dict ``reached`` (the final truth within 2 deg and 2 mm, ``bench plan``'s test),
        ``yaw_error_deg``, ``position_error_mm`` (truth), ``open_loop`` (the same after the
        first plan), ``plans`` (each :meth:`~tecpush_ros.core.planning.SE2Plan.as_dict` with
        ``plan_ms`` and its steps' outcomes), ``corrections``, ``steps``, ``sim_s``,
        ``failed`` (why a plan or step failed, or ``None``).
    """
    from tecpush_ros.core.planning import check_motions, goal_error, SE2Planner
    sc = scenario
    points, weights = (sc.feet, sc.support_weights) if supports is None else supports
    ws = sc.raw['workspace']
    goal = np.asarray(goal, float)
    planner = SE2Planner(sc.polygon, points, weights, sc.mu_p, sc.gripper,
                         (tuple(ws['x']), tuple(ws['y'])), **(planner_options or {}))
    world = SimWorld(sc, settings, seed)
    out = {'reached': False, 'plans': [], 'corrections': 0, 'steps': 0, 'failed': None,
           'open_loop': None}
    try:
        limits = PlanLimits((tuple(ws['x']), tuple(ws['y']), tuple(ws['z'])), sc.gripper,
                            world.settings.max_speed, world.settings.max_angular_speed,
                            world.reach)
        opts = MotionOptions(push_speed=push_speed)
        observe = tracked_observer(world) if track else (lambda w: w.object_pose())
        for attempt in range(int(max_corrections) + 1):
            pose = observe(world)
            if pose is None:
                out['failed'] = 'tracking lost before planning'
                break
            yaw, pos = goal_error(pose, goal)
            if attempt and abs(yaw) <= yaw_tolerance and pos <= position_tolerance:
                break
            out['corrections'] = attempt
            x, y, z, yaw_t = world.tcp_pose()
            tcp, stroke = (x, y, z, yaw_t), _stroke(world)
            t0 = time.perf_counter()
            try:
                plan = planner.plan(pose, goal, lambda p: check_motions(
                    p, tcp, stroke, sc.polygon, sc.height, sc.gripper, opts, limits))
            except PlanRefused as e:
                out['failed'] = f'plan {attempt + 1}: {e}'
                break
            record = plan.as_dict()
            record.update(plan_ms=1e3 * (time.perf_counter() - t0), outcomes=[])
            out['plans'].append(record)

            def run_step(k, step):     # each step from the pose now, as the pusher's go_to
                now = observe(world)
                if now is None:
                    return {'success': False, 'failed_step': 'plan', 'reason': 'tracking lost'}
                x, y, z, yaw_t = world.tcp_pose()
                try:
                    motion, _ = plan_motion('step', None, (x, y, z, yaw_t), _stroke(world), now,
                                            sc.polygon, points, weights, sc.gripper, opts,
                                            lambda m, now=now: check_plan(
                                                m, limits, sc.polygon.transformed(now),
                                                sc.height), step=step)
                except PlanRefused as e:
                    return {'success': False, 'failed_step': 'plan', 'reason': str(e)}
                r = execute_plan(world, motion, StickingWatch(), 1.0 / 16.7,
                                 observe if track else None, opts)
                out['steps'] += 1
                record['outcomes'].append({k2: r[k2] for k2 in (
                    'completed', 'reason', 'slip_mm', 'path_rms_mm', 'end_pose')})
                return {'success': r['completed'], 'failed_step': 'motion',
                        'reason': r['reason'], 'slip_mm': r.get('slip_mm')}
            res = run_se2_steps(plan, run_step)
            if not res['success']:
                out['failed'] = f'plan {attempt + 1} {res["failed_step"]}: {res["reason"]}'
            if out['failed']:
                break
            if attempt == 0 and disturb is not None:
                disturb(world)
            if attempt == 0:
                y0, p0 = goal_error(world.object_pose(), goal)
                out['open_loop'] = {'yaw_error_deg': math.degrees(y0),
                                    'position_error_mm': 1e3 * p0,
                                    'reached': abs(math.degrees(y0)) <= 2.0 and 1e3 * p0 <= 2.0}
        out['sim_s'] = world.time
        yaw, pos = goal_error(world.object_pose(), goal)
    finally:
        world.close()
    out.update(yaw_error_deg=math.degrees(yaw), position_error_mm=1e3 * pos)
    # judged where the object is (a correction refused after a good plan is no miss)
    out['reached'] = bool(abs(out['yaw_error_deg']) <= 2.0 and out['position_error_mm'] <= 2.0)
    return out


def friction_routine(scenario, n_pushes=8, distance=0.05, push_speed=0.01, track=True,
                     settings=None, grid=15, methods=('qp', 'lp')):
    """
    Run the paper's estimation routine in the simulator: ``n_pushes`` single pushes, a fit.

    One after another on the same object, each of ``distance`` [m] along the inward normal at
    a site of :func:`~tecpush_ros.core.estimation.estimation_sites` (a spare for each push
    that slides off its edge: :func:`estimation_pushes`), planned from the
    tracked pose (``track``: the wrist camera and the tracker at 16.7 Hz; else the ground truth)
    as the pusher plans ``push_straight``.  The tracked poses during each push and
    the pushing finger's measured axis give the :class:`~tecpush_ros.core.estimation.Push`;
    :func:`~tecpush_ros.core.estimation.estimate_weights` fits a ``grid x grid`` set of
    hypothesised supports by each of ``methods``.

    The pushes' forces are the wrist force-torque sensor's (:meth:`~tecpush_ros.sim.world.
    SimWorld.sensed_wrench`: noise, bias and rate of the scenario's ``force_sensor``), tared
    first on 0.5 s of readings with nothing touching the tool, as the estimator node does.

    :returns: dict ``estimates`` (method: :class:`~tecpush_ros.core.estimation.Estimate`),
        ``pushes``, ``lost`` (frames), ``loads`` (the feet's normal loads at rest [N], from
        pybullet's contact solve), ``force_tare`` ``(2,)`` [N], ``force_sensor`` (its model),
        ``force_bias`` (the sensor's true bias, for the judge), ``wall_s``.
    """
    from tecpush_ros.core.estimation import estimate_weights, force_scale, support_grid

    sc = scenario
    t_start = time.perf_counter()
    world = SimWorld(sc, settings)
    loads = world.foot_loads()      # at rest, as pybullet's contact solve gives them
    # the wrist sensor tared as the estimator node tares it: its mean over 0.5 s, nothing
    # touching the tool
    tare = tare_wrist_sensor(world)
    try:
        observe = tracked_observer(world) if track else (lambda w: w.object_pose())
        ws = sc.raw['workspace']
        limits = PlanLimits((tuple(ws['x']), tuple(ws['y']), tuple(ws['z'])), sc.gripper,
                            world.settings.max_speed, world.settings.max_angular_speed,
                            world.reach)     # the arm's reach, where the scenario has one
        opts = MotionOptions(push_speed=push_speed)
        log = []
        pushes, lost = estimation_pushes(world, observe, sc.polygon, sc.gripper, opts, limits,
                                         tare, n_pushes, distance, height=sc.height, log=log)
    finally:
        world.close()
    points = support_grid(sc.polygon, grid)
    estimates = {m: estimate_weights(points, pushes, m) for m in methods}
    scale = force_scale(estimates[methods[0]], pushes)
    return {'estimates': estimates, 'pushes': pushes, 'lost': lost, 'loads': loads,
            'push_log': log, 'force_tare': tare, 'force_sensor': world.force_sensor.model,
            'force_bias': world.force_sensor.bias[:2].copy(),
            'scale': None if scale is None else scale[0],
            'scale_misfit': None if scale is None else scale[1],
            'wall_s': time.perf_counter() - t_start}


def tare_wrist_sensor(world, window=0.5):
    """
    Tare the wrist sensor as the estimator node does: its mean over ``window`` [s], tool free.

    The world steps through the window at the sensor's rate; returns the planar tare ``(2,)``
    [N] (:func:`~tecpush_ros.core.estimation.force_tare`).
    """
    from tecpush_ros.core.estimation import force_tare
    free = []
    rate = world.force_sensor.model.rate
    for _ in range(max(3, int(window * rate))):
        world.step(max(1, int(round(1.0 / (rate * world.settings.time_step)))))
        free.append((world.time, *world.sensed_wrench()[:2]))
    return force_tare(free, world.time, window)


def estimation_pushes(world, observe, polygon, gripper, opts, limits, tare, n_pushes=8,
                      distance=0.05, edge_margin=0.005, height=None, yaw_reference=0.0,
                      reacquire_s=2.0, log=None, phase_s=None):
    """
    Push the object ``n_pushes`` times as the estimator has the pusher do; ``(pushes, lost)``.

    Each push is ``distance`` [m] along the inward normal at a site of
    :func:`~tecpush_ros.core.estimation.estimation_sites` (the finger ``edge_margin`` [m] clear
    of the ends of its edge), planned from the observed pose by the pusher node's
    :func:`~tecpush_ros.core.motions.plan_motion` (the front finger keeping the TCP's yaw
    within 90 deg of ``yaw_reference`` [rad]) and checked against ``limits``.  The observed
    poses during each push and the pushing finger's measured axis give the
    :class:`~tecpush_ros.core.estimation.Push`, the wrist sensor's planar force less ``tare``
    (N) its force; ``lost`` counts the frames ``observe`` lost.  A push whose contact came off
    its edge (:func:`~tecpush_ros.core.estimation.check_contact`) or whose plan is refused is
    discarded and a spare site pushed instead: the node's loop,
    :func:`~tecpush_ros.core.routine.run_pushes` (whose queue's ``log`` goes into ``log``, a
    list); with no pose between pushes the world runs on, observed at 16.7 Hz, up to
    ``reacquire_s`` [s] (the pusher's ``watch.pose_wait``) for the tracker to find it again,
    the same site asked for three times more, the tracker made to reacquire the object from
    the current view before each (``observe.reacquire``, a :class:`TrackedObserver`'s), before
    the object is given up for lost.
    ``phase_s`` (a dict) adds up the simulated seconds of each motion phase
    (:func:`execute_plan`), ``wait`` the time waited for a pose.
    """
    from tecpush_ros.core.estimation import (contacts_from_fingers, estimation_sites,
                                             EstimationError, force_magnitudes, Push,
                                             pushing_finger)
    from tecpush_ros.core.routine import PushRefused, run_pushes
    period = 1.0 / 16.7
    lost = 0

    def push(i, cp, n, edge):
        nonlocal lost
        pose, waited = observe(world), 0.0
        while pose is None and waited < reacquire_s:     # the pusher's watch.pose_wait
            n_steps = max(1, int(round(period / world.settings.time_step)))
            world.step(n_steps)
            waited += period
            if phase_s is not None:
                phase_s['wait'] = phase_s.get('wait', 0.0) + n_steps * world.settings.time_step
            lost += 1
            pose = observe(world)
        if pose is None:
            raise PushRefused(f'push {i + 1}: no object/pose within {reacquire_s:.1f} s',
                              no_pose=True)
        x, y, z, yaw = world.tcp_pose()
        try:
            # the estimator's request to the pusher's push_straight, planned as the node does
            request = {'straight.contact_point': cp, 'straight.distance': distance,
                       'arm.base': (0.0, 0.0, yaw_reference)}
            plan, planned = plan_motion('straight', request.__getitem__, (x, y, z, yaw),
                                        world.stroke(), pose, polygon, None, None, gripper,
                                        opts, lambda p, pose=pose: check_plan(
                                            p, limits, polygon.transformed(pose), height))
        except PlanRefused as e:
            raise PushRefused(f'plan refused: {e}') from e
        rec = []
        r = execute_plan(world, plan, None, period, observe, opts, record=rec)
        lost += r['lost']
        if phase_s is not None:
            add_phase_times(phase_s, r['phase_s'])
        seen = [(t, p, f, m) for t, p, f, m in rec if p is not None]
        if len(seen) < 5:
            raise EstimationError(f'only {len(seen)} poses during the push')
        t, poses, both, force = (np.array([e[i] for e in seen]) for i in range(4))
        fingers = both[:, pushing_finger(poses[:, :2], both)]   # the front one
        contacts = contacts_from_fingers(poses, fingers, n, gripper.finger_radius)
        force = force_magnitudes(np.c_[t, force], tare)[:, 1]
        return Push(t, poses, contacts, n, force, edge, planned['distance']), None

    sites = estimation_sites(polygon, n_pushes, gripper.finger_radius, edge_margin)
    again = getattr(observe, 'reacquire', None)      # a TrackedObserver's: the node's
    pushes, queue = run_pushes(sites, push, distance, reacquire=None if again is None else (
        lambda: reacquired_summary(again(world))))
    if log is not None:
        log.extend(queue.log)
    return pushes, lost


def verdict_agreement(scenario, per_class=6, resolution=0.01, foot_speed=0.02, seed=0,
                      settings=None, engine='pybullet'):
    """
    Compare the selector's verdict with simulated trials on ``scenario``'s goal.

    ``engine`` judges (:func:`~tecpush_ros.sim.engines.make_world`).

    ``per_class`` candidates are drawn (seeded) from the achievable ones and as many from those
    the gripper can reach but that fail the sticking test; each is run by :func:`tec_trial`.
    Returns ``agreement`` (fraction of trials whose outcome matches the verdict),
    ``achievable_success_rate``, ``not_sticking_failure_rate`` and ``trials``.
    """
    sc = scenario
    cands = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights, sc.goal_twist(), sc.mu_p,
                                sc.gripper, resolution=resolution)
    rng = np.random.default_rng(seed)
    trials = []
    for code in (ACHIEVABLE, NOT_STICKING):
        idx = np.flatnonzero(cands.code == code)
        pick = rng.choice(idx, size=min(per_class, len(idx)), replace=False) if len(idx) else []
        for i in pick:
            world = make_world(sc, engine, settings)
            try:
                r = tec_trial(world, cands.config(int(i)), float(cands.stroke[i]),
                              sc.goal_centre, sc.goal_angle, foot_speed)
            finally:
                world.close()
            r.update(index=int(i), verdict='achievable' if code == ACHIEVABLE else 'not_sticking',
                     margin=float(cands.margin[i]))
            r['agrees'] = r['success'] == (code == ACHIEVABLE)
            trials.append(r)
    ach = [t for t in trials if t['verdict'] == 'achievable']
    bad = [t for t in trials if t['verdict'] == 'not_sticking']
    return {'agreement': float(np.mean([t['agrees'] for t in trials])),
            'achievable_success_rate': float(np.mean([t['success'] for t in ach])) if ach
            else None,
            'not_sticking_failure_rate': float(np.mean([not t['success'] for t in bad])) if bad
            else None, 'trials': trials}
