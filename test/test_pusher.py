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

"""The pusher's plans, checks and watch (core), and their execution in the simulator."""

import math

import numpy as np
import pytest
from tecpush_ros.bench.inprocess import execute_plan
from tecpush_ros.core.estimation import pushing_finger
from tecpush_ros.core.geometry import path_around, Polygon, se2_compose, wrap_angle
from tecpush_ros.core.gripper import ParallelJawGripper
from tecpush_ros.core.pusher import (check_plan, finger_centres, MotionOptions, MotionPlan,
                                     plan_abort, plan_straight, plan_tec, plan_translate,
                                     PlanLimits, PlanRefused, StickingWatch)
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.core.tec import evaluate_candidates, NO_SPAN, TecConfig, translation_candidates
from tecpush_ros.sim.world import SimWorld

SQUARE = Polygon([[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1]])
CONFIG = TecConfig(np.array([0.0, -0.1]), np.array([0.1, 0.0]), np.array([0.0, 1.0]),
                   np.array([-1.0, 0.0]))
GRIPPER = ParallelJawGripper(0.3, 0.01)
STROKE = float(GRIPPER.stroke(CONFIG.cp1, CONFIG.n1, CONFIG.cp2, CONFIG.n2))
WIDE = PlanLimits(((-2.0, 2.0), (-2.0, 2.0), (0.0, 1.0)), GRIPPER, 1.0, 3.0)


def square_plan(angle, centre=(0.0, -0.3), pose=(0.5, 0.0, 0.3), **opts):
    return plan_tec((0.5, 0.0, 0.06, 0.0), 0.3, pose, CONFIG, STROKE, centre, angle, SQUARE,
                    GRIPPER, MotionOptions(**opts))


@pytest.mark.parametrize('angle', [math.pi / 3, -math.pi / 3, 2.5])
def test_tec_arc_geometry_is_exact(angle):
    pose = (0.5, 0.0, 0.3)
    plan = square_plan(angle, pose=pose, push_speed=0.025)
    t0, t1 = plan.phase_times('push')
    # the centre in the table frame, by hand: (0.5, 0) + R(0.3) (0, -0.3)
    c = np.array([0.5 + 0.3 * math.sin(0.3), -0.3 * math.cos(0.3)])
    assert np.allclose(plan.info['centre'], c, atol=1e-12)
    contact = np.asarray(plan.info['contact_tcp'])
    # the contact TCP by hand: fingers at (0, -0.11) and (0.11, 0) in the object frame
    assert np.allclose(contact, se2_compose(pose, (0.055, -0.055, 0.75 * math.pi)), atol=1e-12)
    ts = np.linspace(t0, t1, 41)
    tcp = np.array([plan.sample(t)[0] for t in ts])
    r = np.linalg.norm(tcp[:, :2] - c, axis=1)
    assert np.allclose(r, np.linalg.norm(contact[:2] - c), atol=1e-12)       # on the circle
    turned = np.unwrap(np.arctan2(tcp[:, 1] - c[1], tcp[:, 0] - c[0]))
    assert np.allclose(np.diff(turned), angle / 40, atol=1e-12)              # constant speed
    assert turned[-1] - turned[0] == pytest.approx(angle, abs=1e-12)         # whole angle
    assert np.allclose(tcp[:, 3] - tcp[0, 3], turned - turned[0], atol=1e-12)   # rigid turn
    assert np.allclose(tcp[:, 2], 0.012)       # the default push height of a TEC arc
    # farthest vertex (0.1, 0.1) or (-0.1, 0.1) is sqrt(0.01 + 0.16) m from (0, -0.3)
    assert t1 - t0 == pytest.approx(abs(angle) * math.sqrt(0.17) / 0.025, rel=1e-12)
    assert {s.stroke0 for s in plan.segments if s.phase == 'push'} == {STROKE}


