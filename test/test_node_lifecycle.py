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

"""Each node as its own process: clean exits on signals, one-line refusals of bad parameters."""

import os
import shutil
import signal
import subprocess
import sys
import threading
import time

import pytest
import rclpy
from std_srvs.srv import Trigger
from tecpush_ros.ros.helper import (HelperNode, live_logger, publish_live, RequesterWatch,
                                    wait_for_service)

NODES = ('tec_selector', 'pybullet_sim', 'pose_tracker', 'pusher', 'friction_estimator',
         'reorient')


def _exe(name):
    exe = shutil.which(name, path=os.path.dirname(sys.executable))
    assert exe, f'{name} console script is not installed'
    return exe


def _node_of_its_own_context(name):
    """Yield a node in a context of its own, as a node's process has one; then end both."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(name, context=context)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


@pytest.fixture(scope='module')
def watcher():
    """Give a node that sees which nodes are up on the test's ROS domain."""
    yield from _node_of_its_own_context('lifecycle_watcher')


def _wait_up(watcher, name, proc, log, timeout=30.0):
    """
    Wait until ``proc`` is node ``name`` in the graph and has logged its first line.

    Each node logs a line at the end of its constructor.  The graph alone is not enough: the
    previous case's process of the same name can still be in it, and a signal sent while
    the new one is importing ends it by the default action (exit code -15).
    """
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        assert proc.poll() is None, log.read_text()
        if name in watcher.get_node_names() and f'[{name}]:' in log.read_text():
            time.sleep(0.5)   # let its timers and subscriptions start
            return
        time.sleep(0.1)
    raise AssertionError(f'{name} did not come up: {log.read_text()}')


@pytest.mark.parametrize('signals', [(signal.SIGINT,), (signal.SIGINT, signal.SIGINT),
                                     (signal.SIGTERM,)], ids=['int', 'int-twice', 'term'])
