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
``bench mujoco``: the MuJoCo judge against closed forms, before it judges anything.

Each case is computed by hand, not by the package's model:

- :func:`sliding_force`: a finger pushes the block at a constant 2 cm/s; the mean force it
  takes is ``mu_g m g``.  Its normal loads should sum to ``m g`` at every step: their spread
  (``load_spread_pct``) is reported, because MuJoCo's convex contact model lets a sliding
  contact separate at ``mu |v_t|`` (the normal impulses chatter; their mean is right).
- :func:`stopping_distance`: a block launched at ``v0`` stops after ``v0^2 / (2 mu_g g)``.
- :func:`finger_slip_onset`: a finger pushed at an angle to the normal of a fixed object's edge
  slides from ``atan(mu_p)`` on.
- :func:`step_load_creep`: under a force or a torque of 0.5, 0.9 and 0.99 of the friction limit
  for 2 s the object does not move (Coulomb), nor after the load is removed.
- :func:`gap_errors`: MuJoCo's distance between a finger and the object at known gaps.
- :func:`momentum`: a free object under a known wrench: ``dv = F t / m``, ``dw = tau t / I_z``.

Every function takes ``mj`` (:class:`~tecpush_ros.sim.mujoco_world.MujocoSettings`), so that
a broken setting shows (soft contacts that creep: ``test_mujoco.py``).
"""

import copy
import math

import numpy as np
from tecpush_ros.bench.fidelity import fidelity_scenario, slip_onset_angle, torque_limit
from tecpush_ros.bench.stats import meets, verdicts
from tecpush_ros.core.geometry import se2_apply
from tecpush_ros.core.scenario import load_scenario, scenario_from_dict
from tecpush_ros.sim.world import SimSettings

#: The targets of pybullet's ``bench sim`` (issue 30).
MUJOCO_TARGETS = (('sliding_force_err_pct_max', '<=', 2.0),
                  ('stopping_distance_err_pct_max', '<=', 2.0),
                  ('slip_onset_err_deg_max', '<=', 1.0),
                  ('creep_mm_max', '<=', 0.01), ('release_jump_mm_max', '<=', 0.01),
                  ('gap_err_mm_max', '<=', 0.05),
                  ('momentum_err_pct_max', '<=', 1.0),
                  ('stopping_distance_step_err_pct_max', '<=', 0.5))


def _world(sc, mj=None, fixed_object=False, physics_steps=True, gravity=True,
           engine='mujoco', hand_free=False):
    """
    Return a MuJoCo (or Drake) world whose every ``step`` is one physics step.

    ``mj``: the engine's settings (:class:`~tecpush_ros.sim.mujoco_world.MujocoSettings` or
    :class:`~tecpush_ros.sim.drake_world.DrakeSettings`); ``physics_steps`` False: a step is
    the trial's control step; ``hand_free``: the hand built without its x, y, z servos.
    """
    if engine == 'drake':
        from tecpush_ros.sim.drake_world import DrakeSettings as Settings, DrakeWorld as World
    elif engine == 'mujoco':
        from tecpush_ros.sim.mujoco_world import MujocoSettings as Settings, MujocoWorld as World
    else:
        raise ValueError(f'the checks are of mujoco or drake, not {engine!r}')
    mj = copy.deepcopy(mj or Settings())
    st = SimSettings.from_scenario(sc)
    if physics_steps:
        st.time_step = st.time_step / mj.substeps
        mj.substeps = 1
    if engine == 'drake':
        return World(sc, st, mj, fixed_object=fixed_object, gravity=gravity,
                     hand_free=hand_free)
    w = World(sc, st, mj, fixed_object=fixed_object, hand_free=hand_free)
    if not gravity:
        w.model.opt.gravity[:] = 0.0
    return w


def _gravity(engine):
    """Return the engine world's gravity [m/s^2] (its module's constant: one source)."""
    if engine == 'drake':
        from tecpush_ros.sim.drake_world import GRAVITY
    else:
        from tecpush_ros.sim.mujoco_world import GRAVITY
    return GRAVITY


def _finger_1_on_edge(w, edge, gap, z=None):
    """
    Finger 1 ``gap`` [m] off the midpoint of ``edge``, the jaw along it (pybullet's set-up).

    The jaw is opened to 0.9 of its stroke, clear of the finger joints' limits.
    """
    poly, g = w.sc.polygon, w.sc.gripper
    t = poly.edge_directions[edge]
    n_out = -poly.inward_normals[edge]
    mid = poly.point_on_edge(edge, 0.5 * poly.edge_lengths[edge])
    stroke = 0.9 * g.max_stroke
    tcp = mid + n_out * (g.finger_radius + gap) + t * stroke / 2
    T = w.object_matrix()
    tw = T[:2, :2] @ tcp + T[:2, 3]
    yaw = math.atan2(t[1], t[0]) + math.pi / 2
    w.place_gripper(tw[0], tw[1], 0.5 * w.top_z if z is None else z, yaw, stroke)
    return tw, yaw, T[:2, :2] @ t, T[:2, :2] @ n_out


def sliding_force(scenario, mj=None, speed=0.02, duration=1.5, engine='mujoco'):
    """
    Push the block by finger 1 at ``speed`` [m/s]; the mean force against ``mu_g m g``.

    :returns: ``(force error [%], normal-load spread [%] (std over m g), mean force [N])``,
        averaged over the last two thirds of the push, every physics step.
    """
    sc = fidelity_scenario(scenario)
    w = _world(sc, mj, engine=engine)
    h = w.settings.time_step
    tw, yaw, _, n_out = _finger_1_on_edge(w, 0, 0.001, z=0.012)
    forces, loads = [], []
    n = int(round(duration / h))
    for k in range(n):
        p = tw - n_out * speed * k * h
        w.command_tcp(p[0], p[1], 0.012, yaw)
        w.step()
        if k > n // 3:
            forces.append(float(-w.contact_wrench()[:2] @ n_out))
            loads.append(float(w.foot_loads().sum()))
    mg = sc.total_mass * w.gravity
    f = float(np.mean(forces))
    return (100.0 * abs(f / (sc.mu_g * mg) - 1.0), 100.0 * float(np.std(loads)) / mg, f)


def stepped_stopping_distance(v0, decel, h):
    """
    Return the distance [m] a block launched at ``v0`` [m/s] slides under first-order steps.

    Both engines step velocity first (``v_k = v_{k-1} - decel h``), then position (``x_k =
    x_{k-1} + h v_k``) with ``h`` [s] the physics step: the block stops after ``N = floor(v0 /
    (decel h))`` steps, having slid ``h (N v0 - decel h N (N + 1) / 2)``, about
    ``v0^2 / (2 decel) - v0 h / 2``: short of the continuous distance by ``decel h / v0`` of
    it.  At 5 cm/s under 0.3 g with Drake's 1.04 ms step: 6.1 % short.

    >>> d = stepped_stopping_distance(0.05, 0.3 * 9.81, 1 / 960)
    >>> round(1e3 * d, 3), round(100 * (1 - d / (0.05 ** 2 / (2 * 0.3 * 9.81))), 1)
    (0.399, 6.1)
    """
    n = math.floor(v0 / (decel * h))
    return h * (n * v0 - decel * h * n * (n + 1) / 2.0)


def stopping_distance(scenario, v0, mj=None, engine='mujoco'):
    """
    Launch the block at ``v0`` [m/s] along x; its stopping distance's errors [%].

    :returns: ``(error against v0^2 / (2 mu_g g), error against the same first-order steps'
        distance)`` (:func:`stepped_stopping_distance` with the engine's physics step).
    """
    w = _world(scenario, mj, physics_steps=False, engine=engine)
    x0 = w.object_pose()[0]
    w.set_object_velocity((float(v0), 0.0))
    g = w.gravity
    a = scenario.mu_g * g
    expected = v0 * v0 / (2.0 * a)
    stepped = stepped_stopping_distance(v0, a, w.physics_step)
    w.step(int(round((2.0 * v0 / a + 0.2) / w.settings.time_step)))
    d = w.object_pose()[0] - x0
    return 100.0 * abs(d / expected - 1.0), 100.0 * abs(d / stepped - 1.0)


def finger_slip_onset(scenario, mu_p, mj=None, push=5.0, hold=0.25, resolution=0.05,
                      engine='mujoco'):
    """
    Return the angle [deg] to the edge's normal at which finger 1 slides on a fixed object.

    Gravity off, the hand's x, y and z servos released (its yaw held), the finger resting on
    the first edge is pushed with ``push`` [N] at an angle to the inward normal, along the
    edge, at its contact point; it slides when it moves more than 0.1 mm along the edge over
    ``hold`` [s] (from 0.05 s on, after the finger's servo has taken the load).  Coulomb:
    ``atan(mu_p)``.
    """
    raw = copy.deepcopy(scenario.raw)
    raw['mu_p'] = float(mu_p)
    sc = fidelity_scenario(scenario_from_dict(raw, scenario.name))

    def slides(angle_deg):
        w = _world(sc, mj, fixed_object=True, gravity=False, engine=engine, hand_free=True)
        h = w.settings.time_step
        _, _, t, n_out = _finger_1_on_edge(w, 0, 1e-5)
        th = math.radians(angle_deg)
        f2 = push * (math.cos(th) * -n_out + math.sin(th) * t)
        f = np.array([f2[0], f2[1], 0.0])
        start = None
        for k in range(int(round((hold + 0.05) / h))):
            c = w.finger_centres()[0]
            at = np.array([*(c - n_out[:2] * sc.gripper.finger_radius), 0.75 * w.top_z])
            w.push_finger(0, f, at)
            w.step()
            if start is None and k * h >= 0.05:
                start = w.finger_centres()[0].copy()
        return float((w.finger_centres()[0] - start) @ t) > 1e-4

    return slip_onset_angle(slides, resolution)


def step_load_creep(scenario, mj=None, fractions=(0.5, 0.9, 0.99), hold=2.0, release=0.5,
                    engine='mujoco'):
    """
    Hold a force (x, at table level through the CoM) or a torque below the friction limit.

    A force ``fraction mu_g sum N_i`` or a torque ``fraction`` x the smallest torque that turns
    the object (:func:`~tecpush_ros.bench.fidelity.torque_limit` with MuJoCo's loads at rest)
    for ``hold`` [s], then none for ``release`` [s].  Returns ``creep_mm_max`` (largest
    footprint-vertex displacement while loaded), ``release_jump_mm_max`` and ``rows``.
    """
    rows = []
    for kind in ('force', 'torque'):
        for frac in fractions:
            w = _world(scenario, mj, physics_steps=False, engine=engine)
            h = w.settings.time_step
            w.step(int(round(0.2 / h)))
            mu = float(scenario.mu_g)
            n_i = w.foot_loads()
            limit = torque_limit(scenario.feet - scenario.com, mu * n_i)
            x0 = _vertices(w)
            for _ in range(int(round(hold / h))):
                com = w.object_com()
                if kind == 'force':
                    w.apply_external_wrench([frac * mu * n_i.sum(), 0.0], [com[0], com[1], 0.0])
                else:
                    w.apply_external_wrench([0.0, 0.0], None, frac * limit)
                w.step()
            x1 = _vertices(w)
            w.step(int(round(release / h)))
            x2 = _vertices(w)
            rows.append({'load': kind, 'fraction': frac,
                         'creep_mm': 1e3 * float(np.linalg.norm(x1 - x0, axis=1).max()),
                         'release_jump_mm': 1e3 * float(np.linalg.norm(x2 - x1, axis=1).max())})
    return {'creep_mm_max': max(r['creep_mm'] for r in rows),
            'release_jump_mm_max': max(r['release_jump_mm'] for r in rows), 'rows': rows}


def _vertices(w):
    return se2_apply(w.object_pose(), w.sc.polygon.vertices)


def gap_errors(scenario, gaps=(0.0005, 0.002, 0.01), mj=None, engine='mujoco'):
    """Return ``|the engine's finger-object distance - gap|`` [m] at each known gap [m]."""
    sc = fidelity_scenario(scenario)
    w = _world(sc, mj, engine=engine)
    out = []
    for gap in gaps:
        _finger_1_on_edge(w, 0, gap)
        out.append(abs(w.gap(0) - gap))
    return out


def momentum(scenario, mj=None, force=(1.0, 0.5), torque=0.02, duration=0.5,
             engine='mujoco'):
    """
    Push a free object (gravity off, lifted off the table) with a known wrench at its CoM.

    Returns the largest relative error [%] of ``dv = F t / m`` and ``dw = tau t / I_z``.
    """
    w = _world(scenario, mj, physics_steps=False, gravity=False, engine=engine)
    w.lift_object(0.02)                       # off the table, under the parked fingers
    h = w.settings.time_step
    n = int(round(duration / h))
    for _ in range(n):
        w.apply_external_wrench(force, None, torque)
        w.step()
    v = w.object_twist()
    t = n * h
    m, iz = w.mass[0], w.mass[2]
    expect = np.array([force[0] * t / m, force[1] * t / m, torque * t / iz])
    return 100.0 * float(np.max(np.abs(v / expect - 1.0)))


def bench_mujoco(scenario='default', mj=None, quick=False, engine='mujoco'):
    """
    Run every check of the MuJoCo (or Drake) world on ``scenario``; JSON-ready, with targets.

    ``quick``: one slip-onset coefficient, one creep fraction, one launch speed.
    """
    sc = load_scenario(scenario)
    kw = {'mj': mj, 'engine': engine}
    out = {'suite': engine, 'scenario': sc.name, 'quick': bool(quick)}
    err, spread, f = sliding_force(sc, **kw)
    out.update(sliding_force_err_pct_max=err, sliding_load_spread_pct=spread,
               sliding_force_n=f, sliding_force_expected_n=sc.mu_g * sc.total_mass * (
                   _gravity(engine)))
    speeds = (0.1,) if quick else (0.05, 0.1, 0.3)
    stops = {str(v): stopping_distance(sc, v, **kw) for v in speeds}
    out['stopping_distance_err_pct'] = {v: e for v, (e, _) in stops.items()}
    out['stopping_distance_err_pct_max'] = max(out['stopping_distance_err_pct'].values())
    # against the distance of the same first-order steps: what is left is the friction's
    out['stopping_distance_step_err_pct'] = {v: e for v, (_, e) in stops.items()}
    out['stopping_distance_step_err_pct_max'] = max(e for _, e in stops.values())
    onset = {}
    for mu_p in ((0.38,) if quick else (0.2, 0.38, 0.7)):
        a = finger_slip_onset(sc, mu_p, **kw)
        onset[str(mu_p)] = {'onset_deg': a, 'coulomb_deg': math.degrees(math.atan(mu_p))}
    out['slip_onset'] = onset
    out['slip_onset_err_deg_max'] = max(abs(v['onset_deg'] - v['coulomb_deg'])
                                        for v in onset.values())
    creep = step_load_creep(sc, fractions=(0.9,) if quick else (0.5, 0.9, 0.99), **kw)
    out.update(creep_mm_max=creep['creep_mm_max'],
               release_jump_mm_max=creep['release_jump_mm_max'], creep_rows=creep['rows'])
    out['gap_err_mm_max'] = 1e3 * max(gap_errors(sc, **kw))
    out['momentum_err_pct_max'] = momentum(sc, **kw)
    targets = MUJOCO_TARGETS + ((('sliding_load_spread_pct', '<=', 2.0),)
                                if engine == 'drake' else ())
    out['targets'] = verdicts(out, targets)
    out['pass'] = all(meets(out, k, op, b) for k, op, b in targets)
    return out


def bench_drake(scenario='default', quick=False):
    """Run :func:`bench_mujoco`'s checks on the Drake world (also its normal-load spread)."""
    return bench_mujoco(scenario, quick=quick, engine='drake')
