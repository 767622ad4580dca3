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
Fidelity and speed of the simulator, measured on signals the friction code does not compute.

``bench sim`` and the quick test variants call these.  Every measure compares what pybullet
integrated and reported with an independent expectation:

- :func:`drive_circle` turns the object about a fixed rotation centre, driven either by an
  external planar wrench at table level (known) or by the gripper holding it (its contact forces
  as pybullet reports them).  The table's friction over the path is the object's momentum change
  less the drive, ``W = M dq / h - W_drive`` (``q`` the CoM twist pybullet integrated,
  ``M = diag(m, m, I_z)``), against the Coulomb sum over the feet (:func:`ground_resultant`) at
  the twist pybullet ends each step with and the normal loads pybullet's contact solve gave the
  feet.  :func:`friction_grid` reports the worst case over drives, speeds, ``mu_g``, time steps
  and rotation centres.
- :func:`step_load_creep`: displacement under step loads below the friction limit, and after
  they are released (Coulomb: none).
- :func:`finger_slip_onset`: the angle to the contact normal at which a finger pushed against a
  fixed object starts to slide, against Coulomb's ``atan(mu_p)``.
- :func:`collision_gap_errors`: distance pybullet reports between a finger and the object at
  known gaps.
"""

import copy
import math
import time

import cv2
import numpy as np
from scipy.optimize import minimize
from tecpush_ros.core.geometry import se2_apply
from tecpush_ros.core.mechanics import ground_resultant
from tecpush_ros.core.paths import rotate_pose
from tecpush_ros.core.scenario import scenario_from_dict
from tecpush_ros.sim.world import SimSettings, SimWorld

#: Rotation centres (object frame) by where they are relative to a footprint ``(lo, hi)``.
CENTRE_KINDS = ('inside', 'edge', 'far')
GRID = {'drive': ('external', 'fingers'), 'foot_speed': (0.002, 0.01, 0.05),
        'mu_g': (0.1, 0.3, 0.8), 'time_step': (1.0 / 1000.0, 1.0 / 240.0),
        'centre': CENTRE_KINDS}


def _angle_deg(a, b):
    return math.degrees(abs(math.atan2(a[0] * b[1] - a[1] * b[0], a @ b)))


def centre_of_kind(scenario, kind):
    """
    Return a rotation centre ``(2,)`` [m], object frame, inside, on the edge of or far out.

    ``kind`` is ``inside`` (between the centroid and the first foot), ``edge`` (the midpoint of
    the first edge) or ``far`` (three footprint diameters out along -y).
    """
    v = scenario.polygon.vertices
    c = scenario.polygon.centroid
    if kind == 'inside':
        return c + 0.4 * (scenario.feet[0] - c)
    if kind == 'edge':
        return 0.5 * (v[0] + v[1])
    if kind == 'far':
        d = float(np.max(np.linalg.norm(v - c, axis=1)))
        return c + [0.0, -6.0 * d]
    raise ValueError(f'centre kind must be one of {CENTRE_KINDS}, not {kind!r}')


def fidelity_scenario(scenario, mu_g=None, stroke_room=0.06):
    """
    Return the scenario with ``mu_g`` replaced and a gripper that can take the object.

    The gripper opens ``stroke_room`` [m] wider than the object's bounding box, so that it can
    take the object by two opposite faces; the workspace is unbounded.
    """
    raw = copy.deepcopy(scenario.raw)
    if mu_g is not None:
        raw['mu_g'] = float(mu_g)
    ext = scenario.polygon.vertices.max(axis=0) - scenario.polygon.vertices.min(axis=0)
    raw['gripper']['max_stroke'] = float(max(raw['gripper']['max_stroke'],
                                             ext.max() + stroke_room))
    raw['workspace'] = {'x': [-5.0, 5.0], 'y': [-5.0, 5.0],
                        'z': (raw.get('workspace') or {}).get('z', [0.002, 0.5])}
    return scenario_from_dict(raw, scenario.name)


def _object_wrench(world, W, com_xy):
    """Convert a table-axes wrench about the CoM to object axes about the object origin."""
    x, y, yaw = world.object_pose()
    c, s = math.cos(yaw), math.sin(yaw)
    f = np.array([c * W[0] + s * W[1], -s * W[0] + c * W[1]])
    r = np.array([x, y]) - com_xy          # origin relative to the CoM, table axes
    m = W[2] - (r[0] * W[1] - r[1] * W[0])
    return np.array([f[0], f[1], m])


def _object_twist(world, q):
    """Convert a CoM twist (table axes) to the twist of the object origin, object axes."""
    x, y, yaw = world.object_pose()
    com = np.asarray(world.p.getBasePositionAndOrientation(world.obj)[0][:2])
    r = np.array([x, y]) - com
    v = q[:2] + q[2] * np.array([-r[1], r[0]])
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1], q[2]])


def _grasp(world):
    """Close the gripper on the object's two faces across y; return the TCP pose."""
    x0, y0, yaw0 = world.object_pose()
    lo, hi = world.sc.polygon.vertices.min(axis=0), world.sc.polygon.vertices.max(axis=0)
    mid = se2_apply((x0, y0, yaw0), (0.5 * (lo + hi))[None])[0]
    z = 0.5 * world.top_z
    g = world.sc.gripper
    h = world.settings.time_step
    world.command_stroke(g.max_stroke)
    world.command_tcp(mid[0], mid[1], world.top_z + 0.03, yaw0)
    world.step(int(0.4 / h))
    world.command_tcp(mid[0], mid[1], z, yaw0)
    world.step(int(0.4 / h))
    world.command_stroke(max(g.effective_min_stroke, float(hi[1] - lo[1]) - 0.01))
    world.step(int(0.5 / h))
    if not all(world.fingers_in_contact()):
        raise RuntimeError('the gripper did not take the object by both faces')
    return np.array([mid[0], mid[1], z, yaw0])


