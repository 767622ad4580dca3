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

"""The simulator core: physics against Coulomb's law, the camera against the pinhole model."""

import copy
import math

import numpy as np
import pytest
from tecpush_ros.bench import fidelity
from tecpush_ros.bench.sequences import render_plane
from tecpush_ros.core.camera import object_mask, plane_to_pixels
from tecpush_ros.core.geometry import se2_apply
from tecpush_ros.core.mechanics import GRAVITY, ground_resultant, twist_about
from tecpush_ros.core.scenario import load_scenario, scenario_from_dict
from tecpush_ros.sim.friction import implicit_coulomb
from tecpush_ros.sim.render import Face, RgbdRenderer
from tecpush_ros.sim.schedule import Periodic
from tecpush_ros.sim.world import (BoundClient, polygon_inertia, SetpointRefused, SimSettings,
                                   SimWorld)


@pytest.fixture(scope='module')
def sc():
    return load_scenario('default')


def scenario_with(sc, **changes):
    raw = copy.deepcopy(sc.raw)
    for path, value in changes.items():
        node = raw
        keys = path.split('__')
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value
    return scenario_from_dict(raw, 'test')


@pytest.fixture
def world(sc):
    w = SimWorld(sc)
    yield w
    w.close()


# -- friction ---------------------------------------------------------------------------------
def test_implicit_coulomb_sliding_equals_coulomb_sum():
    feet = np.array([[0.07, 0.05], [-0.07, 0.05], [-0.07, -0.05], [0.07, -0.05]])
    w = np.array([0.4, 0.5, 0.6, 0.3])
    mass = np.array([0.65, 0.65, 1.2e-3])
    h = 1 / 240
    for a in ([0.05, 0.02, 0.4], [-0.1, 0.0, 0.0], [0.0, 0.0, 1.5]):
        a = np.array(a)
        q = implicit_coulomb(a, mass, h, feet, w)
        impulse = mass * (q - a) / h
        gr = ground_resultant(feet, w, q)   # Coulomb sum at the velocity after the step
        np.testing.assert_allclose(impulse[:2], gr.force, atol=1e-5)
        assert impulse[2] == pytest.approx(gr.moment, abs=1e-6)


def test_implicit_coulomb_sticks_when_friction_can_absorb_the_momentum():
    feet = np.array([[0.05, 0.0], [-0.05, 0.0]])
    mass = np.array([1.0, 1.0, 0.01])
    # Friction 2 N for 0.01 s absorbs 0.02 N s: 0.015 m/s stops, 0.03 m/s keeps 0.01 m/s.
    stop = implicit_coulomb(np.array([0.015, 0.0, 0.0]), mass, 0.01, feet, [1.0, 1.0])
    assert np.abs(stop).max() < 1e-5
    go = implicit_coulomb(np.array([0.03, 0.0, 0.0]), mass, 0.01, feet, [1.0, 1.0])
    np.testing.assert_allclose(go, [0.01, 0.0, 0.0], atol=1e-7)
    assert np.all(implicit_coulomb(np.zeros(3), mass, 0.01, feet, [1.0, 1.0]) == 0.0)
    # Issue 8: just below the limit the object is at rest exactly, not creeping at ~eps.
    for frac in (0.5, 0.99, 0.9999):
        a = np.array([frac * 0.02, 0.0, 0.0])
        assert np.all(implicit_coulomb(a, mass, 0.01, feet, [1.0, 1.0]) == 0.0)


