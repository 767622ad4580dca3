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

"""The tec_selector node over real rclpy: services, latched topics, bad input."""

import json
import time

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseArray, PoseStamped
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
from tecpush_ros.core.geometry import Polygon
from tecpush_ros.core.gripper import ParallelJawGripper
from tecpush_ros.core.mechanics import twist_about
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.core.tec import (evaluate_candidates, evaluate_robust, GRIP_FORCE_RATIO,
                                  next_ranked, Verdict)
from tecpush_ros.nodes.tec_selector import TecSelector
from tecpush_ros.ros.conversions import (pose2d_to_pose, pose_array_to_tec, samples_to_cloud,
                                         supports_to_cloud)
from visualization_msgs.msg import MarkerArray

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)


class Harness:
    """A selector and a client node on one executor."""

    def __init__(self, **node_kwargs):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = TecSelector(context=self.context, **node_kwargs)
        self.client = rclpy.create_node('test_client', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.client)
        self.got = {'selected': [], 'stroke': [], 'markers': []}
        self.client.create_subscription(PoseArray, 'tec/selected',
                                        self.got['selected'].append, LATCHED)
        self.client.create_subscription(Float64, 'tec/stroke', self.got['stroke'].append,
                                        LATCHED)
        self.client.create_subscription(MarkerArray, 'tec/candidates',
                                        self.got['markers'].append, LATCHED)
        self.select_cli = self.client.create_client(Trigger, 'tec_selector/select')
        self.next_cli = self.client.create_client(Trigger, 'tec_selector/select_next')

    def spin_until(self, pred, timeout=10.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end and not pred():
            self.executor.spin_once(timeout_sec=0.05)
        return pred()

    def select(self, cli=None):
        cli = cli or self.select_cli
        assert cli.wait_for_service(timeout_sec=5.0)
        fut = cli.call_async(Trigger.Request())
        assert self.spin_until(fut.done)
        res = fut.result()
        return res.success, json.loads(res.message)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.client.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def h():
    harness = Harness()
    yield harness
    harness.close()


def test_select_publishes_latched_choice(h):
    ok, summary = h.select()
    assert ok and summary['success'] and summary['supports'] == 'parameters'
    assert summary['achievable'] > 0 and summary['margin'] > 0
    assert h.spin_until(lambda: h.got['selected'] and h.got['stroke'] and h.got['markers'])
    cp1, n1, cp2, n2 = pose_array_to_tec(h.got['selected'][-1])
    np.testing.assert_allclose(cp1, summary['config']['cp1'], atol=1e-6)
    np.testing.assert_allclose(n2, summary['config']['n2'], atol=1e-6)
    assert h.got['stroke'][-1].data == pytest.approx(summary['config']['stroke'], abs=1e-6)
    assert h.got['stroke'][-1].data <= 0.14
    namespaces = {m.ns for m in h.got['markers'][-1].markers}
    assert {'object', 'supports', 'rotation_centre', 'path', 'required_force', 'contacts',
            'intersections', 'selected'} <= namespaces
    # a late subscriber still gets the choice (transient-local)
    late = []
    h.client.create_subscription(PoseArray, 'tec/selected', late.append, LATCHED)
    assert h.spin_until(lambda: late)


def _selected_marker_at(markers, cands, i):
    """Tell whether the ``selected`` marker of a MarkerArray is at candidate ``i``'s contacts."""
    sel = [m for m in markers.markers if m.ns == 'selected']
    if len(sel) != 1:
        return False
    pts = [(p.x, p.y) for p in sel[0].points]
    return np.allclose(pts, [cands.cp1[i], cands.cp2[i]], atol=1e-6)


def test_select_next_publishes_the_next_ranked_unlike_those_tried_until_none_is_left(h):
    ok, res = h.select(h.next_cli)
    assert not ok and 'call ~/select first' in res['reason']
    ok, best = h.select()
    assert ok and best['rank'] == 0
    # the core's ranking of the configured scene, by an independent call
    sc = load_scenario('default')
    cands = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights, sc.goal_twist(),
                                sc.mu_p, sc.gripper)
    ranked = [int(i) for i in cands.ranked()]
    assert best['index'] == ranked[0]
    tried = [best['index']]
    while True:
        n_before = len(h.got['selected'])
        ok, nxt = h.select(h.next_cli)
        expect = next_ranked(cands, tried, 0.02)
        if expect is None:
            break
        assert ok and nxt['index'] == expect and nxt['rank'] == ranked.index(expect), nxt
        assert nxt['tried'] == len(tried) + 1 and nxt['margin'] > 0
        tried.append(expect)
        # published, latched: the pusher executes this one next
        assert h.spin_until(lambda: len(h.got['selected']) > n_before)
        cp1, _, cp2, _ = pose_array_to_tec(h.got['selected'][-1])
        np.testing.assert_allclose(cp1, cands.cp1[expect], atol=1e-6)
        np.testing.assert_allclose(cp2, cands.cp2[expect], atol=1e-6)
        assert h.spin_until(lambda: h.got['stroke'][-1].data == pytest.approx(
            cands.stroke[expect], abs=1e-6))
        # and the markers show it as the selected one
        assert h.spin_until(lambda: _selected_marker_at(h.got['markers'][-1], cands, expect))
    assert not ok and 'no achievable configuration unlike the' in nxt['reason'], nxt
    assert nxt['tried'] == len(tried) >= 2
    # every contact of one published is 2 cm or more from those of the others
    for a in tried:
        for b in tried:
            if a != b:
                assert min(np.linalg.norm(p - q) for p in (cands.cp1[a], cands.cp2[a])
                           for q in (cands.cp1[b], cands.cp2[b])) >= 0.02 - 1e-12
    # a new selection starts again from the best
    ok, again = h.select()
    assert again['index'] == ranked[0]
    ok, nxt = h.select(h.next_cli)
    assert ok and nxt['index'] == tried[1]