def drive_circle(world, centre, drive='external', foot_speed=0.01, travel=None, settle=0.3):
    """
    Turn ``world``'s object about ``centre`` ``(2,)`` (object frame) at ``foot_speed`` [m/s].

    It turns until its fastest foot has moved ``travel`` [m] (default: 1 cm or 0.6 s, the
    longer).
    ``drive``: ``external`` (a stiff PD wrench at the CoM, at table level) or ``fingers`` (the
    gripper holds the object and its TCP follows the circle).  Returns, per step after
    ``settle`` of the path and with every foot sliding: measured friction ``(k, 3)`` and Coulomb
    sum ``(k, 3)`` (object axes, about the object origin [N, N, N m]) and the feet's normal loads
    ``(k, n)`` [N], all from pybullet's signals (see the module docstring).
    """
    p, sc = world.p, world.sc
    h = world.settings.time_step
    c = np.asarray(centre, dtype=float)
    reach = float(np.max(np.linalg.norm(sc.feet - c, axis=1)))
    omega = foot_speed / reach
    travel = max(0.01, 0.6 * foot_speed) if travel is None else travel
    expected = omega * np.linalg.norm(sc.feet - c, axis=1)
    steps = int(round(travel / foot_speed / h))
    tcp0 = _grasp(world) if drive == 'fingers' else None
    pose0 = world.object_pose()
    c_tab = se2_apply(pose0, c[None])[0]
    com0 = se2_apply(pose0, world.com[None])[0]
    m, _, iz = world.mass
    # The external drive: feed-forward of the rigid-plate Coulomb wrench of the path (the
    # selector's model: it only has to be close) and a PD on the rest, stiff within what an
    # explicit step can take.
    limit = float(sc.mu_g) * float(sc.support_loads.sum())
    kp = min(limit / 2e-4, 0.3 * m / h ** 2)
    kd = 1.4 * math.sqrt(kp * m)
    kpw = 0.3 * iz / h ** 2
    kdw = 1.4 * math.sqrt(kpw * iz)
    ff = ground_resultant(sc.feet, sc.support_weights, [omega * c[1], -omega * c[0], omega])
    ff = -np.array([ff.force[0], ff.force[1], ff.moment])     # object axes, about the origin
    mu = float(sc.mu_g)
    meas, coul, loads = [], [], []

    for k in range(steps):
        th = omega * (k + 1) * h
        pos = p.getBasePositionAndOrientation(world.obj)[0]
        q_before = world.object_twist()
        if drive == 'fingers':
            xy = rotate_pose((tcp0[0], tcp0[1], 0.0), c_tab, th)
            world.command_tcp(xy[0], xy[1], tcp0[2], tcp0[3] + th)
            f_drive = None
        else:
            target = rotate_pose((com0[0], com0[1], 0.0), c_tab, th)[:2]
            v_target = omega * np.array([-(target[1] - c_tab[1]), target[0] - c_tab[0]])
            yaw = world.object_pose()[2]
            cy, sy = math.cos(yaw), math.sin(yaw)
            f_ff = np.array([cy * ff[0] - sy * ff[1], sy * ff[0] + cy * ff[1]])
            o = world.object_matrix()[:2, 3] - np.asarray(pos[:2])   # origin from the CoM
            m_ff = ff[2] + o[0] * f_ff[1] - o[1] * f_ff[0]
            f = f_ff + kp * (target - pos[:2]) + kd * (v_target - q_before[:2])
            tau = m_ff + kpw * (pose0[2] + th - yaw) + kdw * (omega - q_before[2])
            world.apply_external_wrench(f, [pos[0], pos[1], 0.0], tau)
            f_drive = np.array([f[0], f[1], tau])
        world.step()
        q_after = world.object_twist()
        com = np.asarray(p.getBasePositionAndOrientation(world.obj)[0][:2])
        if f_drive is None:     # pybullet's finger contact forces, about the CoM
            cw = world.contact_wrench()
            r = world.object_matrix()[:2, 3] - com
            f_drive = np.array([cw[0], cw[1], cw[2] + r[0] * cw[1] - r[1] * cw[0]])
        if k < settle * steps:
            continue
        tw = _object_twist(world, q_after)
        perp = np.column_stack([-sc.feet[:, 1], sc.feet[:, 0]])
        speeds = np.linalg.norm(tw[:2] + tw[2] * perp, axis=1)
        if np.any(speeds < 0.5 * expected):   # a foot not (yet) sliding as the path says
            continue
        n_i = world.foot_loads()
        wf = world.mass * (q_after - q_before) / h - f_drive
        meas.append(_object_wrench(world, wf, com))
        gr = ground_resultant(sc.feet, mu * n_i, tw)
        coul.append([gr.force[0], gr.force[1], gr.moment])
        loads.append(n_i)
    return np.array(meas), np.array(coul), np.array(loads)


