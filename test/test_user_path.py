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
What a ROS user meets first: node names under remaps, the graph tools, parameter edges.

Each node is made as ``ros2 run`` and ``ros2 launch`` make it: the arguments of the process
(``-r __node:=NAME`` is what launch_ros's ``Node(name=...)`` passes, ``-r __ns:=/left`` what
a namespace gives) are the context's global arguments, and the graph and parameter services
are seen from another context, through the same rclpy calls as the ``ros2`` CLI's.
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys
import time

import pytest
from rcl_interfaces.srv import DescribeParameters, ListParameters, SetParameters
import rclpy
from rclpy.parameter import Parameter
from tecpush_ros.nodes.friction_estimator import FrictionEstimator
from tecpush_ros.nodes.pusher import Pusher
from tecpush_ros.nodes.reorient import Reorient
from tecpush_ros.nodes.tec_selector import TecSelector

HELPER_OWNERS = {'pusher': Pusher, 'friction_estimator': FrictionEstimator,
                 'reorient': Reorient}


class Process:
    """One node in a context of its own with the process arguments ``args``, spun in a thread."""

    def __init__(self, cls, args, **kwargs):
        """Init the context with ``args`` (after ``--ros-args``) and make the node."""
        import threading

        from rclpy.executors import SingleThreadedExecutor
        self.context = rclpy.Context()
        rclpy.init(context=self.context, args=['node', '--ros-args', *args])
        self.node = cls(context=self.context, **kwargs)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        try:
            self.executor.spin()
        except Exception:   # noqa: B902 - the context shut down under the spin
            pass

    def close(self):
        """Destroy the node and shut its context down."""
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def watcher():
    """Give a node of its own context, the user's ``ros2`` CLI."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('user_cli', context=context)
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    node.spin_for = lambda fut, t: executor.spin_until_future_complete(fut, timeout_sec=t)
    yield node
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


def _call(watcher, srv_type, name, request, timeout=5.0):
    cli = watcher.create_client(srv_type, name)
    try:
        assert cli.wait_for_service(timeout_sec=timeout), f'no service {name}'
        fut = cli.call_async(request)
        watcher.spin_for(fut, timeout)
        assert fut.done(), f'{name} did not answer within {timeout} s'
        return fut.result()
    finally:
        watcher.destroy_client(cli)


def _graph(watcher, expected, timeout=20.0):
    """Wait until every ``(name, ns)`` of ``expected`` is in the graph; return the graph."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        graph = watcher.get_node_names_and_namespaces()
        if set(expected) <= set(graph):
            time.sleep(0.5)   # the helpers come up in the same constructors
            return watcher.get_node_names_and_namespaces()
        time.sleep(0.1)
    raise AssertionError(f'not in the graph after {timeout} s: {set(expected) - set(graph)}')


def test_names_stay_unique_under_node_remaps_and_side_by_side_namespaces(watcher, tmp_path):
    """
    Two systems on one domain, each node renamed as launch_ros renames it.

    Before: ``-r __node:=pusher`` renamed the helper nodes too, two ``/pusher`` in the graph.
    Every visible node answers ``list_parameters`` (``ros2 param list`` took 15 s of
    time-outs on the helpers); the helpers are hidden (a leading underscore), as ``ros2
    node list`` and ``ros2 param list`` leave out without ``-a``.
    """
    procs = []
    try:
        for ns in ('/left', '/right'):
            for name, cls in HELPER_OWNERS.items():
                procs.append(Process(cls, ['-r', f'__node:={name}', '-r', f'__ns:={ns}', '-p',
                                           f'output_directory:={tmp_path}']))
        expected = {(n, ns) for ns in ('/left', '/right') for n in HELPER_OWNERS}
        graph = _graph(watcher, expected)
        ours = [g for g in graph if g[1] in ('/left', '/right')]
        assert len(ours) == len(set(ours)), f'names shared in the graph: {sorted(ours)}'
        visible = {g for g in ours if not g[0].startswith('_')}
        assert visible == expected
        hidden = {g for g in ours if g[0].startswith('_')}
        assert len(hidden) == 6, sorted(ours)
        for name, ns in sorted(visible):
            res = _call(watcher, ListParameters, f'{ns}/{name}/list_parameters',
                        ListParameters.Request(), timeout=5.0)
            assert 'use_sim_time' in res.result.names
        # each system's services are in its own namespace: nothing of one in the other
        services = dict(watcher.get_service_names_and_types())
        for ns in ('/left', '/right'):
            for srv in ('reorient', 'pusher/execute_tec', 'friction_estimator/estimate'):
                assert f'{ns}/{srv}' in services
        assert '/reorient' not in services and '/pusher/execute_tec' not in services
    finally:
        for p in reversed(procs):
            p.close()