def test_the_wrist_sensor_reads_the_tool_wrench_with_its_bias_noise_and_rate():
    from tecpush_ros.sim.sensors import ForceSensorModel, tool_wrench, WristForceSensor
    model = ForceSensorModel(noise_force=0.1, noise_torque=0.005, bias_force=0.3,
                             bias_torque=0.01, rate=100.0)
    s = WristForceSensor(model, seed=7)
    wrench, origin, tcp = (1.5, -0.5, 0.02), (0.5, 0.0), (0.42, 0.01, 0.3)
    # the tool feels minus the force, turned into the TCP frame (yaw 0.3 rad, y along -y)
    c, sn = math.cos(0.3), math.sin(0.3)
    assert tool_wrench(wrench, origin, tcp)[:2] == pytest.approx(
        [-(1.5 * c - 0.5 * sn), -(1.5 * sn + 0.5 * c)])
    n = 4000
    reads = np.array([s.measure(wrench, origin, tcp) for _ in range(n)])
    want = tool_wrench(wrench, origin, tcp) + s.bias
    sigma = np.array([0.1, 0.1, 0.005])
    assert np.all(np.abs(reads.mean(axis=0) - want) < 4 * sigma / math.sqrt(n))
    assert reads.std(axis=0) == pytest.approx(sigma, rel=0.05)
    assert 0 < np.linalg.norm(s.bias[:2]) < 1.5          # drawn once, a few tenths of a N
    assert np.allclose(WristForceSensor(model, seed=7).bias, s.bias)   # seeded
    # 100 readings a second of sim time at a 1/240 s step, and again after a clock reset
    due = [s.due(k / 240.0) for k in range(240)]
    assert sum(due) == 100
    assert s.due(0.0) and sum(s.due(k / 240.0) for k in range(1, 240)) == 99


def test_the_world_senses_the_fingers_force_on_the_tool(world):
    x0, y0, _ = world.object_pose()
    xs = x0 + float(world.sc.polygon.vertices[:, 0].min()) - 0.015
    world.command_stroke(0.08)
    for z in (0.1, 0.015):
        world.command_tcp(xs, y0, z, 0.0)
        world.step(int(0.5 / world.settings.time_step))
    free = np.array([world.sensed_wrench() for _ in range(200)])
    assert np.allclose(free.mean(axis=0)[:2], world.force_sensor.bias[:2], atol=0.03)
    for k in range(240):     # pushing along +x at 2 cm/s
        world.command_tcp(xs + 0.02 * k / 240.0, y0, 0.015, 0.0)
        world.step()
    f = world.contact_wrench()
    assert f[0] > 0.5        # the finger pushes the object along +x
    reads = np.array([world.sensed_wrench() for _ in range(200)])
    # the tool feels -F along its x (yaw 0: the table's x), bias and noise on top
    assert reads.mean(axis=0)[0] == pytest.approx(-f[0] + world.force_sensor.bias[0],
                                                  abs=0.03)


def test_polygon_inertia_of_a_square_about_its_centroid():
    area, c, j = polygon_inertia([[1, 1], [3, 1], [3, 3], [1, 3]])
    assert area == pytest.approx(4.0)
    np.testing.assert_allclose(c, [2.0, 2.0])
    assert j == pytest.approx(4.0 * (4 + 4) / 12)


# -- scene ------------------------------------------------------------------------------------
def test_scenario_com_and_loads_reach_pybullet(sc):
    # One lead block in the corner cell (row 0, col 3): x = 0.06, y = -0.04.
    s = scenario_with(sc, object__lead_blocks__cells=[[0, 3]], object__lead_blocks__mass=0.3)
    com = (0.25 * np.zeros(2) + 0.3 * np.array([0.06, -0.04])) / 0.55
    np.testing.assert_allclose(s.com, com)
    w = SimWorld(s)
    try:
        np.testing.assert_allclose(w.com, com)
        info = w.p.getDynamicsInfo(w.obj, -1)
        assert info[0] == pytest.approx(0.55)
        w.step(240)
        pts = w.p.getContactPoints(w.obj, w.table)
        normal = np.array([c[9] for c in pts])
        where = np.array([c[5][:2] for c in pts])
        assert normal.sum() == pytest.approx(0.55 * GRAVITY, rel=1e-3)
        # The table's normal forces act about the CoM the scenario gives.
        centre = (normal[:, None] * where).sum(axis=0) / normal.sum()
        np.testing.assert_allclose(centre, se2_apply(w.object_pose(), com[None])[0], atol=2e-4)
        assert s.support_loads.sum() == pytest.approx(0.55 * GRAVITY)
    finally:
        w.close()


def test_object_at_rest_stays_at_rest(world):
    before = np.array(world.object_pose())
    world.step(480)
    assert np.abs(np.array(world.object_pose()) - before).max() < 1e-6
    assert np.linalg.norm(world.object_twist()) < 1e-6


def _approach(world, x, y, yaw, stroke, z=0.015):
    world.command_stroke(stroke)
    world.command_tcp(x, y, 0.1, yaw)
    world.step(240)
    world.command_tcp(x, y, z, yaw)
    world.step(240)