def test_every_phase_in_order_and_fingers_clear_until_contact():
    plan = square_plan(math.pi / 3)
    phases = [s.phase for s in plan.segments]
    order = [p for i, p in enumerate(phases) if i == 0 or p != phases[i - 1]]
    assert order == ['lift', 'transfer', 'descend', 'approach', 'close', 'push',
                     'hold', 'release', 'retreat', 'clear']
    poly = SQUARE.transformed((0.5, 0.0, 0.3))
    check_plan(plan, WIDE, poly, 0.05)       # raises on a touch outside the contact phases
    t_close = plan.phase_times('close')[1]
    tcp, stroke, _ = plan.sample(t_close)
    d = poly.signed_distance(finger_centres(tcp, stroke))
    assert np.allclose(d, GRIPPER.finger_radius, atol=1e-9)    # both fingers just touch
    opened = plan.sample(plan.phase_times('approach')[0])[1]
    assert opened == pytest.approx(STROKE + 0.02)


def test_plans_outside_the_workspace_or_stroke_are_refused():
    plan = square_plan(math.pi / 2)
    tight = PlanLimits(((0.3, 0.8), (-0.4, 0.4), (0.0, 0.5)), GRIPPER)
    with pytest.raises(PlanRefused, match='push: .* leaves the workspace'):
        check_plan(plan, tight)
    small = ParallelJawGripper(0.1, 0.01)
    with pytest.raises(PlanRefused, match='outside the gripper range'):
        plan_tec((0.5, 0.0, 0.3, 0.0), 0.1, (0.5, 0.0, 0.0), CONFIG, STROKE, (0, -0.3), 1.0,
                 SQUARE, small)
    slow = PlanLimits(WIDE.workspace, GRIPPER, max_speed=0.01)
    with pytest.raises(PlanRefused, match='speed .* exceeds'):
        check_plan(plan, slow)
    for bad in (float('nan'), 0.0, 7.0):
        with pytest.raises(PlanRefused, match='angle'):
            square_plan(bad)
    with pytest.raises(PlanRefused, match='push_speed'):
        square_plan(1.0, push_speed=-1.0)
    with pytest.raises(PlanRefused, match='not reachable: too far'):
        check_plan(plan, PlanLimits(WIDE.workspace, GRIPPER, reachable=lambda tcp: 'too far'))


def test_an_approach_through_the_object_is_refused():
    # a contact pair on the far side of a thin object: the bisector approach is fine, but an
    # approach "against the force" from across the object passes through it
    plan = plan_tec((0.5, 0.0, 0.3, 0.0), 0.3, (0.5, 0.0, 0.0), CONFIG, STROKE, (0, -0.3), 1.0,
                    SQUARE, GRIPPER, force_direction=(-1.0, -1.0),
                    check=lambda p: check_plan(p, WIDE, SQUARE.transformed((0.5, 0, 0)), 0.05))
    assert plan.info['approach'] == 'bisector'
    with pytest.raises(PlanRefused, match='would hit the object'):
        plan_straight((0.5, 0.0, 0.3, 0.0), 0.3, (0.5, 0.0, 0.0), (0.0, -0.1), (0.0, 1.0),
                      0.05, GRIPPER, MotionOptions(approach_distance=0.001, push_height=0.01),
                      check=lambda p: check_plan(p, WIDE, Polygon(
                          [[0.1, -0.1], [0.1, 0.1], [-0.1, 0.1], [-0.1, -0.12]]).transformed(
                              (0.5, 0, 0)), 0.05))


def test_straight_push_geometry():
    plan = plan_straight((0.5, 0.0, 0.3, 0.0), 0.2, (0.5, 0.0, math.pi / 2), (0.0, -0.1),
                         (0.0, 1.0), 0.05, GRIPPER)
    t0, t1 = plan.phase_times('push')
    a, s, _ = plan.sample(t0)
    b, _, _ = plan.sample(t1)
    f = finger_centres(a, s)
    # object turned a quarter: the contact (0, -0.1) is at (0.6, 0), its normal along -x
    assert np.allclose(f[0], [0.61, 0.0], atol=1e-12)
    assert np.allclose(f[1], [0.61 + s, 0.0], atol=1e-12)    # finger 2 behind finger 1
    assert np.allclose(b[:2] - a[:2], [-0.05, 0.0], atol=1e-12)
    assert t1 - t0 == pytest.approx(0.05 / 0.02)


