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
Fidelity and speed of the simulator, measured (``bench sim`` and its quick test variant).

The object is driven along circular paths about fixed rotation centres by a stiff planar PD
wrench at its centre of mass (applied at table level, so it tips nothing), with no pusher.
From the object's own motion, per step, the table's planar friction wrench is

    W_friction = M dq / h - W_drive

(``q`` the CoM twist, ``M = diag(m, m, I_z)``): a measurement independent of the friction
model.  It is compared with the Coulomb sum over the supports (:func:`ground_resultant`) at the
object's measured twist, averaged over the steady part of each path.
"""

import math
import time

import cv2
import numpy as np
from tecpush_ros.core.geometry import se2_apply
from tecpush_ros.core.mechanics import ground_resultant
from tecpush_ros.sim.world import SimSettings, SimWorld

DEFAULT_CENTRES = ((0.03, 0.02), (-0.05, 0.0), (0.0, -0.25), (0.2, 0.1), (-0.3, -0.1),
                   (0.0, 0.5))


def _angle_deg(a, b):
    return math.degrees(abs(math.atan2(a[0] * b[1] - a[1] * b[0], a @ b)))


def drive_circle(world, centre, angle=0.3, foot_speed=0.02, settle=0.2):
    """
    Drive ``world``'s object about ``centre`` (object frame) by ``angle`` [rad].

    The fastest foot moves at ``foot_speed`` [m/s].  Returns per-step arrays over the path after
    ``settle`` of its duration: measured friction wrench ``(k, 3)`` and Coulomb sum ``(k, 3)``
    (object frame, about its origin, [N, N, N m]), and per-foot direction errors [deg] (pybullet
    friction only, else empty).
    """
    p, sc = world.p, world.sc
    h = world.settings.time_step
    c = np.asarray(centre, dtype=float)
    reach = float(np.max(np.linalg.norm(sc.feet - c, axis=1)))
    omega = math.copysign(foot_speed / reach, angle)
    steps = int(round(abs(angle / omega) / h))
    pose0 = world.object_pose()
    c_tab = se2_apply(pose0, c[None])[0]
    com0 = se2_apply(pose0, world.com[None])[0]
    m, _, iz = world.mass
    kp, kd = 3000.0, 80.0
    kpw, kdw = 6.0 * iz / 1.1e-3, 0.15 * iz / 1.1e-3
    meas, coul, foot_err = [], [], []
    weights = sc.support_weights
    for k in range(steps):
        th = omega * (k + 1) * h
        cs, sn = math.cos(th), math.sin(th)
        d = com0 - c_tab
        target = c_tab + [cs * d[0] - sn * d[1], sn * d[0] + cs * d[1]]
        v_target = omega * np.array([-(target[1] - c_tab[1]), target[0] - c_tab[0]])
        pos, q = p.getBasePositionAndOrientation(world.obj)
        v, w = p.getBaseVelocity(world.obj)
        yaw = world.object_pose()[2]
        f = kp * (target - pos[:2]) + kd * (v_target - v[:2])
        tau = kpw * (pose0[2] + th - yaw) + kdw * (omega - w[2])
        q_before = np.array([v[0], v[1], w[2]])
        p.applyExternalForce(world.obj, -1, [f[0], f[1], 0.0], [pos[0], pos[1], 0.0],
                             p.WORLD_FRAME)
        p.applyExternalTorque(world.obj, -1, [0.0, 0.0, tau], p.WORLD_FRAME)
        world.step()
        if k < settle * steps:
            continue
        q_after = world.object_twist()
        wf = world.mass * (q_after - q_before) / h - [f[0], f[1], tau]
        x, y, yaw = world.object_pose()
        cy, sy = math.cos(yaw), math.sin(yaw)
        fo = np.array([cy * wf[0] + sy * wf[1], -sy * wf[0] + cy * wf[1]])
        meas.append([fo[0], fo[1], wf[2] + world.com[0] * fo[1] - world.com[1] * fo[0]])
        # The measured twist about the object origin, in object axes.
        r = np.array([x, y]) - np.asarray(p.getBasePositionAndOrientation(world.obj)[0][:2])
        vo = q_after[:2] + q_after[2] * np.array([-r[1], r[0]])
        tw = [cy * vo[0] + sy * vo[1], -sy * vo[0] + cy * vo[1], q_after[2]]
        gr = ground_resultant(sc.feet, weights, tw)
        coul.append([gr.force[0], gr.force[1], gr.moment])
        if world.settings.friction_model == 'pybullet':
            foot_err.extend(_foot_direction_errors(world, q_after))
    return np.array(meas), np.array(coul), np.array(foot_err)


def _foot_direction_errors(world, q):
    """Angle [deg] between each sliding foot's pybullet friction force and its -velocity."""
    p = world.p
    pos = np.asarray(p.getBasePositionAndOrientation(world.obj)[0])
    out = []
    for c in p.getContactPoints(world.obj, world.table):
        f = c[10] * np.asarray(c[11]) + c[12] * np.asarray(c[13])
        r = np.asarray(c[5])[:2] - pos[:2]
        v = q[:2] + q[2] * np.array([-r[1], r[0]])
        if np.linalg.norm(v) > 1e-3 and np.linalg.norm(f[:2]) > 1e-6:
            # lateralFriction * dir is the force on body A, the object.
            out.append(_angle_deg(f[:2], -v))
    return out