def _push(world, start, direction, distance, speed=0.02, z=0.015, yaw=0.0):
    """Push; return the last pushing step's contact force ``(2,)`` and the feet's loads."""
    h = world.settings.time_step
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    for k in range(int(distance / speed / h)):
        p = np.asarray(start) + d * speed * (k + 1) * h
        world.command_tcp(p[0], p[1], z, yaw)
        world.step()
    pushing = world.contact_wrench()[:2], world.foot_loads()
    world.step(60)
    return pushing


def sc_lead(world):
    """Tell which feet are ahead of the CoM along +x."""
    return world.sc.feet[:, 0] > world.com[0]


def test_straight_push_moves_the_commanded_distance(world):
    x0, y0, _ = world.object_pose()
    gap = 0.005
    start = (x0 - 0.08 - 0.01 - gap, y0)
    _approach(world, *start, 0.0, 0.08)   # both fingers flat on the -x edge
    force, loads = _push(world, start, (1, 0), 0.05 + gap)
    x, y, yaw = world.object_pose()
    assert x - x0 == pytest.approx(0.05, abs=1.5e-3)
    assert abs(y - y0) < 5e-4 and abs(yaw) < math.radians(0.5)
    assert world.slip() < 1e-3
    # Quasi-static: the fingers' force balances the Coulomb sum mu_g sum N_i of the loads the
    # feet carry: m g, plus what the fingers' friction presses down as the push tips the box
    # onto its leading feet (which gain ~ F z / 0.28 each).
    assert force[0] == pytest.approx(world.sc.mu_g * loads.sum(), rel=0.01)
    assert loads.sum() == pytest.approx(0.65 * GRAVITY, rel=0.08)
    assert loads[sc_lead(world)].min() > loads[~sc_lead(world)].max()


@pytest.mark.parametrize('angle_deg, slips', [(0.0, False), (70.0, True)])
def test_slip_is_reported_for_a_steep_push_with_low_pusher_friction(sc, angle_deg, slips):
    w = SimWorld(scenario_with(sc, mu_p=0.1))
    try:
        x0, y0, _ = w.object_pose()
        # Top-down TCP at yaw 0: its y axis is -table y, so finger 2 (TCP + y stroke/2) is on the
        # -x edge through the CoM and finger 1 in free space.
        start = (x0 - 0.09 - 0.002, y0 + 0.07)
        _approach(w, *start, 0.0, 0.14)
        a = math.radians(angle_deg)
        _push(w, start, (math.cos(a), math.sin(a)), 0.04)
        assert (w.slip() > 0.01) if slips else (w.slip() < 1e-3)
    finally:
        w.close()


def test_setpoints_outside_the_workspace_are_refused(world):
    before = world.tcp_pose()
    with pytest.raises(SetpointRefused, match='outside the workspace'):
        world.command_tcp(2.0, 0.0, 0.1, 0.0)
    with pytest.raises(SetpointRefused, match='outside the workspace'):
        world.command_tcp(0.5, 0.0, -0.01, 0.0)   # into the table
    with pytest.raises(SetpointRefused, match='not finite'):
        world.command_tcp(float('nan'), 0.0, 0.1, 0.0)
    with pytest.raises(SetpointRefused, match='stroke'):
        world.command_stroke(0.5)
    world.step(120)
    np.testing.assert_allclose(world.tcp_pose(), before, atol=1e-6)


def test_bad_sim_settings_are_refused(sc):
    with pytest.raises(ValueError, match='friction_model'):
        SimSettings.from_scenario(sc, friction_model='magic')
    with pytest.raises(ValueError, match='time_step'):
        SimSettings.from_scenario(sc, time_step=float('nan'))
    with pytest.raises(ValueError, match='normal_loads'):
        SimSettings.from_scenario(sc, normal_loads='magic')
    with pytest.raises(ValueError, match='foot_stiffness'):
        SimSettings.from_scenario(sc, foot_stiffness=-1.0)
    with pytest.raises(ValueError, match='friction_max_iter'):
        SimSettings.from_scenario(sc, friction_max_iter=0.5)