def test_a_wrist_turn_goes_on_through_the_descent_where_the_fingers_stay_clear():
    """
    A quarter turn of the wrist between two straight pushes, by hand (default options).

    From above the last push's retreat off the square's right edge to the next contact on its
    bottom edge, 5 cm from its corner: the TCP 15 mm behind finger 1 (the stroke 20 mm plus the
    10 mm clearance, halved), the pre-contact pose 30 mm further out at (0.55, -0.155), 0.220 m
    of travel at 0.25 m/s (0.880 s) and a turn of pi / 2 at 1.5 rad/s (1.047 s); the descent of
    0.085 m (0.09 to the push height 0.005) takes 0.34 s.  Turned above the object, travel and
    descent take 1.047 + 0.34 = 1.387 s; turned on through the descent, max(0.880 + 0.34,
    1.047) = 1.22 s, and the
    fingers are checked against the footprint all the way.  When the check refuses the turn
    below the top, the turn is made above it.  A straight push closes no jaw: its push follows
    the approach with no hold.
    """
    pose = (0.5, 0.0, 0.0)
    foot = SQUARE.transformed(pose)
    start = (0.5 + 0.13, 0.05, 0.09, math.pi / 2)      # above the last retreat, jaw as is

    def run(check):
        plan = plan_straight(start, 0.03, pose, (0.05, -0.1), (0.0, 1.0), 0.05, GRIPPER,
                             check=check)
        d = {}
        for seg in plan.segments:
            d[seg.phase] = d.get(seg.phase, 0.0) + seg.duration
        return plan, d

    plan, d = run(lambda p: check_plan(p, WIDE, foot, 0.05))
    yaw0, yaw1 = plan.segments[0].start[3], plan.segments[-1].end[3]
    turn = abs(wrap_angle(yaw1 - yaw0))
    assert turn == pytest.approx(math.pi / 2, abs=1e-9)
    travel = float(np.hypot(*(np.array(plan.info['contact_tcp'][:2]) + [0.0, -0.03]
                              - start[:2])))
    assert travel == pytest.approx(math.hypot(0.08, 0.205), abs=1e-9)      # 0.220 m
    assert d['transfer'] + d['descend'] == pytest.approx(
        max(travel / 0.25 + 0.085 / 0.25, turn / 1.5), abs=1e-6)

    def no_turn_below_top(p):      # refused below the top: the turn is made above, as before
        for seg in p.segments:
            if seg.phase == 'descend' and seg.end[3] != seg.start[3]:
                raise PlanRefused('turns below the top')
        check_plan(p, WIDE, foot, 0.05)
    _, d_above = run(no_turn_below_top)
    assert d_above['transfer'] == pytest.approx(max(travel / 0.25, turn / 1.5), abs=1e-6)
    assert d_above['descend'] == pytest.approx(0.085 / 0.25, abs=1e-6)
    # the approach's slow last 5 mm runs straight into the push: no hold between them
    phases = [seg.phase for seg in plan.segments]
    k = phases.index('push')
    assert phases[k - 1] == 'approach' and plan.segments[k - 1].duration == pytest.approx(
        0.005 / 0.02)