def test_support_estimate_replaces_configured_supports(h):
    ok, before = h.select()
    pub = h.client.create_publisher(PointCloud2, 'friction/support_points', LATCHED)
    feet = np.array([[0.07, 0.05], [-0.07, 0.05], [-0.07, -0.05], [0.07, -0.05]])
    pub.publish(supports_to_cloud(feet, [0.9, 0.1, 0.1, 0.9]))
    assert h.spin_until(lambda: h.node._supports is not None)
    ok, after = h.select()
    assert after['supports'] == 'friction/support_points'
    assert after['reasons'] != before['reasons']


def test_the_estimates_samples_give_a_probability_and_a_robust_choice(h):
    """Samples stamped as the supports: the uncertainty set of the core, point or robust."""
    feet = np.array([[0.07, 0.05], [-0.07, 0.05], [-0.07, -0.05], [0.07, -0.05]])
    point = np.full(4, 0.478)
    rng = np.random.default_rng(0)
    samples = [(feet, point * rng.uniform(0.3, 1.7, 4)) for _ in range(4)]
    assert h.node.set_parameters([Parameter('selection', value='robust')])[0].successful
    ok, ans = h.select()     # robust without samples: over the pusher friction alone, says why
    assert ok and ans['uncertainty_set'] == 2 and ans['selection'] == 'robust'
    assert ans['uncertainty'] == 'the supports come from the parameters'
    assert ans['success_probability'] == 1.0
    stamp = Time(sec=7, nanosec=5)
    pub = h.client.create_publisher(PointCloud2, 'friction/support_points', LATCHED)
    spub = h.client.create_publisher(PointCloud2, 'friction/support_samples', LATCHED)
    pub.publish(supports_to_cloud(feet, point, 'object', stamp))
    spub.publish(samples_to_cloud(samples, 'object', Time(sec=6)))     # an older estimate's
    assert h.spin_until(lambda: h.node._supports is not None and h.node._samples is not None)
    ok, ans = h.select()
    assert ok and ans['uncertainty_set'] == 2
    assert 'not stamped as the friction/support_points in use' in ans['uncertainty']
    spub.publish(samples_to_cloud(samples, 'object', stamp))
    assert h.spin_until(lambda: h.node._samples[0].stamp.sec == 7)
    polygon = Polygon(np.reshape(h.node.get_parameter('object.polygon').value, (-1, 2)))
    core = evaluate_robust(polygon, [(feet, point), *samples],
                           twist_about((0.0, -0.25), 1.0), 0.38,
                           ParallelJawGripper(0.14, 0.01), resolution=0.005,
                           mu_p_factors=[0.5])       # robust.mu_p_factors' default
    assert core.ranked('robust')[0] != core.ranked('point')[0]    # the set changes the choice
    for selection in ('robust', 'point'):
        assert h.node.set_parameters([Parameter('selection', value=selection)])[0].successful
        ok, ans = h.select()
        best = int(core.ranked(selection)[0])
        # five distributions, each at mu_p and at half of it
        assert ok and ans['selection'] == selection and ans['uncertainty_set'] == 10
        assert ans['index'] == best
        assert ans['success_probability'] == pytest.approx(core.probability[best], abs=1e-4)
        assert ans['worst_margin'] == pytest.approx(core.worst_margin[best], abs=1e-6)
    # a malformed samples cloud is refused, the last good one stays
    spub.publish(supports_to_cloud(feet, point, 'object', stamp))
    h.spin_until(lambda: False, timeout=0.5)
    ok, ans = h.select()
    assert ok and ans['uncertainty_set'] == 10
    res = h.node.set_parameters([Parameter('selection', value='median')])
    assert not res[0].successful and 'selection must be one of point, robust' in res[0].reason
    res = h.node.set_parameters([Parameter('robust.mu_p_factors', value=[0.5, float('nan')])])
    assert not res[0].successful and 'must each be in (0, 1]' in res[0].reason