def path_errors(meas, coul):
    """Force and moment error [%] and force direction error [deg] of the path means."""
    fm, fc = meas.mean(axis=0), coul.mean(axis=0)
    nf = float(np.linalg.norm(fc[:2]))
    force = 100.0 * float(np.linalg.norm(fm[:2] - fc[:2])) / nf if nf > 1e-9 else float('nan')
    moment = 100.0 * abs(fm[2] - fc[2]) / abs(fc[2]) if abs(fc[2]) > 1e-9 else float('nan')
    direction = _angle_deg(fm[:2], fc[:2]) if nf > 1e-9 else float('nan')
    return force, moment, direction


def friction_grid(scenario, grid=None, travel=None, **settings):
    """
    Measure the worst-case friction errors of :func:`drive_circle` over a grid of conditions.

    ``grid`` maps ``drive``, ``foot_speed``, ``mu_g``, ``time_step``, ``centre`` (kinds of
    :func:`centre_of_kind`) to the values to try (:data:`GRID` by default); ``settings``
    override :class:`SimSettings`.  Returns ``friction_force_err_pct_max``,
    ``friction_moment_err_pct_max``, ``friction_direction_err_deg_max``, the condition of each
    worst case, the normal loads' range while pushing relative to the static loads
    (``load_ratio_min``, ``load_ratio_max``), ``friction_tries_max`` (the most tries a coupled
    Coulomb step took, each a pybullet step), and ``paths`` (one row per condition).
    """
    g = dict(GRID, **(grid or {}))
    rows = []
    lo_ratio, hi_ratio = float('inf'), 0.0
    for mu_g in g['mu_g']:
        sc = fidelity_scenario(scenario, mu_g)
        static = sc.support_loads
        for h in g['time_step']:
            st = SimSettings.from_scenario(sc, time_step=h, **settings)
            for drive in g['drive']:
                for v in g['foot_speed']:
                    for kind in g['centre']:
                        world = SimWorld(sc, st)
                        try:
                            meas, coul, loads = drive_circle(world, centre_of_kind(sc, kind),
                                                             drive, v, travel)
                            unconverged = world.friction_unconverged
                            tries = world.friction_iteration_stats()
                        finally:
                            world.close()
                        if not len(meas):
                            raise RuntimeError(f'no sliding steps: {drive} {v} {kind}')
                        force, moment, direction = path_errors(meas, coul)
                        ratio = loads / static
                        lo_ratio = min(lo_ratio, float(ratio.min()))
                        hi_ratio = max(hi_ratio, float(ratio.max()))
                        rows.append({'drive': drive, 'foot_speed': v, 'mu_g': mu_g,
                                     'time_step': h, 'centre': kind,
                                     'force_err_pct': force, 'moment_err_pct': moment,
                                     'direction_err_deg': direction, 'steps': len(meas),
                                     'unconverged_steps': unconverged,
                                     'friction_tries_mean': tries['mean'],
                                     'friction_tries_max': tries['max']})
    out = {}
    for key, src in (('friction_force_err_pct_max', 'force_err_pct'),
                     ('friction_moment_err_pct_max', 'moment_err_pct'),
                     ('friction_direction_err_deg_max', 'direction_err_deg')):
        worst = max(rows, key=lambda r: -1.0 if r[src] != r[src] else r[src])
        out[key] = worst[src]
        out[key.replace('_max', '_worst_at')] = {k: worst[k] for k in
                                                 ('drive', 'foot_speed', 'mu_g', 'time_step',
                                                  'centre')}
    out['load_ratio_min'], out['load_ratio_max'] = lo_ratio, hi_ratio
    out['friction_tries_max'] = max(r['friction_tries_max'] for r in rows)
    out['paths'] = rows
    return out