def test_a_transfer_between_neighbouring_sites_goes_low_where_the_fingers_keep_clear():
    """
    From one straight push's retreat to the next push's contact, by hand (default options).

    The square at (0.5, 0, 0); the last push's retreat 30 mm out of its bottom edge at x 0.45
    (TCP (0.45, -0.155), fingertips at the push height 0.005 m, finger 1 30 mm from the edge).
    The next contact on the same edge at x 0.55: its pre-contact pose (0.55, -0.155) is 0.1 m
    along the edge, 0.4 s at 0.25 m/s at the same height, with no lift (0.34 s) and no descent
    (0.34 s): finger 1 keeps 30 mm from the edge, over the 10 mm clearance.  A clearance of
    35 mm refuses that route (the plan lifts); 25 mm takes it.  To the right edge the straight
    line cuts the corner: the plan lifts.  A checked plan ends at its retreat, low.
    """
    pose = (0.5, 0.0, 0.0)
    foot = SQUARE.transformed(pose)
    start = (0.45, -0.155, 0.005, 0.0)

    def plan(cp, n, **opts):
        return plan_straight(start, 0.03, pose, cp, n, 0.05, GRIPPER, MotionOptions(**opts),
                             check=lambda p: check_plan(p, WIDE, foot, 0.05))

    def phases(p):
        return [seg.phase for seg in p.segments]

    low = plan((0.05, -0.1), (0.0, 1.0))
    assert low.info['route'] == 'low'
    assert 'lift' not in phases(low) and 'descend' not in phases(low)
    assert low.segments[0].phase == 'transfer'
    assert low.segments[0].duration == pytest.approx(0.1 / 0.25, abs=1e-9)
    assert np.allclose(low.segments[0].end, [0.55, -0.155, 0.005, 0.0], atol=1e-12)
    assert phases(low)[-1] == 'retreat' and low.end_tcp()[2] == pytest.approx(0.005)
    lifted = plan((0.05, -0.1), (0.0, 1.0), transfer_clearance=0.0)    # 0: always lift
    assert lifted.info['route'] != 'low'
    assert phases(lifted)[:3] == ['lift', 'transfer', 'descend']
    assert lifted.duration - low.duration == pytest.approx(2 * 0.085 / 0.25, abs=1e-9)
    assert plan((0.05, -0.1), (0.0, 1.0), transfer_clearance=0.025).info['route'] == 'low'
    assert plan((0.05, -0.1), (0.0, 1.0), transfer_clearance=0.035).info['route'] != 'low'
    with pytest.raises(PlanRefused,
                       match=r'transfer: finger 1 passes 30.0 mm .* \(clearance 35.0 mm\)'):
        check_plan(MotionPlan('straight', low.segments, {'transfer_clearance': 0.035}), WIDE,
                   foot, 0.05)
    corner = plan((0.1, 0.05), (-1.0, 0.0))
    assert corner.info['route'] != 'low' and phases(corner)[0] == 'lift'
    # given the footprint, the transfer goes round the corner, the TCP 10 + 10 + 15 + 1 mm
    # from it, turning the wrist in proportion to the way
    around = plan_straight(start, 0.03, pose, (0.1, 0.05), (-1.0, 0.0), 0.05, GRIPPER,
                           check=lambda p: check_plan(p, WIDE, foot, 0.05), polygon=SQUARE)
    assert around.info['route'] == 'low' and 'lift' not in phases(around)
    legs = [seg for seg in around.segments if seg.phase == 'transfer']
    ends = np.array([seg.end[:2] for seg in legs[:-1]])
    assert np.allclose(ends, path_around(foot, start[:2], legs[-1].end[:2], 0.036))
    assert np.all(foot.signed_distance(ends) >= 0.036 - 1e-9)
    way = sum(float(np.hypot(*(seg.end[:2] - seg.start[:2]))) for seg in legs)
    turn = abs(legs[-1].end[3] - start[3])
    assert sum(seg.duration for seg in legs) == pytest.approx(max(way / 0.25, turn / 1.5))
    unchecked = plan_straight(start, 0.03, pose, (0.05, -0.1), (0.0, 1.0), 0.05, GRIPPER)
    assert phases(unchecked)[0] == 'lift' and phases(unchecked)[-1] == 'clear'