@pytest.fixture
def selector(tmp_path):
    """Give a tec_selector made with a misspelt and an integer override, as ``ros2 run -p``."""
    p = Process(TecSelector, ['-r', '__node:=tec_selector', '-p', 'no_such_param:=1',
                              '-p', 'mu_pp:=0.3', '-p', 'mu_p:=1', '-p',
                              f'output_directory:={tmp_path}'])
    yield p
    p.close()


def test_integer_overrides_and_sets_of_a_double_are_taken(watcher, selector):
    node = selector.node
    assert node.get_parameter('mu_p').value == 1.0
    assert node.get_parameter('mu_p').type_ == Parameter.Type.DOUBLE
    # what ``ros2 param set /tec_selector mu_p 0`` sends: an integer
    res = _call(watcher, SetParameters, '/tec_selector/set_parameters', SetParameters.Request(
        parameters=[Parameter('mu_p', value=0).to_parameter_msg(),
                    Parameter('goal.rotation_centre', value=[0, -1]).to_parameter_msg()]))
    assert [r.successful for r in res.results] == [True, True], res.results
    assert node.get_parameter('mu_p').value == 0.0
    assert list(node.get_parameter('goal.rotation_centre').value) == [0.0, -1.0]
    # the range still holds for a converted integer
    res = _call(watcher, SetParameters, '/tec_selector/set_parameters', SetParameters.Request(
        parameters=[Parameter('mu_p', value=3).to_parameter_msg()]))
    assert not res.results[0].successful and 'range' in res.results[0].reason.lower()


def test_a_misspelt_override_is_warned_with_the_closest_name(capfd, tmp_path):
    p = Process(TecSelector, ['-p', 'no_such_param:=1', '-p', 'mu_pp:=0.3', '-p',
                              f'output_directory:={tmp_path}'])
    try:
        err = capfd.readouterr().err
    finally:
        p.close()
    assert "parameter 'mu_pp' is not a parameter of this node: ignored (did you mean 'mu_p'" \
        in err, err
    assert "parameter 'no_such_param' is not a parameter of this node: ignored" in err
    assert 'use_sim_time' not in err.split('ignored')[0]


def test_describe_shows_choices_array_rules_and_start_up_only(watcher, selector):
    names = ['selection', 'goal.rotation_centre', 'object.polygon', 'output_directory',
             'mu_p']
    res = _call(watcher, DescribeParameters, '/tec_selector/describe_parameters',
                DescribeParameters.Request(names=names))
    d = dict(zip(names, res.descriptors))
    assert d['selection'].additional_constraints.startswith('one of: point, ')
    assert d['goal.rotation_centre'].additional_constraints == 'exactly [x, y] [m]'
    assert 'convex polygon' in d['object.polygon'].additional_constraints
    assert d['output_directory'].read_only
    assert not d['mu_p'].read_only and d['mu_p'].floating_point_range[0].to_value == 2.0


def test_every_array_and_choice_parameter_says_what_it_takes():
    """Each node's table: no array or choice parameter with empty ``Constraints:``."""
    from rcl_interfaces.msg import ParameterType
    from tecpush_ros.nodes import (friction_estimator, pose_tracker, pusher, pybullet_sim,
                                   reorient, tec_selector)
    from tecpush_ros.ros.parameters import constraints_text
    arrays = (ParameterType.PARAMETER_DOUBLE_ARRAY, ParameterType.PARAMETER_STRING_ARRAY)
    for mod, choices in ((friction_estimator, friction_estimator.CHOICES),
                         (pose_tracker, pose_tracker.CHOICES), (pusher, pusher.CHOICES),
                         (pybullet_sim, pybullet_sim.STRING_CHOICES),
                         (reorient, reorient.CHOICES), (tec_selector, tec_selector.CHOICES)):
        for name, (_, ptype, _, _) in mod.PARAMETERS.items():
            if ptype in arrays or name in choices:
                assert constraints_text(name, choices.get(name)), \
                    f'{mod.__name__} {name}: no constraints'
            if name in choices:   # each choice is one the node's check takes
                for value in choices[name]:
                    assert mod.check_parameter(name, value) is None, (name, value)
                assert mod.check_parameter(name, 'no_such_choice'), name