def test_bad_parameters_are_refused_and_node_stays_up(h):
    res = h.node.set_parameters([Parameter('mu_p', value=float('nan'))])
    assert not res[0].successful and 'mu_p' in res[0].reason
    res = h.node.set_parameters([Parameter('goal.angle', value=0.0)])
    assert not res[0].successful
    # a remote set through the parameter service is refused the same way
    cli = h.client.create_client(SetParameters, 'tec_selector/set_parameters')
    assert cli.wait_for_service(timeout_sec=5.0)
    req = SetParameters.Request(parameters=[Parameter('sampling.resolution',
                                                      value=-1.0).to_parameter_msg()])
    fut = cli.call_async(req)
    assert h.spin_until(fut.done)
    assert not fut.result().results[0].successful
    ok, summary = h.select()
    assert ok


def test_the_verdict_parameters_narrow_the_selection_as_the_core_does(h):
    ok, default = h.select()
    rule = {'verdict.min_margin': 0.05, 'verdict.max_concurrency_ratio': 0.25}
    assert all(r.successful for r in h.node.set_parameters(
        [Parameter(k, value=v) for k, v in rule.items()]))
    ok, narrowed = h.select()
    sc = load_scenario('default')          # the node's default parameters are this scene's
    weights = h.node.get_parameter('supports.weights').value
    core = evaluate_candidates(sc.polygon, sc.feet, weights, sc.goal_twist(), 0.38,
                               sc.gripper, verdict=Verdict(0.05, 1.0, 0.25, GRIP_FORCE_RATIO))
    assert ok and narrowed['achievable'] == int(core.achievable.sum())
    assert 0 < narrowed['achievable'] < default['achievable']
    for name, bad in (('verdict.mu_p_factor', 0.0), ('verdict.min_margin', float('nan')),
                      ('verdict.max_force_ratio', 0.5)):    # 0 (no bound) or at least 1
        assert not h.node.set_parameters([Parameter(name, value=bad)])[0].successful