def test_a_stop_in_free_travel_lifts_at_once_and_a_stop_in_a_push_backs_off_first():
    """
    The way out of a straight push's plan, by phase (:func:`plan_abort`).

    Stopped halfway along a low transfer beside the square (TCP (0.5, -0.155) at the push
    height 0.005 m), it lifts straight up to the transfer height 0.09 m (0.085 m at 0.25 m/s,
    0.34 s): backing off along the next push's normal there would be a guess.  Stopped in
    the push, finger 1 on the edge, it backs off 30 mm along the normal at the approach speed
    (1.5 s), then lifts.
    """
    pose = (0.5, 0.0, 0.0)
    plan = plan_straight((0.45, -0.155, 0.005, 0.0), 0.03, pose, (0.05, -0.1), (0.0, 1.0), 0.05,
                         GRIPPER, check=lambda p: check_plan(p, WIDE, SQUARE.transformed(pose),
                                                             0.05))
    assert plan.info['route'] == 'low'
    tcp, stroke, phase = plan.sample(0.5 * plan.phase_times('transfer')[1])
    assert phase == 'transfer'
    out = plan_abort(plan, tcp, stroke, GRIPPER, phase=phase)
    assert [seg.phase for seg in out.segments] == ['clear']
    assert np.allclose(out.end_tcp(), [0.5, -0.155, 0.09, 0.0], atol=1e-12)
    assert out.duration == pytest.approx(0.085 / 0.25)
    tcp, stroke, phase = plan.sample(sum(plan.phase_times('push')) / 2)
    out = plan_abort(plan, tcp, stroke, GRIPPER, phase=phase)
    assert [seg.phase for seg in out.segments] == ['retreat', 'clear']
    assert out.segments[0].duration == pytest.approx(0.03 / 0.02)
    assert np.allclose(out.segments[0].end[:2] - tcp[:2], [0.0, -0.03], atol=1e-12)


def test_straight_pushes_all_round_keep_the_tcp_yaw_within_a_quarter_turn():
    pose = (0.5, 0.0, 0.3)
    used = set()
    for n, side in [(n, side) for n in ((-1.0, 0.0), (0.0, -1.0), (1.0, 0.0), (0.0, 1.0))
                    for side in (-0.05, 0.05)]:       # two contacts on each edge, inward normals
        n = np.array(n)
        cp = -0.1 * n + side * np.array([-n[1], n[0]])
        plan = plan_straight((0.5, 0.0, 0.3, 0.0), 0.2, pose, cp, n, 0.05, GRIPPER,
                             yaw_reference=0.2)
        t0, _ = plan.phase_times('push')
        tcp, stroke, _ = plan.sample(t0)
        assert abs(wrap_angle(tcp[3] - 0.2)) <= math.pi / 2 + 1e-9
        front = plan.info['finger'] - 1
        used.add(front)
        f = finger_centres(tcp, stroke)
        c, s_ = math.cos(pose[2]), math.sin(pose[2])
        n_tab = np.array([c * n[0] - s_ * n[1], s_ * n[0] + c * n[1]])
        cp_tab = se2_compose(pose, (cp[0], cp[1], 0.0))[:2]
        # the front finger touches the contact from outside; the other is a stroke behind it
        assert np.allclose(f[front], cp_tab - GRIPPER.finger_radius * n_tab, atol=1e-9)
        assert np.allclose(f[1 - front], f[front] - stroke * n_tab, atol=1e-9)
        assert pushing_finger([pose[:2]], f[None]) == front
    assert used == {0, 1}


def test_watch_fires_on_slip_and_on_lost_tracking():
    w = StickingWatch(0.005, math.radians(5.0), 0.5)
    w.begin(0.0)
    assert w.lost(0.4) is None
    assert 'tracking lost' in w.lost(0.6)
    obj = (0.6, 0.1, 0.2)
    assert w.update(0.1, (0.5, 0.0, 0.0), obj) is None
    # the gripper carries the object rigidly: no slip, whatever the motion
    moved = se2_compose((0.1, -0.2, 1.0), (0.5, 0.0, 0.0))
    carried = se2_compose((0.1, -0.2, 1.0), obj)
    assert w.update(0.2, moved, carried) is None and w.position < 1e-12
    # the object turns 6 deg about its own origin in the gripper: yaw slip
    assert 'slip' in w.update(0.3, (0.5, 0.0, 0.0), (0.6, 0.1, 0.2 + math.radians(6)))
    assert w.lost(0.7) is None       # a pose at 0.3 s: not silent for 0.5 s yet


@pytest.fixture(scope='module')
def sc():
    return load_scenario('default')


def limits_of(sc):
    ws = sc.raw['workspace']
    return PlanLimits((tuple(ws['x']), tuple(ws['y']), tuple(ws['z'])), sc.gripper)


