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

"""SE(2) plans: TEC turns about chosen centres and ZMTEP translations, and corrections."""

import math

import numpy as np
import pytest
from tecpush_ros.bench.tec import lp_sticks
from tecpush_ros.core.mechanics import ground_resultant, twist_about
from tecpush_ros.core.planning import check_motions, goal_error, SE2Planner
from tecpush_ros.core.pusher import MotionOptions, PlanLimits, PlanRefused
from tecpush_ros.core.scenario import load_scenario

SC = load_scenario('default')
WS = SC.raw['workspace']
START = np.array([0.5, 0.0, 0.0])


def _planner(**kwargs):
    """Return a planner of the default scenario (true supports) in its workspace."""
    kwargs.setdefault('workspace', (WS['x'], WS['y']))
    return SE2Planner(SC.polygon, SC.feet, SC.support_weights, SC.mu_p, SC.gripper, **kwargs)


def _normals_meet(c):
    """Return the point where the contact normals' lines meet (a direct 2x2 solve)."""
    a = np.column_stack([c.n1, -np.asarray(c.n2)])
    s = np.linalg.solve(a, np.asarray(c.cp2) - np.asarray(c.cp1))
    return np.asarray(c.cp1) + s[0] * np.asarray(c.n1)


def _apply(step, pose):
    """Return ``pose`` after ``step``, by hand: a rotation matrix about the table-frame centre."""
    x, y, th = pose
    if step.kind == 'translate':
        return np.array([x + step.displacement[0], y + step.displacement[1], th])
    c = np.array([x, y]) + np.array([[math.cos(th), -math.sin(th)],
                                     [math.sin(th), math.cos(th)]]) @ step.centre
    a = step.angle
    r = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    p = c + r @ (np.array([x, y]) - c)
    return np.array([p[0], p[1], th + a])


def test_a_pure_translation_is_one_zmtep_step_through_the_com():
    goal = START + [0.05, 0.03, 0.0]
    plan = _planner().plan(START, goal)
    assert [s.kind for s in plan.steps] == ['translate']
    s = plan.steps[0]
    assert s.displacement == pytest.approx([0.05, 0.03], abs=1e-12)
    # ZMTEP: the normals meet on the line through the CoM (the centroid: equal loads) along
    # the motion, within the selector's concurrency tolerance (2 mm)
    x = _normals_meet(s.config)
    d = np.array([0.05, 0.03]) / np.hypot(0.05, 0.03)
    assert abs(x[0] * d[1] - x[1] * d[0]) < 0.002
    assert np.allclose(plan.end, goal) and s.margin > 0


def test_a_turn_about_a_feasible_fixed_point_is_one_step_on_l_g():
    # the default goal: 60 deg about a point 0.25 m to the object's right
    c_tab = np.array([0.5, -0.25])
    r = np.array([[0.5, -math.sqrt(3) / 2], [math.sqrt(3) / 2, 0.5]])
    p = c_tab + r @ (START[:2] - c_tab)
    goal = np.array([p[0], p[1], math.pi / 3])
    plan = _planner().plan(START, goal)
    assert len(plan.steps) == 1 and plan.steps[0].kind == 'rotate'
    s = plan.steps[0]
    assert s.centre == pytest.approx([0.0, -0.25], abs=1e-9)
    assert s.angle == pytest.approx(math.pi / 3)
    # it sticks: an LP (scipy HiGHS, not the core's closed form) finds contact forces in the
    # two friction cones that give the wrench this turn needs, and not without the cones
    # when the normals do not meet on l_g
    res = ground_resultant(SC.feet, SC.support_weights, twist_about((0.0, -0.25), 1.0))
    c = s.config
    args = (np.asarray(c.cp1), np.asarray(c.n1), np.asarray(c.cp2), np.asarray(c.n2),
            res.required_wrench)
    assert lp_sticks(*args, SC.mu_p, np.zeros(2), 0.1)
    off = float(res.l_g().distance(_normals_meet(c)[None])[0])
    assert off < 0.002 or not lp_sticks(*args, 0.0, np.zeros(2), 0.1)
    assert np.allclose(_apply(s, START), goal, atol=1e-12)


def test_a_turn_in_place_needs_two_steps_that_compose_to_the_goal():
    goal = START + [0.0, 0.0, math.pi / 2]
    planner = _planner()
    # about the CoM the feet's friction is a pure moment: no two-edge contact gives it
    res = ground_resultant(SC.feet, SC.support_weights, twist_about((0.0, 0.0), 1.0))
    assert np.hypot(*res.force) < 1e-9
    assert isinstance(planner.rotation((0.0, 0.0), 1.0), str)
    plan = planner.plan(START, goal)
    assert len(plan.steps) == 2 and {s.kind for s in plan.steps} == {'rotate', 'translate'}
    pose = START
    for s in plan.steps:
        assert np.allclose(s.start, pose, atol=1e-12)
        pose = _apply(s, pose)
    yaw, pos = goal_error(pose, goal)
    assert abs(yaw) < 1e-12 and pos < 1e-12
    assert plan.weakest_margin == min(s.margin for s in plan.steps) > 0
    d = plan.as_dict()
    assert [s['kind'] for s in d['steps']] == [s.kind for s in plan.steps]
    assert all('margin' in s and 'config' in s for s in d['steps'])