def test_with_the_object_pose_the_selection_ranks_configurations_leaving_the_workspace_last(h):
    """
    The node's choice near the workspace's edge is the core's deferred one.

    Without object/pose nothing is checked (``leaves_workspace`` null).  With the object at
    (0.7, 0, 2.0) rad and the workspace ending at x = 0.85 (the default turn), most achievable
    configurations' fingers leave it; the node answers their number and publishes the best of
    the others, as :func:`~tecpush_ros.core.tec.defer_outside` ranks the same candidates.
    """
    from tecpush_ros.core.tec import defer_outside
    ok, plain = h.select()
    assert ok and plain['leaves_workspace'] is None
    obj_pub = h.client.create_publisher(PoseStamped, 'object/pose', 10)
    obj = PoseStamped()
    obj.header.frame_id = 'table'
    obj.pose = pose2d_to_pose(0.7, 0.0, 2.0)
    h.spin_until(lambda: obj_pub.get_subscription_count() > 0)
    obj_pub.publish(obj)
    assert h.spin_until(lambda: h.node._object_pose is not None)
    ok, near = h.select()
    sc = load_scenario('default')
    weights = h.node.get_parameter('supports.weights').value
    core = evaluate_candidates(sc.polygon, sc.feet, weights, sc.goal_twist(), 0.38,
                               sc.gripper, verdict=Verdict(max_force_ratio=GRIP_FORCE_RATIO))
    n = defer_outside(core, sc.gripper, (0.7, 0.0, 2.0), sc.goal_angle,
                      ((0.2, 0.85), (-0.4, 0.4)), opening=0.01)    # the pusher's clearance
    assert ok and near['leaves_workspace'] == n and 0 < n < near['achievable']
    assert near['index'] == int(core.ranked()[0]) != plain['index']
    assert not core.info['leaves_workspace'][near['index']]
    bad = h.node.set_parameters([Parameter('workspace.x', value=[0.85, 0.2])])
    assert not bad[0].successful


def test_ranges_are_in_the_descriptors(h):
    d = h.node.describe_parameter('mu_p')
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == (0.0, 2.0)
    d = h.node.describe_parameter('sampling.resolution')
    assert d.floating_point_range[0].from_value == pytest.approx(1e-4)
    res = h.node.set_parameters([Parameter('mu_p', value=2.5)])
    assert not res[0].successful


def test_non_convex_polygon_is_refused_at_set_time_and_infeasible_request_has_reason(h):
    res = h.node.set_parameters([Parameter('object.polygon', value=[
        0.08, -0.06, 0.0, 0.0, 0.08, 0.06, -0.08, 0.06, -0.08, -0.06])])
    assert not res[0].successful and 'not convex' in res[0].reason
    ok, summary = h.select()
    assert ok   # the polygon in force is still the convex one
    h.node.set_parameters([Parameter('object.polygon', value=[
        0.08, -0.06, 0.08, 0.06, -0.08, 0.06, -0.08, -0.06]),
        Parameter('gripper.max_stroke', value=0.025)])
    ok, summary = h.select()
    assert not ok and summary['reason'] == 'no achievable TEC configuration'
    assert summary['reasons']['stroke_exceeded'] > 0
    h.node.set_parameters([Parameter('gripper.max_stroke', value=0.14)])
    assert h.select()[0]


def test_goal_pose_in_object_and_table_frames(h):
    goal_pub = h.client.create_publisher(PoseStamped, 'goal_pose', 10)
    obj_pub = h.client.create_publisher(PoseStamped, 'object/pose', 10)
    # the default goal expressed as a displacement in the object frame: +60 deg about (0,-0.25)
    c, a = np.array([0.0, -0.25]), np.pi / 3
    t = c - np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ c
    msg = PoseStamped()
    msg.header.frame_id = 'object'
    msg.pose = pose2d_to_pose(t[0], t[1], a)
    h.spin_until(lambda: goal_pub.get_subscription_count() > 0)
    goal_pub.publish(msg)
    assert h.spin_until(lambda: h.node._goal is not None)
    ok, from_topic = h.select()
    assert ok and from_topic['goal'] == 'goal_pose'
    np.testing.assert_allclose(from_topic['rotation_centre'], c, atol=1e-6)
    # a table-frame goal needs object/pose first
    table_goal = PoseStamped()
    table_goal.header.frame_id = 'table'
    table_goal.pose = pose2d_to_pose(0.5 + t[0], t[1], a)
    goal_pub.publish(table_goal)
    assert h.spin_until(lambda: h.node._goal.header.frame_id == 'table')
    ok, summary = h.select()
    assert not ok and 'object/pose' in summary['reason']
    obj = PoseStamped()
    obj.header.frame_id = 'table'
    obj.pose = pose2d_to_pose(0.5, 0.0, 0.0)
    obj_pub.publish(obj)
    assert h.spin_until(lambda: h.node._object_pose is not None)
    ok, summary = h.select()
    assert ok
    np.testing.assert_allclose(summary['rotation_centre'], c, atol=1e-6)
    assert summary['config'] == from_topic['config']
    # goal.* set after the goal_pose: the parameters' goal applies, the goal_pose is forgotten
    assert h.node.set_parameters([Parameter('goal.angle', value=-np.pi / 4)])[0].successful
    ok, summary = h.select()
    assert ok and summary['goal'] == 'parameters' and h.node._goal is None
    assert summary['angle'] == pytest.approx(-np.pi / 4)
    h.node.set_parameters([Parameter('goal.angle', value=np.pi / 3)])


