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

"""The pusher's and the selector's calls: one module for the nodes and the in-process loop."""

import ast
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from tecpush_ros.bench.loop import node_parameters
from tecpush_ros.core.motions import (edge_normal, gripper_from, motion_options, plan_limits,
                                      plan_motion, polygon_from, run_se2_steps, supports_from)
from tecpush_ros.core.pusher import check_plan, PlanRefused

PACKAGE = Path(__file__).resolve().parents[1] / 'tecpush_ros'
# what plans a motion or picks a configuration: only tecpush_ros.core.motions may call these
# for the nodes and the in-process loop
PLANNERS = {'plan_tec', 'plan_translate', 'plan_straight', 'step_motion',
            'translation_candidates', 'SE2Planner', 'Verdict', 'ParallelJawGripper'}
SHIPPED_AND_MEASURED = ('nodes/pusher.py', 'nodes/tec_selector.py', 'bench/loop.py')


def _planner_calls(source):
    """Return the names of PLANNERS that ``source`` calls (or takes as attributes)."""
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else getattr(f, 'attr', None)
            if name in PLANNERS:
                out.add(name)
    return out


def test_the_nodes_and_the_in_process_loop_plan_through_one_module():
    for rel in SHIPPED_AND_MEASURED:
        source = (PACKAGE / rel).read_text()
        assert _planner_calls(source) == set(), rel
        assert 'tecpush_ros.core.motions' in source, rel
    # the in-process pushes of bench pusher, bench plan and the estimation routine too
    source = (PACKAGE / 'bench/inprocess.py').read_text()
    assert _planner_calls(source) == {'SE2Planner'}     # se2_trial's planner takes the bench's
    # options; its steps are planned and run by core.motions


def test_the_rule_sees_a_planner_called_directly():
    assert _planner_calls('from x import plan_tec\nplan = plan_tec(1, 2)\n') == {'plan_tec'}
    assert _planner_calls('import m\np = m.step_motion(s)\n') == {'step_motion'}
    assert _planner_calls('plan_motion("tec", p)\n') == set()


@pytest.fixture(scope='module')
def pusher():
    """Give the pusher node's parameters on the default scenario, the object at (0.5, 0, 0)."""
    p = node_parameters('pusher', 'default')
    param = p.__getitem__
    gripper = gripper_from(param)
    polygon = polygon_from(param)
    points, weights = supports_from(param)
    pose = (0.5, 0.0, 0.0)
    limits = plan_limits(param, gripper)
    footprint = polygon.transformed(pose)

    def check(m):
        check_plan(m, limits, footprint, p['object.height'])
    return SimpleNamespace(p=p, gripper=gripper, polygon=polygon, points=points,
                           weights=weights, pose=pose, opts=motion_options(param), check=check,
                           tcp=(0.5, 0.0, 0.15, 0.0), stroke=gripper.max_stroke)


def _push_ends(plan):
    t0, t1 = plan.phase_times('push')
    return np.asarray(plan.sample(t0)[0]), np.asarray(plan.sample(t1)[0])


def test_a_translation_moves_the_tcp_by_the_displacement_while_it_pushes(pusher):
    p = dict(pusher.p, **{'translate.displacement': [0.03, -0.02]})
    plan, info = plan_motion('translate', p.__getitem__, pusher.tcp, pusher.stroke, pusher.pose,
                             pusher.polygon, pusher.points, pusher.weights, pusher.gripper,
                             pusher.opts, pusher.check)
    a, b = _push_ends(plan)
    np.testing.assert_allclose(b[:2] - a[:2], [0.03, -0.02], atol=1e-9)
    assert b[3] == pytest.approx(a[3])         # a translation keeps the TCP's yaw
    assert info['margin'] > 0