@pytest.mark.parametrize('name', NODES)
def test_signals_end_the_node_with_exit_code_0_and_no_traceback(watcher, name, signals,
                                                                tmp_path):
    log = tmp_path / f'{name}.log'
    with open(log, 'w') as f:
        proc = subprocess.Popen([_exe(name)], stdout=f, stderr=subprocess.STDOUT, text=True)
    try:
        _wait_up(watcher, name, proc, log)
        for sig in signals:   # ros2 run forwards SIGINT: the process gets it twice
            proc.send_signal(sig)
            time.sleep(0.02)
        proc.wait(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    out = log.read_text()
    assert proc.returncode == 0, out
    assert 'Traceback' not in out and 'Error' not in out, out


@pytest.mark.parametrize('name, override, words', [
    ('tec_selector', 'mu_p:=-1.0', ('mu_p', 'range')),
    ('tec_selector', 'goal.angle:=0.0', ('goal.angle', 'non-zero')),
    ('tec_selector', 'object.polygon:=[0.0,0.0,1.0,0.0,0.2,0.2,0.0,1.0,1.0,1.0]',
     ('object.polygon', 'convex')),
    ('pybullet_sim', 'scenario:=nosuch', ('scenario', 'nosuch')),
    ('pybullet_sim', 'time_step:=nan', ('time_step',)),
    ('pose_tracker', 'ratio:=-1.0', ('ratio', 'range')),
    ('pose_tracker', 'matcher:=magic', ('matcher',)),
    ('pusher', 'workspace.x:=[0.9,0.2]', ('workspace.x', 'low < high')),
    ('pusher', 'motion.push_speed:=nan', ('motion.push_speed',)),
    ('friction_estimator', 'method:=magic', ('method', 'qp or lp')),
    ('reorient', 'estimate:=sometimes', ('estimate', 'auto, always, never')),
    ('reorient', 'bag.topics:=[nosuch/topic]', ('bag.topics', 'nosuch/topic')),
])
def test_a_bad_start_up_parameter_is_one_line_and_a_non_zero_exit(name, override, words):
    proc = subprocess.run([_exe(name), '--ros-args', '-p', override], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert 'Traceback' not in proc.stdout + proc.stderr
    assert lines[0].startswith('[FATAL]') and f'[{name}]: cannot start' in lines[0]
    for w in words:
        assert w in lines[0], lines[0]


SWALLOWED_INTERRUPT = """
import signal, sys, time
from rclpy.node import Node
from tecpush_ros.ros.runtime import run


class Taker(Node):
    def __init__(self):
        super().__init__('taker')
        self.create_timer(0.2, self.take)

    def take(self):
        if sys.argv[1] == 'sigint':   # Ctrl-C while rclpy's native code converts a message:
            try:                      # the KeyboardInterrupt surfaces there and is replaced
                signal.raise_signal(signal.SIGINT)
                time.sleep(1.0)
            except KeyboardInterrupt:
                pass
        raise RuntimeError('Unable to convert call argument to Python object')


sys.exit(run(Taker, 'taker'))
"""


@pytest.mark.parametrize('case, code', [('sigint', 0), ('error', 1)])
def test_a_ctrl_c_that_rclpy_turns_into_another_error_still_ends_with_0(tmp_path, case, code):
    # Seen under load: the friction estimator ended with a traceback and exit code 1 on
    # Ctrl-C, rclpy's take_message raising RuntimeError in place of the KeyboardInterrupt.
    # The same error without a Ctrl-C is a real one and must still end the node with it.
    script = tmp_path / 'taker.py'
    script.write_text(SWALLOWED_INTERRUPT)
    proc = subprocess.run([sys.executable, str(script), case], capture_output=True, text=True,
                          timeout=60)
    out = proc.stdout + proc.stderr
    assert proc.returncode == code, out
    assert ('Traceback' in out) == (code == 1), out


@pytest.fixture
def owner():
    """Give a node of its own context, as a node's process has one."""
    yield from _node_of_its_own_context('helper_owner')


def _call(client, timeout=10.0):
    assert wait_for_service(client, timeout, threading.Event())
    return client.call_async(Trigger.Request())


def test_the_helper_node_waits_for_a_running_service_before_it_is_destroyed(owner):
    # rclpy 7.1.6's Executor.shutdown returns with callbacks still running; destroying the
    # node under one crashed a node's process.  The helper waits for them.
    release, entered, left = threading.Event(), threading.Event(), threading.Event()

    def slow(request, response):
        entered.set()
        release.wait(10.0)
        left.set()
        response.success = True
        return response
    helper = HelperNode(owner, 'waits')
    helper.create_service(Trigger, 'slow', slow)
    client = owner.create_client(Trigger, 'slow')
    _call(client)
    assert entered.wait(10.0)
    threading.Timer(0.5, release.set).start()
    t0 = time.monotonic()
    assert helper.destroy(timeout=5.0)
    assert left.is_set() and time.monotonic() - t0 >= 0.4   # it waited for the callback


def test_the_helper_node_is_left_alone_when_a_service_does_not_return(owner):
    release, entered = threading.Event(), threading.Event()

    def stuck(request, response):
        entered.set()
        release.wait(30.0)
        return response
    helper = HelperNode(owner, 'stuck')
    helper.create_service(Trigger, 'stuck', stuck)
    _call(owner.create_client(Trigger, 'stuck'))
    assert entered.wait(10.0)
    t0 = time.monotonic()
    assert not helper.destroy(timeout=0.5)    # not destroyed under the running callback
    assert 0.4 <= time.monotonic() - t0 < 3.0
    release.set()


def test_wait_for_service_ends_on_the_stop_event_and_finds_a_server(owner):
    stopping = threading.Event()
    missing = owner.create_client(Trigger, 'nobody_serves_this')
    t0 = time.monotonic()
    assert not wait_for_service(missing, 0.3, stopping)     # the timeout
    assert 0.25 <= time.monotonic() - t0 < 2.0
    threading.Timer(0.2, stopping.set).start()
    t0 = time.monotonic()
    assert not wait_for_service(missing, 30.0, stopping)    # the stop, long before 30 s
    assert time.monotonic() - t0 < 2.0
    helper = HelperNode(owner, 'serves')
    helper.create_service(Trigger, 'served', lambda req, res: res)
    try:
        assert wait_for_service(owner.create_client(Trigger, 'served'), 10.0,
                                threading.Event())
    finally:
        assert helper.destroy()


def test_the_requester_watch_counts_a_client_the_graph_listed_after_the_request():
    """
    A request can arrive before the graph lists its client (CI once, under load).

    Counted only when the request arrived, that requester's leaving went unseen (2 -> 2) and a
    push ran on after SIGTERM; the watch keeps the most clients it has seen since.
    """
    counts = [3]
    w = RequesterWatch(lambda: counts[0], 'pusher/execute_tec', period=0.0)
    assert w.clients == 3
    counts[0] = 4                   # the requester shows up in the graph a moment late
    assert w.gone() is None and w.clients == 4
    counts[0] = 3                   # and leaves
    assert '(4 -> 3)' in w.gone()
    quiet = RequesterWatch(lambda: 2, 'x', period=60.0)    # checked at most every period
    assert quiet.gone() is None and quiet.clients == 2


def test_after_the_context_is_shut_down_publish_live_drops_and_live_logger_skips_rosout():
    # What a service under way meets after a signal: rclpy raises on publish then.
    from std_msgs.msg import String
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('live_probe', context=context)
    pub = node.create_publisher(String, 'live_probe/out', 10)
    assert publish_live(node, pub, String(data='up')) is True
    assert live_logger(node).name == 'live_probe'
    rclpy.shutdown(context=context)
    with pytest.raises(Exception, match='context is invalid'):   # what it guards against
        pub.publish(String(data='raw'))
    assert publish_live(node, pub, String(data='late')) is False
    assert live_logger(node).name == 'live_probe.shutdown'
    node.destroy_node()


SLOW_START = """
import sys, time
from rclpy.node import Node
from std_srvs.srv import Trigger
from tecpush_ros.ros.helper import HelperNode
from tecpush_ros.ros.runtime import run


class Slow(Node):
    def __init__(self):
        super().__init__('slow_start')
        self._helper = HelperNode(self, 'work')
        self._helper.create_service(Trigger, 'slow_start/work', lambda q, r: r)
        print('constructing', flush=True)
        time.sleep(3.0)            # a start-up that takes its time (loading a world, say)
        if sys.argv[1] == 'fails':
            raise RuntimeError('the constructor failed after its helper was made')

    def destroy_node(self):
        self._helper.destroy()
        return super().destroy_node()


sys.exit(run(Slow, 'slow_start'))
"""


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['int', 'term'])
@pytest.mark.parametrize('case', ['completes', 'fails'])
def test_a_signal_during_the_constructor_ends_the_node_cleanly(tmp_path, sig, case):
    # Seen in CI under load: friction_estimator SIGTERMed before its 'ready' line ended with
    # std::terminate (exit code -6), the half-made node's helper thread left running into the
    # interpreter's exit.  The signal is now noted there and the node destroyed after it.
    script = tmp_path / 'slow.py'
    script.write_text(SLOW_START)
    proc = subprocess.Popen([sys.executable, str(script), case], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout.readline().strip() == 'constructing'
        time.sleep(0.5)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    assert 'terminate called' not in out and 'Fatal Python error' not in out, out
    assert 'Traceback' not in out, out


def test_a_lean_node_leaves_an_incompatible_qos_to_the_other_end_to_report():
    from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSPolicyKind, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String
    from tecpush_ros.ros.lean import LeanNode

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        lean = LeanNode('lean_probe', context=context)
        best_effort = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
        pub = lean.create_publisher(String, 'lean_probe/out', best_effort)
        sub = lean.create_subscription(String, 'lean_probe/in', lambda m: None, 1)
        assert pub.event_handlers == [] and sub.event_handlers == []
        # rclpy's own Node: its two default handlers (incompatible QoS and type) on each
        plain = rclpy.create_node('lean_probe_listener', context=context)
        assert len(plain.create_publisher(String, 'lean_probe/x', 1).event_handlers) == 2
        # what is given is used as rclpy would: one callback and, by its default, the other
        given = PublisherEventCallbacks(incompatible_qos=lambda e: None)
        assert len(lean.create_publisher(String, 'lean_probe/y', 1,
                                         event_callbacks=given).event_handlers) == 2
        # a reliable subscriber of the lean node's best-effort topic hears of the mismatch
        seen = []
        plain.create_subscription(String, 'lean_probe/out', lambda m: None, 1,
                                  event_callbacks=SubscriptionEventCallbacks(
                                      incompatible_qos=seen.append))
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(plain)
        end = time.monotonic() + 10.0
        while not seen and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        assert seen and seen[0].last_policy_kind == QoSPolicyKind.RELIABILITY
        executor.shutdown()
        lean.destroy_node()
        plain.destroy_node()
    finally:
        rclpy.shutdown(context=context)