def test_executable_with_params_file_answers_select(tmp_path, remote):
    png = tmp_path / 'sel.png'
    r = remote('tec_selector', ['-p', f'output_directory:={tmp_path}', '-p', f'png_path:={png}'])
    summary = json.loads(r.call('tec_selector/select').message)
    assert summary['success'] and summary['png'] == str(png)
    assert png.stat().st_size > 10000
    assert r.proc.poll() is None


def test_the_candidates_are_ranked_as_the_estimate_arrives_and_used_only_for_its_inputs(h):
    """An estimate's arrival starts the ranking; ~/select takes it, unless the goal changed."""
    feet = np.array([[0.06, 0.04], [-0.07, 0.05], [-0.06, -0.05], [0.07, -0.04]])
    point = np.array([0.3, 0.6, 0.5, 0.4])
    rng = np.random.default_rng(1)
    samples = [(feet, point * rng.uniform(0.5, 1.5, 4)) for _ in range(3)]
    assert h.node.set_parameters([Parameter('selection', value='robust')])[0].successful
    stamp = Time(sec=9)
    pub = h.client.create_publisher(PointCloud2, 'friction/support_points', LATCHED)
    spub = h.client.create_publisher(PointCloud2, 'friction/support_samples', LATCHED)
    pub.publish(supports_to_cloud(feet, point, 'object', stamp))
    spub.publish(samples_to_cloud(samples, 'object', stamp))
    assert h.spin_until(lambda: h.node._ahead_run is not None and h.node._samples is not None
                        and h.node._ahead_run['done'].is_set())
    ok, ahead = h.select()
    assert ok and ahead['evaluated_ahead'] and ahead['uncertainty_set'] == 8
    ok, afresh = h.select()                  # used once: the same answer, evaluated now
    assert ok and not afresh['evaluated_ahead']
    for k in ('index', 'margin', 'worst_margin', 'success_probability', 'config'):
        assert ahead[k] == afresh[k]
    # an estimate, then the goal changed before ~/select: the ranking is for the new goal
    pub.publish(supports_to_cloud(feet, point * 1.1, 'object', Time(sec=10)))
    spub.publish(samples_to_cloud(samples, 'object', Time(sec=10)))
    assert h.spin_until(lambda: h.node._samples[0].stamp.sec == 10)
    assert h.node.set_parameters([Parameter('goal.rotation_centre', value=[0.0, 0.25]),
                                  Parameter('goal.angle', value=-1.0)])[0].successful
    ok, changed = h.select()
    assert ok and not changed['evaluated_ahead']
    polygon = Polygon(np.reshape(h.node.get_parameter('object.polygon').value, (-1, 2)))
    core = evaluate_robust(polygon, [(feet, point * 1.1), *samples],
                           twist_about((0.0, 0.25), -1.0), 0.38,
                           ParallelJawGripper(0.14, 0.01), resolution=0.005,
                           mu_p_factors=[0.5])
    assert changed['index'] == int(core.ranked('robust')[0])