def pybullet_friction(scenario, foot_speed=0.01, kinds=CENTRE_KINDS, travel=None):
    """
    Measure pybullet's own cone friction at the feet, the law apart from the load distribution.

    The object is driven by the external drive (``friction_model='pybullet'``); per sliding foot
    and step, ``foot_direction_err_deg`` is the angle of pybullet's friction force to the foot's
    -velocity and ``foot_magnitude_err_pct`` its magnitude against ``mu_g`` times the normal
    load pybullet gave that foot (medians and maxima); ``load_vs_rigid_plate_pct_max`` compares
    those loads with the rigid plate's; ``friction_*_err_pct_max`` are the whole wrench's errors
    against Coulomb's sum at pybullet's loads, as in :func:`friction_grid`.
    """
    sc = fidelity_scenario(scenario)
    st = SimSettings.from_scenario(sc, friction_model='pybullet')
    direction, magnitude, load, rows = [], [], [], []
    for kind in kinds:
        world = SimWorld(sc, st)
        try:
            feet = []
            orig_step = world.step

            def step(n=1):
                orig_step(n)
                feet.extend(_foot_friction(world))
            world.step = step
            meas, coul, loads = drive_circle(world, centre_of_kind(sc, kind), 'external',
                                             foot_speed, travel)
        finally:
            world.close()
        rows.append(path_errors(meas, coul))
        for d, mag, n in feet:
            direction.append(d)
            magnitude.append(mag)
        load.extend((100.0 * np.abs(loads / sc.support_loads - 1.0)).ravel().tolist())
    return {'foot_direction_err_deg_median': float(np.median(direction)),
            'foot_direction_err_deg_max': float(np.max(direction)),
            'foot_magnitude_err_pct_median': float(np.median(magnitude)),
            'foot_magnitude_err_pct_max': float(np.max(magnitude)),
            'load_vs_rigid_plate_pct_max': float(np.max(load)),
            'friction_force_err_pct_max': max(r[0] for r in rows),
            'friction_moment_err_pct_max': max(r[1] for r in rows),
            'friction_direction_err_deg_max': max(r[2] for r in rows)}