def test_goals_outside_the_workspace_or_out_of_reach_are_refused_with_the_reason():
    with pytest.raises(PlanRefused, match='goal is outside the workspace: the object origin'):
        _planner().plan(START, (0.9, 0.0, 0.0))
    # a workspace that holds the object at the start and turned in place, but no detour
    tight = ((0.37, 0.63), (-0.13, 0.13))
    with pytest.raises(PlanRefused, match='no plan reaches the goal.*(turn|translation)'):
        _planner(workspace=tight).plan(START, START + [0.0, 0.0, math.pi / 2])
    with pytest.raises(PlanRefused, match='finite'):
        _planner().plan(START, (0.5, float('nan'), 0.0))
    with pytest.raises(ValueError, match='weights'):
        SE2Planner(SC.polygon, SC.feet, [1.0], SC.mu_p, SC.gripper)
    with pytest.raises(ValueError, match='step_cost'):
        _planner(step_cost=-1.0)


def test_at_the_goal_the_plan_is_empty():
    plan = _planner().plan(START, START + [1e-5, 0.0, 1e-5])
    assert plan.steps == [] and plan.info['label'] == 'at the goal'


def test_the_score_trades_margin_for_steps_and_path_length():
    goal = START + [0.0, 0.0, math.pi / 2]
    c = np.array([0.5, -0.2])
    r = np.array([[0.0, -1.0], [1.0, 0.0]])
    p = c + r @ (START[:2] - c)
    goal = np.array([p[0], p[1], math.pi / 2])
    direct = _planner().plan(START, goal)
    assert len(direct.steps) == 1
    # with no cap on the margin's worth, a detour with a larger weakest margin wins
    greedy = _planner(margin_enough=10.0).plan(START, goal)
    assert len(greedy.steps) == 2 and greedy.weakest_margin > direct.weakest_margin
    assert greedy.path_length > direct.path_length


def test_validate_has_the_last_word():
    goal = START + [0.0, 0.0, math.pi / 2]
    seen = []

    def no_translate_first(plan):
        seen.append(plan.info['label'])
        if plan.steps[0].kind == 'translate':
            raise PlanRefused('test: no translation first')
    plan = _planner().plan(START, goal, no_translate_first)
    assert plan.steps[0].kind == 'rotate' and seen[-1] == 'turn, then translate'

    def never(plan):
        raise PlanRefused('test: the arm says no')
    with pytest.raises(PlanRefused, match='refused.*the arm says no'):
        _planner().plan(START, goal, never)


def test_check_motions_chains_the_pushers_plans_and_names_a_refused_step():
    goal = START + [0.0, 0.0, math.pi / 2]
    plan = _planner().plan(START, goal)
    limits = PlanLimits((tuple(WS['x']), tuple(WS['y']), tuple(WS['z'])), SC.gripper)
    tcp = (0.5, 0.0, 0.15, 0.0)
    motions = check_motions(plan, tcp, SC.gripper.max_stroke, SC.polygon, SC.height,
                            SC.gripper, MotionOptions(), limits)
    assert [m.kind for m in motions] == ['tec' if s.kind == 'rotate' else 'translate'
                                         for s in plan.steps]
    assert np.allclose(motions[1].sample(0.0)[0], motions[0].end_tcp())
    slow = PlanLimits(limits.workspace, SC.gripper, max_speed=0.001)
    with pytest.raises(PlanRefused, match='step 1'):
        check_motions(plan, tcp, SC.gripper.max_stroke, SC.polygon, SC.height, SC.gripper,
                      MotionOptions(), slow)


def test_a_correction_removes_an_injected_error_in_the_simulator():
    """After the plan a shove moves the object ~5 mm; one correction puts it back."""
    from tecpush_ros.bench.inprocess import se2_trial

    def shove(world):
        for _ in range(int(0.08 / world.settings.time_step)):
            world.apply_external_wrench((0.0, 6.0))
            world.step()
        world.step(int(0.5 / world.settings.time_step))

    goal = START + [0.03, 0.02, 0.0]       # a translation: the quickest plan
    r = se2_trial(SC, goal, max_corrections=1, push_speed=0.04, disturb=shove)
    assert r['failed'] is None, r['failed']
    assert r['open_loop']['position_error_mm'] > 2.0       # the shove, on the truth
    assert r['corrections'] == 1 and len(r['plans']) == 2
    assert r['position_error_mm'] < 0.7 and abs(r['yaw_error_deg']) < 0.3
    assert r['reached']