# -- camera -----------------------------------------------------------------------------------
def test_object_appears_where_the_camera_model_projects_it(world):
    world.command_tcp(0.52, 0.03, 0.1, 0.3)   # camera moves with the wrist
    world.step(240)
    rgb, depth, T = world.render()
    pose = world.object_pose()
    top = world.top_z
    corners = plane_to_pixels(se2_apply(pose, world.sc.polygon.vertices), world.K, T, top)
    # Segment the top by depth alone and compare with the projected footprint.
    seen = np.abs(depth - (T[2, 3] - top)) < 2e-3
    expect = object_mask(world.sc.polygon.vertices, pose, world.K, T, top, depth.shape)
    fingers = depth < T[2, 3] - top - 2e-3   # nearer than the top: the fingers hide it there
    assert fingers.sum() > 100
    expect &= ~fingers
    assert (seen ^ expect).sum() < 0.01 * expect.sum()
    v, u = np.nonzero(seen)
    ev, eu = np.nonzero(expect)
    np.testing.assert_allclose([u.mean(), v.mean()], [eu.mean(), ev.mean()], atol=0.5)
    assert np.all(corners.min(axis=0) - 1 <= [u.min(), v.min()])
    assert np.all([u.max(), v.max()] <= corners.max(axis=0) + 1)
    assert rgb[seen].std() > 30   # the texture is there


def test_depth_of_the_top_is_camera_height_minus_object_height(world):
    rgb, depth, T = world.render()
    mask = object_mask(world.sc.polygon.vertices, world.object_pose(), world.K, T,
                       world.top_z, depth.shape)
    assert np.allclose(T[:3, 2], [0, 0, -1])   # looking straight down
    assert np.median(depth[mask]) == pytest.approx(T[2, 3] - world.sc.height, abs=1e-4)
    table = ~object_mask(world.sc.polygon.vertices * 1.6, world.object_pose(), world.K, T,
                         world.top_z, depth.shape)
    assert np.median(depth[table & np.isfinite(depth)]) == pytest.approx(T[2, 3], abs=1e-5)
    assert world.K[0, 0] == world.sc.raw['camera']['fx'] and rgb.shape == (480, 640, 3)