def _foot_friction(world):
    """Return per sliding foot pybullet friction's angle to -velocity [deg], size error [%]."""
    p = world.p
    pos = np.asarray(p.getBasePositionAndOrientation(world.obj)[0])
    q = world.object_twist()
    mu = float(world.sc.mu_g)
    out = []
    for c in p.getContactPoints(world.obj, world.table):
        f = c[10] * np.asarray(c[11]) + c[12] * np.asarray(c[13])   # on the object (A)
        r = np.asarray(c[5])[:2] - pos[:2]
        v = q[:2] + q[2] * np.array([-r[1], r[0]])
        if np.linalg.norm(v) > 1e-3 and c[9] > 1e-6:
            out.append((_angle_deg(f[:2], -v),
                        100.0 * abs(np.linalg.norm(f[:2]) / (mu * c[9]) - 1.0), c[9]))
    return out


def torque_limit(points, weights):
    """
    Return the smallest pure torque [N m] that turns an object on supports ``(n, 2)``.

    With friction ``weights`` ``(n,)`` [N] it is ``min_c sum_i w_i |r_i - c|``: the turn is
    about the weighted geometric median, where friction's net force vanishes.

    >>> round(torque_limit([[1, 0], [-1, 0], [0, 1], [0, -1]], [1, 1, 1, 1]), 6)
    4.0
    """
    r = np.asarray(points, dtype=float)
    w = np.asarray(weights, dtype=float)

    def f(c):
        return float(w @ np.linalg.norm(r - c, axis=1))

    best = minimize(f, (w @ r) / w.sum(), method='Nelder-Mead',
                    options={'xatol': 1e-12, 'fatol': 1e-15, 'maxiter': 4000})
    return min(f(best.x), min(f(p) for p in r))


def step_load_creep(scenario, fractions=(0.5, 0.9, 0.99), hold=2.0, release=0.5,
                    time_steps=(1.0 / 1000.0, 1.0 / 240.0, 1.0 / 60.0), **settings):
    """
    Measure the object's motion under step loads below the friction limit and after release.

    For each time step and fraction, a force ``fraction mu_g m g`` along x at the CoM (table
    level) and, separately, a torque ``fraction`` x :func:`torque_limit` (with the normal loads
    pybullet gives the feet at rest) are held for ``hold`` [s] and then removed.  Coulomb: the
    object does not move.  Returns ``creep_mm_max`` (largest displacement of a footprint vertex
    while loaded), ``release_jump_mm_max`` (its motion over ``release`` [s] after) and ``rows``.
    """
    rows = []
    for h in time_steps:
        st = SimSettings.from_scenario(scenario, time_step=h, **settings)
        for kind in ('force', 'torque'):
            for frac in fractions:
                world = SimWorld(scenario, st)
                try:
                    world.step(int(0.2 / h))
                    mu = float(scenario.mu_g)
                    n_i = world.foot_loads()
                    x0 = _vertices(world)
                    for _ in range(int(round(hold / h))):
                        pos = world.p.getBasePositionAndOrientation(world.obj)[0]
                        if kind == 'force':
                            world.apply_external_wrench([frac * mu * n_i.sum(), 0.0],
                                                        [pos[0], pos[1], 0.0])
                        else:
                            com = world.com
                            world.apply_external_wrench(
                                [0.0, 0.0], None,
                                frac * torque_limit(scenario.feet - com, mu * n_i))
                        world.step()
                    x1 = _vertices(world)
                    world.step(int(round(release / h)))
                    x2 = _vertices(world)
                finally:
                    world.close()
                rows.append({'time_step': h, 'load': kind, 'fraction': frac,
                             'creep_mm': 1e3 * float(np.linalg.norm(x1 - x0, axis=1).max()),
                             'release_jump_mm': 1e3 * float(np.linalg.norm(x2 - x1,
                                                                           axis=1).max())})
    return {'creep_mm_max': max(r['creep_mm'] for r in rows),
            'release_jump_mm_max': max(r['release_jump_mm'] for r in rows), 'rows': rows}


def _vertices(world):
    return se2_apply(world.object_pose(), world.sc.polygon.vertices)


