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

"""The pusher node over real rclpy: simulator, selector and pusher as separate processes."""

import json
import math
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import threading
import time

from geometry_msgs.msg import PoseArray, PoseStamped
from nav_msgs.msg import Path
import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger
from tecpush_ros.core.geometry import wrap_angle
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.core.tec import evaluate_candidates, NO_SPAN, same_config
from tecpush_ros.ros.conversions import pose_to_pose2d, tec_to_pose_array

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     reliability=ReliabilityPolicy.RELIABLE)
CONFIG = pathlib.Path(__file__).resolve().parents[1] / 'config'
#: /clock's rates in sim time [Hz] with the simulator at 2x and 3x: 50 Hz of wall time, as at
#: real time (each use_sim_time node takes every /clock message)
CLOCK_2X, CLOCK_3X = 50.0 / 2.0, 50.0 / 3.0


def _start(name, *args):
    exe = shutil.which(name, path=os.path.dirname(sys.executable))
    assert exe, f'{name} console script is not installed'
    return subprocess.Popen([exe, '--ros-args', '--params-file', str(CONFIG / f'{name}.yaml'),
                             *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)


def _stop(procs):
    """SIGTERM each process in turn, last started first (as the launcher does); kill after 20 s."""
    for p in reversed(procs):
        p.terminate()
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()


class Processes:
    """Node processes, and a client node on its own executor thread that calls them."""

    def __init__(self, client_name, procs):
        self.procs = procs
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(client_name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def call(self, service, timeout=120.0):
        """Call a std_srvs/Trigger service; ``(success, parsed message)``."""
        cli = self.node.create_client(Trigger, service)
        assert cli.wait_for_service(timeout_sec=30.0), service
        fut = cli.call_async(Trigger.Request())
        end = time.monotonic() + timeout
        while not fut.done() and time.monotonic() < end:
            time.sleep(0.05)
        assert fut.done(), f'{service} did not answer in {timeout} s'
        return fut.result().success, json.loads(fut.result().message)

    def wait(self, pred, timeout):
        """Poll ``pred`` until it is true or ``timeout`` s have passed; its last value."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            time.sleep(0.02)
        return bool(pred())

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
        self.thread.join(timeout=10)
        _stop(self.procs)


class Harness:
    """
    ``pybullet_sim``, ``tec_selector`` and ``pusher`` as processes, and a client node here.

    No tracker: the pusher's ``object/pose`` is remapped to ``test/object_pose``, which the
    client relays from the simulator's ground truth (and can stop relaying).
    """

    def __init__(self):
        sim_time = ['-p', 'use_sim_time:=true']
        self.procs = [
            _start('pybullet_sim', '-p', 'camera_rate:=0.0', '-p', 'state_rate:=50.0',
                   # no camera: sim time runs 3x, /clock at 50 Hz of wall time
                   '-p', 'real_time_factor:=3.0', '-p', f'clock_rate:={CLOCK_3X}'),
            _start('tec_selector', *sim_time),
            _start('pusher', *sim_time, '-p', 'motion.push_speed:=0.05',
                   '-r', 'object/pose:=test/object_pose')]
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.client = rclpy.create_node('pusher_test_client', context=self.context)
        self.relay = True
        self.truth, self.states, self.plans, self.commands, self.tcp = [], [], [], [], []
        pub = self.client.create_publisher(PoseStamped, 'test/object_pose', 10)

        def on_truth(msg):
            self.truth.append(msg)
            if self.relay:
                pub.publish(msg)
        sub = self.client.create_subscription
        sub(PoseStamped, 'sim/object_pose', on_truth, 10)
        sub(String, 'pusher/state', lambda m: self.states.append(json.loads(m.data)), 50)
        sub(Path, 'pusher/plan', self.plans.append, LATCHED)
        sub(PoseStamped, 'pusher/command', self.commands.append, 10)
        sub(PoseStamped, 'pusher/pose', self.tcp.append, 10)
        self.selected_pub = self.client.create_publisher(PoseArray, 'tec/selected', LATCHED)
        self.stroke_pub = self.client.create_publisher(Float64, 'tec/stroke', LATCHED)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.client)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()
        for service in ('sim/reset', 'tec_selector/select', 'pusher/execute_tec'):
            cli = self.client.create_client(Trigger, service)
            assert cli.wait_for_service(timeout_sec=30.0), self._dead(service)
        assert self.wait(lambda: self.truth and self.tcp, 20.0)

    def _dead(self, what):
        for p in self.procs:
            if p.poll() is not None:
                return f'{what}: {p.args[0]} exited: {p.stderr.read()}'
        return f'{what} not up'

    def reset(self):
        assert self.call('sim/reset')[0]
        self.set_param('goal.angle', math.pi / 3)
        self.relay = True
        time.sleep(0.3)
        for buf in (self.truth, self.states, self.plans, self.commands, self.tcp):
            buf.clear()
        assert self.wait(lambda: self.truth and self.tcp, 10.0)

    def select(self):
        """Run the selector; wait until its latched choice has had time to reach the pusher."""
        ok, sel = self.call('tec_selector/select')
        assert ok, sel
        time.sleep(0.5)
        return sel

    def wait(self, pred, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if pred():
                return True
            time.sleep(0.02)
        return bool(pred())

    def call_async(self, service):
        cli = self.client.create_client(Trigger, service)
        assert cli.wait_for_service(timeout_sec=10.0), service
        return cli.call_async(Trigger.Request())

    def call(self, service, timeout=120.0):
        fut = self.call_async(service)
        assert self.wait(fut.done, timeout), f'{service} did not answer in {timeout} s'
        res = fut.result()
        return res.success, json.loads(res.message)

    def set_param(self, name, value, node='pusher'):
        cli = self.client.create_client(SetParameters, f'{node}/set_parameters')
        assert cli.wait_for_service(timeout_sec=10.0)
        fut = cli.call_async(SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()]))
        assert self.wait(fut.done, 10.0)
        return fut.result().results[0]

    def object_pose(self):
        return np.array(pose_to_pose2d(self.truth[-1].pose))

    def close(self):
        self.executor.shutdown()
        self.client.destroy_node()
        rclpy.shutdown(context=self.context)
        self.thread.join(timeout=10)
        _stop(self.procs)


@pytest.fixture(scope='module')
def processes():
    harness = Harness()
    yield harness
    harness.close()


@pytest.fixture
def h(processes):
    processes.reset()
    return processes


def test_execute_tec_turns_the_object_60_deg_in_sticking_contact(h):
    """The best configuration refused for the workspace; the next one, select_next, turns it."""
    # What reorient does when the pusher refuses a plan.  Each finger's arc about the centre
    # (0.5, -0.25) by hand: the best (edges 0, 1) swings a finger to x = 0.213 m, the next
    # unlike it (edges 3, 0) keeps x >= 0.294 m; the workspace starts at 0.26 m here.
    assert h.set_param('workspace.x', [0.26, 0.85]).successful
    try:
        best = h.select()
        n_commands = len(h.commands)
        ok, res = h.call('pusher/execute_tec')
        assert not ok and res['failed_step'] == 'plan', res
        assert 'leaves the workspace x [0.260' in res['reason'], res['reason']
        # the refusal names the configuration it planned: the selector's, through tec/selected
        assert same_config(res['selected'], best['config'], tol=1e-6), (res, best)
        assert len(h.commands) == n_commands
        ok, nxt = h.call('tec_selector/select_next')
        assert ok and nxt['rank'] > 0 and nxt['config']['edges'] == [3, 0], nxt
        assert best['config']['edges'] == [0, 1]
        time.sleep(0.5)          # the latched choice reaches the pusher
        start = h.object_pose()
        ok, res = h.call('pusher/execute_tec')
        assert ok, res
    finally:
        assert h.set_param('workspace.x', [0.2, 0.85]).successful
    assert res['plan']['stroke'] == pytest.approx(nxt['config']['stroke'], abs=1e-6)
    assert same_config(res['plan']['selected'], nxt['config'], tol=1e-6)
    assert not same_config(res['plan']['selected'], best['config'])
    end = h.object_pose()
    # ground truth from the simulator, not the pusher's own figures
    assert math.degrees(wrap_angle(end[2] - start[2] - math.pi / 3)) == pytest.approx(0, abs=1)
    assert res['yaw_error_deg'] == pytest.approx(0.0, abs=1.0) and res['slip_mm'] < 2.0
    # a checked plan ends at its retreat, low: the next motion travels from there; the answer
    # comes once the arm is there (the next plan starts from the arm, not from its lag)
    assert [p['phase'] for p in res['plan']['phases']][-3:] == ['hold', 'release', 'retreat']
    assert res['arrived'] and 0.0 <= res['arrival_wait_s'] < 2.0
    p = h.tcp[-1].pose.position
    last = h.plans[0].poses[-1].pose.position if h.plans else p
    assert math.hypot(p.x - last.x, p.y - last.y) < 3e-3
    # nothing skipped: a tick late by over MAX_TICK_ADVANCE (the node starved of CPU) delays
    # the motion by the excess, which the answer reports
    assert res['duration'] == pytest.approx(res['planned_duration'] + res['delayed_s'],
                                            abs=0.2)
    assert res['delayed_s'] < 2.0
    # the plan was published before anything moved, in the table frame, along the motion
    assert h.plans and h.plans[0].header.frame_id == 'table' and len(h.plans[0].poses) > 100
    seen = {s['phase'] for s in h.states}
    assert {'approach', 'close', 'push', 'retreat'} <= seen
    # the end: the gripper has backed off to the plan's last pose, at the push height (a
    # checked plan ends at its retreat; the next motion's check decides whether it lifts)
    last = h.plans[0].poses[-1].pose.position

    def at_end():
        p = h.tcp[-1].pose.position
        return math.hypot(p.x - last.x, p.y - last.y) < 2e-3 and abs(p.z - 0.012) < 2e-3
    assert h.wait(at_end, 5.0)


def test_a_refused_plan_moves_nothing_and_a_busy_pusher_refuses(h):
    h.select()
    assert h.set_param('goal.angle', 2.5).successful   # the arc leaves the table
    tcp0 = h.tcp[-1].pose.position
    n_commands = len(h.commands)
    ok, res = h.call('pusher/execute_tec')
    assert not ok and res['failed_step'] == 'plan' and 'leaves the workspace' in res['reason']
    time.sleep(0.5)
    assert len(h.commands) == n_commands
    assert abs(h.tcp[-1].pose.position.x - tcp0.x) < 1e-6
    # a motion runs; a second request is refused, not queued; ~/stop ends the first at once
    assert h.set_param('goal.angle', math.pi / 3).successful
    fut = h.call_async('pusher/execute_tec')
    assert h.wait(lambda: h.states and h.states[-1]['phase'] == 'push', 60.0)
    ok, busy = h.call('pusher/push_straight')
    assert not ok and busy['reason'].startswith('busy')
    moved = h.object_pose()
    ok, stop = h.call('pusher/stop')
    assert ok and stop['stopped'] == 'tec' and stop['phase'] == 'push'
    assert h.wait(fut.done, 30.0)
    res = json.loads(fut.result().message)
    assert not fut.result().success and res['failed_step'] == 'push'
    assert res['reason'] == 'stopped by ~/stop'
    # it stopped at once: the object turned well under the 60 deg asked for
    end = h.object_pose()
    assert abs(end[2] - moved[2]) < math.radians(3)
    assert abs(wrap_angle(end[2])) < math.radians(30)


def test_straight_push_and_zmtep_translation(h):
    start = h.object_pose()
    ok, res = h.call('pusher/push_straight')
    assert ok, res
    d = h.object_pose() - start
    assert d[1] == pytest.approx(0.05, abs=0.003) and abs(d[0]) < 0.003    # along +y
    assert abs(math.degrees(d[2])) < 1.5
    start = h.object_pose()
    ok, res = h.call('pusher/translate')
    assert ok, res
    d = h.object_pose() - start
    assert d[0] == pytest.approx(0.05, abs=0.003) and abs(d[1]) < 0.003
    assert abs(math.degrees(d[2])) < 1.0 and abs(res['yaw_change_deg']) < 1.0


def test_the_watch_stops_a_configuration_that_cannot_stick(h):
    sc = load_scenario('default')
    cands = evaluate_candidates(sc.polygon, sc.feet, sc.support_weights, sc.goal_twist(),
                                sc.mu_p, sc.gripper, resolution=0.01)
    bad = [int(i) for i in np.flatnonzero(cands.code == NO_SPAN)
           if list(cands.edges[i]) == [2, 3]]
    i = bad[len(bad) // 2]
    h.selected_pub.publish(tec_to_pose_array(cands.config(i)))
    h.stroke_pub.publish(Float64(data=float(cands.stroke[i])))
    time.sleep(0.5)
    ok, res = h.call('pusher/execute_tec')
    assert not ok and res['failed_step'] == 'push' and res['reason'].startswith('slip')
    assert abs(h.object_pose()[2]) < math.radians(10)


def test_lost_tracking_stops_the_push(h):
    h.select()
    fut = h.call_async('pusher/execute_tec')
    assert h.wait(lambda: h.states and h.states[-1]['phase'] == 'push', 60.0)
    time.sleep(0.5)
    h.relay = False          # the tracker goes silent mid-push
    assert h.wait(fut.done, 30.0)
    res = json.loads(fut.result().message)
    assert not fut.result().success and res['failed_step'] == 'push', res
    assert res['reason'].startswith('tracking lost'), json.dumps(res)
    # and with no fresh pose nothing starts: refused once watch.pose_wait (2 s) has passed
    time.sleep(1.0)
    n_commands = len(h.commands)
    t0 = time.monotonic()
    ok, res = h.call('pusher/push_straight')
    assert not ok and res['failed_step'] == 'plan' and 'object/pose' in res['reason']
    assert time.monotonic() - t0 >= 2.0 and len(h.commands) == n_commands
    # a pose that arrives while the request waits starts it (a tracker restarted a moment ago)
    fut = h.call_async('pusher/push_straight')
    time.sleep(0.5)
    assert not fut.done()
    h.states.clear()
    h.relay = True
    assert h.wait(lambda: any(s.get('kind') == 'straight' for s in h.states), 10.0), h.states
    ok, stop = h.call('pusher/stop')
    assert ok and stop['stopped'] == 'straight', stop
    assert h.wait(fut.done, 30.0)
    assert json.loads(fut.result().message)['reason'] == 'stopped by ~/stop'
    assert len(h.commands) > n_commands


ORCHESTRATOR = """
import rclpy
from std_srvs.srv import Trigger
from tecpush_ros.ros.runtime import use_large_data_profile
use_large_data_profile()    # as every node of the package: its DDS lease is 3 s
rclpy.init()
node = rclpy.create_node('orchestrator')
cli = node.create_client(Trigger, 'pusher/execute_tec')
assert cli.wait_for_service(timeout_sec=30.0)
fut = cli.call_async(Trigger.Request())
print('asked', flush=True)
rclpy.spin_until_future_complete(node, fut)
"""


@pytest.mark.parametrize('sig, bound_s', [(signal.SIGINT, 1.0), (signal.SIGTERM, 1.0),
                                          (signal.SIGKILL, 4.5)], ids=['int', 'term', 'kill'])
def test_a_killed_orchestrator_stops_the_motion_it_asked_for(h, sig, bound_s):
    """
    The requester of a TEC push dies mid-push: the pusher stops within the stated bound.

    Stopped by a signal it handles (rclpy's SIGINT and SIGTERM handlers), the requester's
    client leaves the graph at once and the pusher's watch (``watch.requester``, every 0.1 s)
    stops the motion; killed (SIGKILL), its DDS participant's lease (3 s in the package's
    profile; Fast DDS's default is 20 s) must run out first.  The bound is in wall time from
    the signal or, when the requester's process takes longer to exit, from its exit: on a
    loaded CI machine a plain rclpy script was still running 6 s after a SIGINT, its client
    still in the graph, which the pusher cannot tell from a requester that waits.  The
    gripper's travel over that time is measured on the simulator's ``pusher/pose``.  Before,
    the push ran on to its end.
    """
    def clear():
        return h.states and h.states[-1]['phase'] == 'clear' and h.states[-1]['progress'] == 1.0

    assert h.set_param('motion.push_speed', 0.01).successful
    moved = []
    sub = h.client.create_subscription(
        PoseStamped, 'pusher/pose',
        lambda m: moved.append((time.monotonic(), m.pose.position.x, m.pose.position.y)), 50)
    proc = None
    try:
        h.select()
        proc = subprocess.Popen([sys.executable, '-c', ORCHESTRATOR], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == 'asked', proc.stderr.read()
        assert h.wait(lambda: h.states and h.states[-1]['phase'] == 'push', 60.0), h.states
        time.sleep(1.0)
        h.states.clear()
        t_kill = time.monotonic()
        proc.send_signal(sig)
        exited = []

        def stopping():
            if not exited and proc.poll() is not None:
                exited.append(time.monotonic())
            return any(st['stopping'] for st in h.states)
        # the exit code says whether the orchestrator had left (None: still running)
        assert h.wait(stopping, bound_s + 25.0), (h.states[-3:], proc.poll())
        t_stop = time.monotonic()
        proc.wait(timeout=20)
        t_gone = max(t_kill, exited[0] - 0.1) if exited else t_kill     # 0.1 s: the polling
        # the way out (release, retreat) ends the motion: nothing more is commanded after
        assert h.wait(clear, 60.0), h.states[-3:]
    finally:
        if proc is not None and proc.poll() is None:    # a failed check leaves nothing behind
            proc.kill()
            proc.wait(timeout=20)
        h.client.destroy_subscription(sub)
        if not clear():            # the next test starts with no motion of this one left
            h.call('pusher/stop')
            h.wait(clear, 60.0)
        assert h.set_param('motion.push_speed', 0.05).successful
    path = np.array([(x, y) for t, x, y in moved if t_gone <= t <= t_stop])
    travel_mm = 1e3 * float(np.sum(np.hypot(*np.diff(path, axis=0).T))) if len(path) > 1 else 0
    print(f'{signal.Signals(sig).name}: stopped {t_stop - t_kill:.2f} s after the signal, '
          f'{t_stop - t_gone:.2f} s after the requester left, {travel_mm:.1f} mm of travel')
    assert t_stop - t_gone <= bound_s, (t_stop - t_kill, t_gone - t_kill, travel_mm)
    # at 0.01 m/s of the fastest foot and the simulator's 3x, a bound of 1 s is 30 mm at most
    assert travel_mm <= 1e3 * 0.01 * 3.0 * bound_s * 2.5, travel_mm


@pytest.fixture
def real_time(h):
    """Run the simulator at real time for one test (the others run at 3x), then 3x again."""
    assert h.set_param('real_time_factor', 1.0, 'pybullet_sim').successful
    yield h
    assert h.set_param('real_time_factor', 3.0, 'pybullet_sim').successful


def test_a_paused_simulator_pauses_the_motion_and_it_resumes_where_it_was(real_time):
    # at real time: at 3x under the load of the whole suite it once turned 58.7 deg
    h = real_time
    h.select()
    start = h.object_pose()
    fut = h.call_async('pusher/execute_tec')
    assert h.wait(lambda: h.states and h.states[-1]['phase'] == 'push', 60.0)
    time.sleep(0.5)
    assert h.call('sim/pause')[0]
    time.sleep(0.3)
    progress = h.states[-1]['progress']
    n_states = len(h.states)
    time.sleep(2.0)
    # sim time stands still: the setpoint stays, the motion waits, the call is not answered
    assert len(h.states) > n_states + 20 and not fut.done()     # 50 Hz on the steady clock
    assert {s['progress'] for s in h.states[n_states:]} == {progress}
    assert h.call('sim/resume')[0]
    assert h.wait(fut.done, 60.0)
    res = json.loads(fut.result().message)
    assert fut.result().success, res
    assert res['duration'] == pytest.approx(res['planned_duration'] + res['delayed_s'],
                                            abs=0.2)   # nothing skipped
    turned = math.degrees(wrap_angle(h.object_pose()[2] - start[2]))
    assert turned == pytest.approx(60.0, abs=1.0)
    assert res['path_rms_mm'] < 1.0 and res['tracked_poses'] > 100


def test_a_plan_past_the_arms_reach_is_refused_before_anything_moves(h):
    h.select()
    assert h.set_param('arm.model', 'panda').successful
    assert h.set_param('arm.base', [0.0, -0.45, 0.0]).successful   # the arc leaves its reach
    try:
        n_commands = len(h.commands)
        tcp0 = h.tcp[-1].pose.position
        ok, res = h.call('pusher/execute_tec')
        assert not ok and res['failed_step'] == 'plan', res
        assert 'not reachable: TCP' in res['reason'], res['reason']   # each approach's
        time.sleep(0.5)
        assert len(h.commands) == n_commands
        assert abs(h.tcp[-1].pose.position.x - tcp0.x) < 1e-6
        assert not h.set_param('arm.model', 'ur5').successful
        assert not h.set_param('arm.base', [0.0, float('nan'), 0.0]).successful
    finally:
        assert h.set_param('arm.model', 'none').successful


def test_go_to_reaches_an_se2_goal_by_planned_steps_and_refuses_what_it_cannot(h):
    """A turn in place (no TEC about the CoM) and a shift: two planned steps, on the truth."""
    start = h.object_pose()
    goal = [start[0] + 0.02, start[1] - 0.03, start[2] + math.radians(100.0)]
    assert h.set_param('se2.goal', goal).successful     # se2.source latest: this goal
    try:
        fut = h.call_async('pusher/go_to')
        assert h.wait(lambda: h.states and h.states[-1]['phase'] == 'push', 60.0)
        ok, busy = h.call('pusher/execute_tec')    # between or during its steps: refused
        assert not ok and busy['reason'].startswith('busy')
        assert h.wait(fut.done, 120.0)
        res = json.loads(fut.result().message)
        assert fut.result().success, res
        steps = res['plan']['steps']
        assert len(steps) == 2 and {s['kind'] for s in steps} == {'rotate', 'translate'}
        assert all(s['margin'] > 0 for s in steps) and len(res['steps']) == 2
        assert res['plan']['weakest_margin'] == min(s['margin'] for s in steps)
        # the whole chain went out on pusher/plan once, before anything moved
        assert len(h.plans) == 1 and len(h.plans[0].poses) > 100
        end = h.object_pose()                       # the simulator's truth
        assert abs(math.degrees(wrap_angle(end[2] - goal[2]))) < 2.0
        assert math.hypot(end[0] - goal[0], end[1] - goal[1]) < 0.002
        assert abs(res['yaw_error_deg']) < 2.0 and res['position_error_mm'] < 2.0
        # a goal off the table: refused with the reason, nothing moves
        n_commands = len(h.commands)
        assert h.set_param('se2.goal', [1.5, 0.0, 0.0]).successful
        ok, res = h.call('pusher/go_to')
        assert not ok and res['failed_step'] == 'plan'
        assert 'outside the workspace' in res['reason'], res['reason']
        time.sleep(0.3)
        assert len(h.commands) == n_commands
        assert not h.set_param('se2.goal', [0.5, float('nan'), 0.0]).successful
        assert not h.set_param('se2.source', 'somewhere').successful
        # a goal_pose after the set wins (latest; se2.goal is off the table, so a call made
        # before it arrives is refused too): its frame is checked, nothing moves
        pub = h.client.create_publisher(PoseStamped, 'goal_pose', 10)
        msg = PoseStamped()
        msg.header.frame_id = 'camera'
        msg.pose.orientation.w = 1.0
        pub.publish(msg)

        def refused_for_its_frame():
            ok, res = h.call('pusher/go_to')
            return not ok and "goal_pose is in frame 'camera'" in res['reason']
        assert h.wait(refused_for_its_frame, 10.0)
        time.sleep(0.3)
        assert len(h.commands) == n_commands
    finally:
        assert h.set_param('se2.source', 'latest').successful