def test_start_up_only_parameters_are_read_only():
    """The camera QoS and the nodes' timers are made once: rclpy refuses a set of them."""
    from tecpush_ros.nodes import (friction_estimator, pose_tracker, pusher, pybullet_sim,
                                   reorient, tec_selector)
    from tecpush_ros.ros.parameters import READ_ONLY
    for mod in (friction_estimator, pose_tracker, pusher, pybullet_sim, reorient,
                tec_selector):
        for name, (_, _, text, _) in mod.PARAMETERS.items():
            if text.endswith(('start-up only', 'at start-up')):
                assert name in READ_ONLY, f'{mod.__name__} {name} says start-up'
    assert {'camera_qos.reliability', 'camera_qos.depth', 'control_rate'} <= set(READ_ONLY)


def test_a_missing_params_file_is_refused_in_one_line(tmp_path):
    exe = shutil.which('tec_selector', path=os.path.dirname(sys.executable))
    missing = tmp_path / 'no_such.yaml'
    proc = subprocess.run([exe, '--ros-args', '--params-file', str(missing)],
                          capture_output=True, text=True, timeout=60)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 1, out
    assert 'Traceback' not in out
    assert f'cannot start: --params-file {missing}: no such file' in out
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 1, out


def test_the_readme_se2_goal_commands_reach_reorient_the_first_time(watcher, tmp_path):
    """
    The README's two ways to give an SE(2) goal, as the ``ros2`` CLI sends them.

    ``ros2 topic pub --once -w 3 --keep-alive 1.0`` (ros2cli's ``publisher``: a volatile
    reliable publisher, publish once all three subscriptions have matched, keep the publisher
    alive 1 s); before, without ``-w 3``, it published when the first of the three had matched,
    and ``reorient`` missed it ("no goal_pose arrived").  With ros2cli's default keep-alive of
    0.1 s it was missed once on a loaded machine as well: the publisher had matched the
    subscription but the subscription not yet the publisher, which drops the sample, and the
    publisher was gone before the reliable protocol could send it again.  ``ros2 param set`` is
    a service call: answered.
    """
    import re

    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import QoSPresetProfiles
    readme = (Path(__file__).resolve().parents[1] / 'README.md').read_text()
    (command,) = [ln for ln in readme.splitlines() if ln.startswith('ros2 topic pub --once')
                  and '/goal_pose' in ln]
    wait = re.search(r' -w (\d+)', command)
    wait = int(wait.group(1)) if wait else 1     # ros2cli: 1 with --once unless -w is given
    keep_alive = re.search(r' --keep-alive ([0-9.]+)', command)
    keep_alive = float(keep_alive.group(1)) if keep_alive else 0.1     # ros2cli's default
    args = ['-p', f'output_directory:={tmp_path}']
    procs = [Process(cls, args) for cls in (Reorient, TecSelector, Pusher)]
    try:
        pub = watcher.create_publisher(PoseStamped, '/goal_pose',
                                       QoSPresetProfiles.get_from_short_key('default'))
        end = time.monotonic() + 20.0
        while pub.get_subscription_count() < 3 and time.monotonic() < end:
            time.sleep(0.1)
        # the README's command waits for every subscriber of goal_pose, or it can miss one
        assert wait == pub.get_subscription_count() == 3, (command, wait)
        # and keeps the publisher long enough for the reliable protocol to send it again
        assert keep_alive >= 1.0, (command, keep_alive)
        msg = PoseStamped()
        msg.header.frame_id = 'table'
        msg.pose.position.x, msg.pose.position.y = 0.55, -0.05
        msg.pose.orientation.z, msg.pose.orientation.w = 0.866, 0.5
        pub.publish(msg)
        time.sleep(keep_alive)
        watcher.destroy_publisher(pub)
        reorient = procs[0].node
        end = time.monotonic() + 5.0
        while reorient._goal is None and time.monotonic() < end:
            time.sleep(0.05)
        assert reorient._goal is not None, 'reorient did not hear the goal_pose'
        got = reorient._goal_pose()
        assert got == pytest.approx([0.55, -0.05, 2.0944], abs=1e-3)
        # ros2 param set /reorient goal.source pose; ... goal.pose "[0.55, -0.05, 2.0944]"
        for name, value in (('goal.source', 'pose'), ('goal.pose', [0.55, -0.05, 2.0944])):
            res = _call(watcher, SetParameters, '/reorient/set_parameters', SetParameters.Request(
                parameters=[Parameter(name, value=value).to_parameter_msg()]))
            assert res.results[0].successful, res.results[0].reason
        assert list(reorient.get_parameter('goal.pose').value) == [0.55, -0.05, 2.0944]
    finally:
        for p in reversed(procs):
            p.close()