def run_tec(sc, index, cands, speed=0.04):
    world = SimWorld(sc)
    try:
        x, y, z, yaw = world.tcp_pose()
        pose = world.object_pose()
        poly = sc.polygon.transformed(pose)
        plan = plan_tec((x, y, z, yaw), world.stroke(), pose, cands.config(index),
                        float(cands.stroke[index]), sc.goal_centre, sc.goal_angle, sc.polygon,
                        sc.gripper, MotionOptions(push_speed=speed),
                        force_direction=cands.info['wrench'][:2],
                        check=lambda p: check_plan(p, limits_of(sc), poly, sc.height))
        return execute_plan(world, plan, StickingWatch())
    finally:
        world.close()


def test_selected_configuration_sticks_and_a_non_spanning_one_is_caught(sc):
    cands = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights, sc.goal_twist(),
                                sc.mu_p, sc.gripper, resolution=0.01)
    best = run_tec(sc, int(cands.ranked()[0]), cands)
    yaw_err = math.degrees(wrap_angle(best['end_pose'][2] - best['start_pose'][2]
                                      - sc.goal_angle))
    assert best['completed'], best['reason']
    assert abs(yaw_err) < 1.0 and best['slip_mm'] < 1.0 and best['path_max_mm'] < 2.0
    # a pair whose normals cannot span the required force (edges 2 and 3): the object slides
    # out of the grip and the watch stops the push long before its end
    bad = [int(i) for i in np.flatnonzero(cands.code == NO_SPAN) if list(cands.edges[i]) ==
           [2, 3]]
    r = run_tec(sc, bad[len(bad) // 2], cands)
    assert not r['completed'] and r['failed_phase'] == 'push' and 'slip' in r['reason']
    assert abs(r['end_pose'][2] - r['start_pose'][2]) < math.radians(10)


def test_straight_push_moves_the_object_along_the_normal(sc):
    world = SimWorld(sc)
    try:
        x, y, z, yaw = world.tcp_pose()
        pose = world.object_pose()
        # middle of the -y edge, through the centre of mass's line? the CoM is at the centroid
        com = sc.com
        plan = plan_straight((x, y, z, yaw), world.stroke(), pose, (com[0], -0.06), (0, 1),
                             0.05, sc.gripper, MotionOptions(push_speed=0.02),
                             check=lambda p: check_plan(p, limits_of(sc),
                                                        sc.polygon.transformed(pose), sc.height))
        r = execute_plan(world, plan)
    finally:
        world.close()
    d = np.subtract(r['end_pose'], r['start_pose'])
    assert r['completed']
    assert d[1] == pytest.approx(0.05, abs=0.002) and abs(d[0]) < 0.002
    assert abs(math.degrees(d[2])) < 1.0


def test_zmtep_translation_keeps_the_yaw(sc):
    direction = np.array([1.0, 0.6]) / math.hypot(1.0, 0.6)
    cands = translation_candidates(sc.polygon, sc.feet, sc.support_weights, direction,
                                   sc.mu_p, sc.gripper, resolution=0.01)
    i = int(cands.ranked()[0])
    cfg = cands.config(i)
    # ZMTEP: the normals' lines meet on the line through the CoM along the motion
    x = cfg.intersection() - sc.com
    assert abs(x[0] * direction[1] - x[1] * direction[0]) < 0.002
    world = SimWorld(sc)
    try:
        tx, ty, tz, tyaw = world.tcp_pose()
        pose = world.object_pose()
        plan = plan_translate((tx, ty, tz, tyaw), world.stroke(), pose, cfg,
                              float(cands.stroke[i]), 0.06 * direction, sc.gripper,
                              MotionOptions(push_speed=0.02),
                              force_direction=cands.info['wrench'][:2],
                              check=lambda p: check_plan(p, limits_of(sc),
                                                         sc.polygon.transformed(pose),
                                                         sc.height))
        r = execute_plan(world, plan, StickingWatch())
    finally:
        world.close()
    d = np.subtract(r['end_pose'], r['start_pose'])
    assert r['completed'], r['reason']
    assert abs(math.degrees(d[2])) < 1.0
    assert np.allclose(d[:2], 0.06 * direction, atol=0.002)