def path_errors(meas, coul):
    """Force and moment error [%] and force direction error [deg] of the path means."""
    fm, fc = meas.mean(axis=0), coul.mean(axis=0)
    nf = float(np.linalg.norm(fc[:2]))
    force = 100.0 * float(np.linalg.norm(fm[:2] - fc[:2])) / nf if nf > 1e-9 else float('nan')
    moment = 100.0 * abs(fm[2] - fc[2]) / abs(fc[2]) if abs(fc[2]) > 1e-9 else float('nan')
    direction = _angle_deg(fm[:2], fc[:2]) if nf > 1e-9 else float('nan')
    return force, moment, direction


def friction_fidelity(scenario, centres=DEFAULT_CENTRES, friction_model='coulomb', angle=0.3,
                      foot_speed=0.02):
    """
    Median friction errors over circular paths about ``centres`` (object frame).

    Returns a dict: ``friction_force_err_pct``, ``friction_moment_err_pct``,
    ``friction_direction_err_deg`` (medians over paths), ``paths`` (per path), and for the
    pybullet model ``foot_direction_err_deg`` (median over feet and steps).
    """
    settings = SimSettings.from_scenario(scenario, friction_model=friction_model)
    paths, feet = [], []
    for c in centres:
        world = SimWorld(scenario, settings)
        try:
            meas, coul, foot = drive_circle(world, c, angle, foot_speed)
        finally:
            world.close()
        force, moment, direction = path_errors(meas, coul)
        paths.append({'centre': [float(v) for v in c], 'force_err_pct': force,
                      'moment_err_pct': moment, 'direction_err_deg': direction,
                      'coulomb_wrench': coul.mean(axis=0).tolist(),
                      'measured_wrench': meas.mean(axis=0).tolist()})
        feet.extend(foot.tolist())
    out = {key: float(np.nanmedian([pth[src] for pth in paths]))
           for key, src in (('friction_force_err_pct', 'force_err_pct'),
                            ('friction_moment_err_pct', 'moment_err_pct'),
                            ('friction_direction_err_deg', 'direction_err_deg'))}
    out['paths'] = paths
    if feet:
        out['foot_direction_err_deg'] = float(np.median(feet))
    return out


def speed(scenario, seconds=3.0, render=True, rate=16.7, threads=1):
    """
    Time the world while the fingers push the object: sim seconds per wall second.

    Returns ``(real_time_factor, render_ms_median)``; ``threads`` caps OpenCV's threads
    (one core by default).
    """
    cv2.setNumThreads(int(threads))
    world = SimWorld(scenario)
    try:
        x0, y0, _ = world.object_pose()
        xs = x0 + float(scenario.polygon.vertices[:, 0].min()) - 0.015
        world.command_stroke(0.08)
        world.command_tcp(xs, y0, 0.1, 0.0)
        world.step(int(0.5 / world.settings.time_step))
        world.command_tcp(xs, y0, 0.015, 0.0)
        world.step(int(0.5 / world.settings.time_step))
        h = world.settings.time_step
        n = int(round(seconds / h))
        next_frame, renders = 0.0, []
        t0 = time.perf_counter()
        for k in range(n):
            world.command_tcp(xs + 0.02 * (k + 1) * h, y0, 0.015, 0.0)
            world.step()
            if render and world.time >= next_frame:
                t1 = time.perf_counter()
                world.render()
                renders.append(1000.0 * (time.perf_counter() - t1))
                next_frame += 1.0 / rate
        wall = time.perf_counter() - t0
    finally:
        world.close()
    return n * h / wall, (float(np.median(renders)) if renders else float('nan'))