def _finger_1_on_edge(world, edge, gap):
    """
    Put the open gripper's finger 1 ``gap`` [m] off the midpoint of ``edge``, jaw along it.

    Returns the edge's midpoint, unit direction and outward normal ``(2,)`` each, object frame.
    """
    poly, g = world.sc.polygon, world.sc.gripper
    t = poly.edge_directions[edge]
    n_out = -poly.inward_normals[edge]
    mid = poly.point_on_edge(edge, 0.5 * poly.edge_lengths[edge])
    tcp = mid + n_out * (g.finger_radius + gap) + t * g.max_stroke / 2   # finger 1 -> 2 along t
    T = world.object_matrix()
    tw = T[:2, :2] @ tcp + T[:2, 3]
    world.place_gripper(tw[0], tw[1], 0.5 * world.top_z, math.atan2(t[1], t[0]) + math.pi / 2,
                        g.max_stroke)
    return mid, t, n_out


def finger_slip_onset(scenario, mu_p, push=5.0, hold=0.25, resolution=0.05, **settings):
    """
    Return the angle [deg] to the contact normal at which a finger on a fixed object slides.

    The object is held in place, gravity is off and the arm releases the gripper; finger 1 rests
    on the object's first edge and the hand is pushed with ``push`` [N] at an angle to the
    edge's inward normal, along the edge.  It slides when it has moved more than 0.1 mm along
    the edge in ``hold`` [s].  Bisection to ``resolution`` [deg].  Coulomb:
    ``atan(mu_p)``.
    """
    raw = copy.deepcopy(scenario.raw)
    raw['mu_p'] = float(mu_p)
    sc = fidelity_scenario(scenario_from_dict(raw, scenario.name))

    def slides(angle_deg):
        world = SimWorld(sc, SimSettings.from_scenario(sc, **settings))
        try:
            p, h = world.p, world.settings.time_step
            mid, t, n_out = _finger_1_on_edge(world, 0, 1e-4)
            T = world.object_matrix()
            p.setGravity(0, 0, 0)
            pos, q = p.getBasePositionAndOrientation(world.obj)
            p.createConstraint(world.obj, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                               pos, childFrameOrientation=q)
            world.step(int(0.05 / h))
            p.changeConstraint(world.arm, maxForce=0.0)
            R = T[:2, :2]
            n_in, tang = R @ -n_out, R @ t
            th = math.radians(angle_deg)
            f = push * (math.cos(th) * n_in + math.sin(th) * tang)
            # The push acts on finger 1 at its contact with the edge, so it turns nothing.
            at = T[:2, :2] @ (mid + n_out * 1e-4) + T[:2, 3]
            z = 0.5 * (0.5 * world.top_z + world.top_z)
            start = np.asarray(p.getLinkState(world.hand, 0)[0][:2])
            for _ in range(int(hold / h)):
                p.applyExternalForce(world.hand, 0, [f[0], f[1], 0.0], [at[0], at[1], z],
                                     p.WORLD_FRAME)
                p.stepSimulation()
            end = np.asarray(p.getLinkState(world.hand, 0)[0][:2])
            return float((end - start) @ tang) > 1e-4
        finally:
            world.close()

    return slip_onset_angle(slides, resolution)


def slip_onset_angle(slides, resolution, lo=0.0, hi=89.0):
    """
    Return the angle [deg] in ``(lo, hi)`` from which ``slides(angle)`` holds, by bisection.

    ``resolution`` [deg]; :class:`RuntimeError` when it already slides at ``lo`` or not at ``hi``.

    >>> round(slip_onset_angle(lambda a: a > 20.8068, 0.01), 2)
    20.81
    """
    if slides(lo) or not slides(hi):
        raise RuntimeError('finger slip onset out of range')
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if slides(mid) else (mid, hi)
    return 0.5 * (lo + hi)


def collision_gap_errors(scenario, gaps=(0.0005, 0.001, 0.002, 0.005)):
    """
    Return the largest error [m] of the finger-object distance pybullet reports at known gaps.

    Finger 1's axis is put ``radius + gap`` out from each edge's midpoint, along its normal.
    """
    world = SimWorld(fidelity_scenario(scenario))
    try:
        sc, p = world.sc, world.p
        worst = 0.0
        for i in range(sc.polygon.n):
            for gap in gaps:
                _finger_1_on_edge(world, i, gap)
                pts = p.getClosestPoints(world.hand, world.obj, 0.05, linkIndexA=0,
                                         linkIndexB=-1)
                d = min(c[8] for c in pts)
                worst = max(worst, abs(d - gap))
    finally:
        world.close()
    return worst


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