def test_a_straight_push_goes_along_the_inward_normal_and_off_the_boundary_is_refused(pusher):
    half = float(np.max(pusher.polygon.vertices[:, 0]))     # the edge x = +half
    p = dict(pusher.p, **{'straight.contact_point': [half, 0.01], 'straight.distance': 0.05})
    plan, _ = plan_motion('straight', p.__getitem__, pusher.tcp, pusher.stroke, pusher.pose,
                          pusher.polygon, None, None, pusher.gripper, pusher.opts, pusher.check)
    a, b = _push_ends(plan)
    np.testing.assert_allclose(b[:2] - a[:2], [-0.05, 0.0], atol=1e-9)    # the object at yaw 0
    np.testing.assert_allclose(edge_normal(pusher.polygon, np.array([half, 0.01])), [-1, 0],
                               atol=1e-12)
    p['straight.contact_point'] = [half - 0.01, 0.01]
    with pytest.raises(PlanRefused, match="not on the footprint's boundary"):
        plan_motion('straight', p.__getitem__, pusher.tcp, pusher.stroke, pusher.pose,
                    pusher.polygon, None, None, pusher.gripper, pusher.opts, pusher.check)


def test_a_straight_push_past_the_workspace_is_shortened_then_refused(pusher):
    """From the -x edge along +x: the finger's axis starts 0.09 m behind the object's origin."""
    half = float(np.max(pusher.polygon.vertices[:, 0]))
    p = dict(pusher.p, **{'straight.contact_point': [-half, 0.01], 'straight.distance': 0.05})
    start = pusher.pose[0] - half - pusher.gripper.finger_radius   # the finger's axis

    def plan_with_bound(x_hi):
        q = dict(p, **{'workspace.x': [0.2, x_hi]})
        limits = plan_limits(q.__getitem__, pusher.gripper)
        footprint = pusher.polygon.transformed(pusher.pose)
        return plan_motion('straight', q.__getitem__, (0.3, 0.0, 0.15, 0.0), pusher.stroke,
                           pusher.pose, pusher.polygon, None, None, pusher.gripper,
                           pusher.opts,
                           lambda m: check_plan(m, limits, footprint, q['object.height']))
    plan, info = plan_with_bound(0.85)                  # room for the whole 5 cm
    assert info['distance'] == 0.05
    # the finger axes must stay inside: 5 cm does not fit, 3.75 cm does (by hand)
    plan, info = plan_with_bound(start + 0.045)
    assert info['distance'] == pytest.approx(0.0375)
    a, b = _push_ends(plan)
    assert b[0] - a[0] == pytest.approx(0.0375, abs=1e-9)
    with pytest.raises(PlanRefused, match='workspace'):
        plan_with_bound(start + 0.02)                   # not even 2.5 cm: refused


def test_a_tec_plan_without_a_selection_is_refused_and_an_unknown_kind_is_an_error(pusher):
    args = (pusher.p.__getitem__, pusher.tcp, pusher.stroke, pusher.pose, pusher.polygon,
            pusher.points, pusher.weights, pusher.gripper, pusher.opts, pusher.check)
    with pytest.raises(PlanRefused, match='call tec_selector/select first'):
        plan_motion('tec', *args)
    with pytest.raises(ValueError, match='unknown motion kind'):
        plan_motion('spin', *args)


def test_an_se2_plan_stops_before_a_step_once_stopped_says_why():
    steps = [SimpleNamespace(kind='tec'), SimpleNamespace(kind='translate'),
             SimpleNamespace(kind='tec')]
    ran, why = [], [None]

    def run_step(k, step):
        ran.append(k)
        why[0] = 'requester left'           # after the first step, the caller leaves
        return {'success': True, 'slip_mm': 0.2 * (k + 1)}
    out = run_se2_steps(SimpleNamespace(steps=steps), run_step, lambda: why[0])
    assert ran == [0]
    assert (out['success'], out['failed_step'], out['reason']) == (
        False, 'step 2 (translate): plan', 'requester left')
    assert out['slip_mm'] == pytest.approx(0.2)
    out = run_se2_steps(SimpleNamespace(steps=steps), lambda k, s: {'success': True})
    assert out['success'] and len(out['steps']) == 3 and out['slip_mm'] is None