def test_textured_face_matches_the_independent_plane_renderer(sc):
    K = np.array([[554.26, 0, 320.0], [0, 554.26, 240.0], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = [0.5, 0.0, 0.4]
    tex = np.random.default_rng(3).integers(0, 256, (120, 160, 3)).astype(np.uint8)
    tex = np.kron(tex, np.ones((4, 4, 1), np.uint8))   # 480 x 640, 4-pixel blocks
    size = (0.16, 0.12)
    pose = (0.51, -0.02, 0.4)
    want = render_plane(tex, size, pose, K, T, 0.05, (480, 640))
    # The same rectangle as a Face: texture pixel -> table point.
    c, s = math.cos(pose[2]), math.sin(pose[2])
    to_obj = np.array([[size[0] / 640, 0, -size[0] / 2], [0, -size[1] / 480, size[1] / 2],
                       [0, 0, 1.0]])
    to_table = np.array([[c, -s, pose[0]], [s, c, pose[1]], [0, 0, 1.0]]) @ to_obj
    corners = (to_table @ np.array([[0, 0, 1], [640, 0, 1], [640, 480, 1], [0, 480, 1.0]]).T).T
    verts = np.column_stack([corners[:, :2], np.full(4, 0.05)])[::-1]   # CCW from above
    face = Face(verts, np.array([0, 0, 1.0]), texture=tex,
                texture_to_plane=np.vstack([to_table[0], to_table[1], 0.05 * to_table[2],
                                            to_table[2]]))
    got, depth = RgbdRenderer(K, 640, 480).render(T, [face])
    inside = object_mask(np.array([[-0.075, -0.055], [0.075, -0.055], [0.075, 0.055],
                                   [-0.075, 0.055]]), pose, K, T, 0.05, (480, 640))
    assert np.mean(np.abs(got[inside].astype(int) - want[inside].astype(int)) < 3) > 0.99
    assert np.allclose(depth[inside], 0.35, atol=1e-5)


def test_friction_measured_from_momentum_and_contact_forces_is_coulombs(sc):
    # Issue 8, item 2: the friction pybullet integrated (momentum change less the drive, the
    # fingers' forces as pybullet reports them) against Coulomb's sum at the twist and normal
    # loads pybullet ended each step with; a quick corner of bench sim's grid.
    r = fidelity.friction_grid(sc, {'foot_speed': (0.05,), 'mu_g': (0.8,),
                                    'time_step': (1 / 240,), 'centre': ('edge', 'far')})
    assert len(r['paths']) == 4 and all(row['steps'] > 20 for row in r['paths'])
    assert r['friction_force_err_pct_max'] <= 2.0
    assert r['friction_moment_err_pct_max'] <= 2.0
    assert r['friction_direction_err_deg_max'] <= 1.0


def test_the_coulomb_reference_is_the_right_one(sc):
    # Rotation about a far centre: the Coulomb sum drive_circle compares with is the one of
    # the rigid-plate loads to within the load transfer, and the measured friction agrees.
    s = fidelity.fidelity_scenario(sc)
    w = SimWorld(s)
    try:
        meas, coul, loads = fidelity.drive_circle(w, (0.0, -0.5), 'external', 0.02)
    finally:
        w.close()
    gr = ground_resultant(s.feet, s.support_weights, twist_about((0.0, -0.5)))
    np.testing.assert_allclose(coul.mean(axis=0)[:2], gr.force, rtol=0.02, atol=1e-3)
    np.testing.assert_allclose(meas.mean(axis=0), coul.mean(axis=0), rtol=0.01, atol=1e-4)
    np.testing.assert_allclose(loads.sum(axis=1), 0.65 * GRAVITY, rtol=1e-3)


def test_sub_threshold_step_loads_move_nothing_and_release_returns_nothing(sc):
    # Issue 8, item 1: Coulomb holds a load below the limit; the old predictor moved the
    # object 0.2-1.9 mm and jumped it back on release, the smoothed |v| crept 1.3 um/s.
    r = fidelity.step_load_creep(sc, fractions=(0.9, 0.99), hold=0.5, release=0.2,
                                 time_steps=(1 / 240, 1 / 60))
    assert len(r['rows']) == 8
    assert r['creep_mm_max'] < 1e-4 and r['release_jump_mm_max'] < 1e-4


def test_torque_limit_is_the_geometric_median_sum():
    # Two supports of 1 N at +-1 m: any centre between them gives 2 N m.
    assert fidelity.torque_limit([[1, 0], [-1, 0]], [1, 1]) == pytest.approx(2.0)
    # Three supports on an equilateral triangle of circumradius 1: the median is the centre.
    pts = [[math.cos(a), math.sin(a)] for a in (0, 2 * math.pi / 3, 4 * math.pi / 3)]
    assert fidelity.torque_limit(pts, [2, 2, 2]) == pytest.approx(6.0, rel=1e-6)


@pytest.mark.parametrize('poly', [None, 'hexagon'])
def test_collision_surface_is_the_polygon(sc, poly):
    # Issue 8, item 4: pybullet's 1 mm default margin on a GEOM_MESH put the surface outside.
    s = sc
    if poly == 'hexagon':
        hexagon = [[0.07 * math.cos(a), 0.07 * math.sin(a)] for a in np.arange(6) * math.pi / 3]
        s = scenario_with(sc, object__polygon=hexagon,
                          object__feet__positions=[[0.03, 0.03], [-0.03, 0.03], [0.0, -0.035]],
                          object__lead_blocks__cells=[])
    assert fidelity.collision_gap_errors(s) <= 5e-5


@pytest.mark.parametrize('mu_p', [0.2, 0.7])
def test_finger_slip_starts_at_the_coulomb_angle(sc, mu_p):
    # Issue 8, item 6: pybullet's cone friction at one finger, against atan(mu_p).
    onset = fidelity.finger_slip_onset(sc, mu_p, resolution=0.2)
    assert onset == pytest.approx(math.degrees(math.atan(mu_p)), abs=1.0)


def test_a_push_above_the_table_moves_weight_to_the_leading_feet(sc):
    # Issue 8, item 5: a 1 N push along +x at the top (z = 0.05 m), below the friction limit,
    # held by friction at table level: the leading feet (x = +0.07) carry F z / (2 * 0.14)
    # more each, the trailing ones that much less (statics about the table below the CoM).
    out = {}
    for mode in ('pybullet', 'rigid_plate'):
        w = SimWorld(sc, SimSettings.from_scenario(sc, normal_loads=mode))
        try:
            for _ in range(240):
                pos = w.p.getBasePositionAndOrientation(w.obj)[0]
                w.apply_external_wrench([1.0, 0.0], [pos[0], pos[1], sc.height])
                w.step()
            out[mode] = w.foot_loads()
            assert abs(w.object_pose()[0] - sc.initial_pose[0]) < 1e-7
        finally:
            w.close()
    d = 1.0 * sc.height / (2 * 0.14)
    lead = sc.feet[:, 0] > 0
    np.testing.assert_allclose(out['pybullet'], sc.support_loads + np.where(lead, d, -d),
                               rtol=5e-3)
    np.testing.assert_allclose(out['rigid_plate'], sc.support_loads)


def test_friction_fixed_point_converges_while_pushing_each_step_counted_and_bounded(sc):
    w = SimWorld(sc)
    try:
        x0, y0, _ = w.object_pose()
        start = (x0 - 0.095, y0 + 0.02)
        _approach(w, *start, 0.0, 0.08)
        _push(w, start, (1, 0.3), 0.03)
        assert w.object_pose()[0] > x0 + 0.02 and w.friction_unconverged <= 5
        s = w.friction_iteration_stats()
        assert 0 < s['coupled_steps'] <= s['steps'] == w.steps
        assert sum(s['histogram'].values()) == s['coupled_steps']
        assert 1 <= s['max'] <= w.settings.friction_max_iter
        assert 1.0 <= s['mean'] < 3.0      # the extrapolated first try: most steps take 1-2
        # a step left unconverged took the most tries (some that took them converged)
        assert s['unconverged'] <= s['histogram'].get(w.settings.friction_max_iter, 0)
    finally:
        w.close()


def test_a_jaw_closed_short_of_the_object_squeezes_it_with_both_drives_force(sc):
    # Commanded 1 cm narrower than the box, each finger's drive saturates at finger_force and
    # presses its face.  The object at rest: the fingers' planar forces and the table's friction
    # (the Coulomb step's, computed apart from pybullet's contacts) add up to nothing, and the
    # squeeze is the drive's force less at most what the table takes.
    w = SimWorld(sc)
    try:
        x0, y0, yaw0 = w.object_pose()
        width = float(np.ptp(sc.polygon.vertices[:, 1]))
        w.command_stroke(sc.gripper.max_stroke)
        w.command_tcp(x0, y0, w.top_z + 0.03, yaw0)
        w.step(int(0.4 / w.settings.time_step))
        w.command_tcp(x0, y0, 0.5 * w.top_z, yaw0)
        w.step(int(0.4 / w.settings.time_step))
        w.command_stroke(width - 0.01)
        w.step(int(0.5 / w.settings.time_step))
        assert all(w.fingers_in_contact())
        j = w.jaw_forces()
        force = w.settings.finger_force
        yaw = w.object_pose()[2]
        c, s_ = math.cos(yaw), math.sin(yaw)
        table = np.array([[c, -s_], [s_, c]]) @ w.ground_wrench[:2]     # object axes to table
        assert np.linalg.norm(j['forces'].sum(axis=0) + table) < 0.02 * force
        assert force - np.linalg.norm(table) - 0.02 * force <= j['squeeze'] <= force
        assert np.all(np.abs(j['normals'] - force) <= np.linalg.norm(table) + 0.02 * force)
    finally:
        w.close()


def test_fixed_camera_stays_put_while_the_wrist_moves(sc):
    w = SimWorld(sc, SimSettings.from_scenario(sc, camera_mount='fixed'))
    try:
        T0 = w.camera_matrix()
        w.command_tcp(0.4, 0.1, 0.2, 1.0)
        w.step(240)
        np.testing.assert_allclose(w.camera_matrix(), T0)
        np.testing.assert_allclose(T0[:3, 3], w.settings.camera_fixed)
        rgb, depth, T = w.render()
        mask = object_mask(sc.polygon.vertices, w.object_pose(), w.K, T, w.top_z, depth.shape)
        assert np.median(depth[mask]) == pytest.approx(T[2, 3] - sc.height, abs=1e-4)
    finally:
        w.close()


def test_same_scenario_and_seed_give_the_same_trial(sc):
    s = scenario_with(sc, camera__noise=4.0)
    runs = []
    for _ in range(2):
        w = SimWorld(s, seed=7)
        try:
            x0, y0, _ = w.object_pose()
            start = (x0 - 0.095, y0 + 0.02)
            _approach(w, *start, 0.0, 0.08)
            _push(w, start, (1, 0.2), 0.03)
            runs.append((w.object_pose(), w.render()[0]))
        finally:
            w.close()
    assert runs[0][0] == runs[1][0]
    assert np.array_equal(runs[0][1], runs[1][1])
    assert runs[0][0][0] > x0 + 0.02   # it was pushed


def test_contact_wrench_balances_the_ground_friction_with_finger_friction_in_play(sc):
    # Issue 8, item 3: a 25 deg push with mu_p 0.7 loads the finger tangentially; the
    # published contact wrench must balance the feet's friction (quasi-static, small inertia),
    # which had the wrong sign of its tangential part before.
    w = SimWorld(scenario_with(sc, mu_p=0.7))
    try:
        x0, y0, _ = w.object_pose()
        start = (x0 - 0.092, y0 - 0.07)   # finger 1 (TCP + 0.07 table y at yaw 0) on the CoM
        _approach(w, *start, 0.0, 0.14)
        a, h = math.radians(25.0), w.settings.time_step
        residual, contact = [], []
        for k in range(int(0.04 / 0.02 / h)):
            p = np.asarray(start) + [math.cos(a) * 0.02 * (k + 1) * h,
                                     math.sin(a) * 0.02 * (k + 1) * h]
            w.command_tcp(p[0], p[1], 0.015, 0.0)
            q0 = w.object_twist()
            w.step()
            if k < 200:
                continue
            yaw = w.object_pose()[2]
            c, s = math.cos(yaw), math.sin(yaw)
            gx, gy, _ = w.ground_wrench
            ground = np.array([c * gx - s * gy, s * gx + c * gy])
            inertia = w.mass[:2] * (w.object_twist()[:2] - q0[:2]) / h
            f = w.contact_wrench()[:2]
            residual.append(f + ground - inertia)
            contact.append(f)
        assert w.slip() < 2e-3
        f = np.mean(contact, axis=0)
        assert f[1] > 0.1   # the finger pushes the object toward +y as well as +x
        assert np.linalg.norm(np.mean(residual, axis=0)) < 0.05 * np.linalg.norm(f)
    finally:
        w.close()


def test_top_ranked_tec_configuration_turns_the_object_60_degrees(sc):
    # The selector's best configuration for the default goal, pushed open loop along the
    # circle in the simulator: within the paper's criteria (5 deg, 5 mm); the least sticking
    # reachable one is not.
    from tecpush_ros.bench.inprocess import tec_trial
    from tecpush_ros.core.tec import evaluate_candidates, NOT_STICKING
    cands = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights, sc.goal_twist(),
                                sc.mu_p, sc.gripper, resolution=0.01)
    bad = np.flatnonzero(cands.code == NOT_STICKING)
    results, dropped, normal_errors = [], [], []
    for i in (cands.ranked()[0], bad[np.argmin(cands.margin[bad])]):
        w = SimWorld(sc)
        step = w.step

        def measured_step(n=1, w=w, step=step):
            step(n)
            if not dropped:         # the good configuration: its contacts' normals
                normal_errors.append(np.nanmax(np.r_[w.finger_normal_errors(), -1.0]))
        w.step = measured_step
        try:
            results.append(tec_trial(w, cands.config(i), cands.stroke[i], sc.goal_centre,
                                     sc.goal_angle))
            dropped.append(w.stale_contacts_dropped)
        finally:
            w.close()
    good, worst = results
    assert good['success'], good
    assert dropped[0] == 0     # a sound sticking push has no stale finger contact to drop
    assert abs(good['yaw_error_deg']) < 1.0 and good['slip_mm'] < 2.0
    assert not worst['success'], worst
    # pybullet's finger contacts against the geometry's normal: a fresh contact has it; the
    # anchored points keep the normal they were made with while the object turns 60 deg,
    # up to the 60 deg at which they are dropped (doc/benchmarks.md: the stale normals)
    touching = [e for e in normal_errors if e >= 0.0]
    assert touching and touching[0] < 1.0
    assert 30.0 < max(touching) < 60.0


# bench plan's goal 19 (seed 0): a 165 deg turn, then the jaw opens and the gripper backs off.
LONG_TURN = """
camera: {cx: 320.0, cy: 240.0, fixed_position: [0.55, 0.0, 0.6], fx: 554.26, fy: 554.26,
  height: 480, mount: wrist, noise: 0.0, offset: [0.0, 0.0, -0.3], rate: 16.7, width: 640}
goal: {angle: -1.0471975511965976, rotation_centre: [-0.05, 0.198]}
gripper: {finger_height: 0.04, finger_radius: 0.01, max_stroke: 0.14, min_stroke: 0.0}
mu_g: 0.481
mu_p: rubber
name: long_turn
object:
  box_mass: 0.25
  feet:
    height: 0.004
    positions: [[0.0783, 0.0565], [-0.0764, 0.055], [-0.0783, -0.0515], [0.0679, -0.056]]
    radius: 0.006
  height: 0.05
  initial_pose: [0.5, 0.0, 0.0]
  lead_blocks: {cells: [[1, 3], [2, 1]], grid: [3, 4], mass: 0.2}
  polygon: [[0.08, -0.06], [0.08, 0.06], [-0.08, 0.06], [-0.08, -0.06]]
  texture: procedural
  texture_seed: 0
sim: {finger_force: 40.0, finger_speed: 0.1, friction_model: coulomb, max_angular_speed: 2.0,
  max_force: 80.0, max_speed: 0.25, time_step: 0.004166666666666667}
workspace: {x: [0.2, 0.85], y: [-0.4, 0.4], z: [0.002, 0.5]}
"""


def test_the_gripper_backing_off_after_a_long_turn_leaves_the_object_where_it_is():
    # pybullet kept a finger contact point's normal (-y of the table) from early in the turn;
    # backing off along the edge, the finger pushed the object 31 mm through it (25-31 mm in
    # five of bench plan's goals, all after turns of 140 deg or more).  Dropped by the
    # simulator (SimWorld._drop_stale_finger_contacts), the object stays where the turn left it.
    import yaml
    from tecpush_ros.bench.inprocess import se2_trial
    sc = scenario_from_dict(yaml.safe_load(LONG_TURN))
    goal = [0.31252386406330257, 0.06910268383870222, 2.8802707994731183]
    r = se2_trial(sc, goal, max_corrections=0, track=False)
    assert r['open_loop']['position_error_mm'] < 1.0, r['open_loop']
    assert abs(r['open_loop']['yaw_error_deg']) < 0.5, r['open_loop']


def test_periodic_schedule_as_in_its_docstring_drift_free_and_without_bursts():
    s = Periodic()   # the docstring's example: 50 Hz on 1/240 s steps
    assert [k for k in range(12) if s.due(k / 240.0, 50.0)] == [0, 5, 10]
    assert s.next == pytest.approx(0.06)
    # 16.7 Hz over 60 s of 1/240 s steps: event k at the first step at or after k / 16.7 s,
    # step ceil(240 k / 16.7), with no drift from the steps' rounding
    s, fired = Periodic(), []
    for k in range(240 * 60):
        if s.due(k / 240.0, 16.7):
            fired.append(k)
    expected = [math.ceil(240.0 * j / 16.7 - 1e-6) for j in range(1002)]
    assert fired == [k for k in expected if k < 240 * 60]
    assert len(fired) == 1002   # 60 s x 16.7 Hz, the first at 0
    # time jumps ahead 5 s: one event, then the period from there (no 49 old ones)
    s = Periodic()
    assert s.due(0.0, 10.0) and s.next == pytest.approx(0.1)
    assert s.due(5.0, 10.0) and s.next == pytest.approx(5.1)
    assert not s.due(5.05, 10.0)
    # a rate of zero is off and leaves the schedule as it was
    assert not s.due(6.0, 0.0) and s.next == pytest.approx(5.1)


def test_the_bound_client_binds_each_function_once_to_its_own_simulation():
    import pybullet
    a = BoundClient(connection_mode=pybullet.DIRECT)
    b = BoundClient(connection_mode=pybullet.DIRECT)
    try:
        count = a.getNumBodies
        assert a.getNumBodies is count and a.WORLD_FRAME == pybullet.WORLD_FRAME
        a.createMultiBody(1.0, a.createCollisionShape(a.GEOM_SPHERE, radius=0.1))
        assert count() == 1 and b.getNumBodies() == 0       # each its own simulation
    finally:
        b.disconnect()
        a.disconnect()
    assert a.getConnectionInfo()['isConnected'] == 0
