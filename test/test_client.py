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
The typed client against a running ``reorient`` node, and two clients racing.

``reorient`` runs alone (in this process, its own context) with ``register`` and ``estimate``
``never``: each trial gets to its ``select`` step and fails there within a few seconds (no
selector), which is all a test of the goal, its token, the progress and the busy flag needs.
"""

import json
import math
import threading
import time

import pytest
import rclpy
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger
from tecpush_ros.ros.client import Reorienter, SCHEMA_VERSION, TrialFeedback, TrialResult
from tecpush_ros.tools.launcher import InProcess


@pytest.fixture
def reorient(tmp_path):
    procs = InProcess()
    node = procs.start('reorient', ['register:=never', 'estimate:=never', "bag.directory:=''",
                                    f'output_directory:={tmp_path}', 'progress_period:=0.1'])
    yield node
    procs.stop()


class Client:
    """A Reorienter on a node of its own context (another process, as far as DDS knows)."""

    def __init__(self, name):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.r = Reorienter(self.node, wait_for_service=20.0)

    def close(self):
        self.r.destroy()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def clients():
    made = [Client('client_a'), Client('client_b')]
    yield made
    for c in made:
        c.close()


def test_each_call_of_the_client(reorient, clients):
    r = clients[0].r
    # wait_until_ready: only reorient is up, so the rest of the loop is missing
    assert r.wait_until_ready(timeout=3.0) is False
    assert 'tec_selector/select' in r.missing and 'reorient' not in r.missing
    assert 'reorient/set_parameters' not in r.missing
    # a bad goal is refused at once, nothing sent
    assert r.start_trial(angle=float('nan')) is False and 'finite' in r.last_error
    assert r.start_pose(0.5, float('inf'), 0.0) is False
    # start without blocking; the progress is this trial's; the result typed
    assert r.start_trial(angle=math.radians(-45.0), centre=(0.0, -0.3)) is True
    assert r.is_trial_complete(0.05) is False
    seen = []
    while not r.is_trial_complete(0.1):
        fb = r.feedback()
        if fb is not None:
            seen.append(fb)
    assert seen and all(isinstance(f, TrialFeedback) for f in seen)
    assert {f.step for f in seen} >= {'select'} and seen[0].goal_token == r._token
    res = r.result()
    assert isinstance(res, TrialResult) and res is r.result()     # parsed once
    assert res.schema_version == SCHEMA_VERSION and res.goal_token == r._token
    assert res.success is False and res.failed_step == 'select'
    assert res.answer['goal'] == {'rotation_centre': [0.0, -0.3],
                                  'angle': round(math.radians(-45.0), 6),
                                  'source': 'parameters'}
    assert [s['step'] for s in res.steps] == ['register', 'estimate']
    # cancel answers (nothing runs); the blocking form gives the same typed result
    assert r.cancel()['success'] is True
    again = r.reorient(angle=0.3, timeout=60.0)
    assert isinstance(again, TrialResult) and again.answer['goal']['angle'] == 0.3
    assert again.goal_token != res.goal_token


def test_two_racing_clients_never_run_each_others_goal(reorient, clients):
    a, b = (c.r for c in clients)
    # A's goal, set with its token, is held for its trial: B's goal is refused meanwhile
    assert a.set_goal(angle=0.5, centre=(0.0, -0.2)) is True
    assert b.start_trial(angle=-0.7) is False and 'goal held' in b.last_error
    # a goal without a token (the ros2 CLI's) is refused too while A's waits
    assert not clients[1].r._set([Parameter('goal.angle', value=-0.7)])['success']
    # A starts (its token is still its own: its set is taken) and its trial keeps its goal
    # even though B sets its goal while it runs
    assert a.start_trial(angle=0.5, centre=(0.0, -0.2)) is True, a.last_error
    time.sleep(0.5)
    assert b.start_trial(angle=-0.7) is True      # the hold ended with A's trial's start
    ra, rb = a.wait_for_result(60.0), b.wait_for_result(60.0)
    assert ra.goal_token == a._token and ra.answer['goal']['angle'] == 0.5
    assert rb.success is False and rb.reason.startswith('busy'), rb
    # B's goal, set during A's trial, is the next trial's
    assert b.start_trial(angle=-0.7) is True
    rb = b.wait_for_result(60.0)
    assert rb.goal_token == b._token and rb.answer['goal']['angle'] == -0.7


def test_of_two_calls_at_once_one_runs(reorient, clients):
    """The busy flag is taken under a lock: two Trigger calls at once, one trial."""
    node = clients[0].node
    cli = [node.create_client(Trigger, 'reorient') for _ in range(2)]
    assert all(c.wait_for_service(timeout_sec=20.0) for c in cli)
    barrier = threading.Barrier(2)
    futures = []

    def call(c):
        barrier.wait()
        futures.append(c.call_async(Trigger.Request()))
    threads = [threading.Thread(target=call, args=(c,)) for c in cli]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    end = time.monotonic() + 60.0
    while not all(f.done() for f in futures) and time.monotonic() < end:
        clients[0].r._executor.spin_once(timeout_sec=0.1)
    answers = [TrialResult.from_answer(json.loads(f.result().message)) for f in futures]
    busy = [x for x in answers if x.reason and x.reason.startswith('busy')]
    assert len(busy) == 1 and len(answers) == 2, [x.reason for x in answers]
    assert all(x.schema_version == SCHEMA_VERSION for x in answers)


def test_the_trials_port_logs_at_every_severity(reorient):
    """One call site at two severities is refused by rclpy: the port has one a severity."""
    from tecpush_ros.nodes.reorient import NodePort
    port = NodePort(reorient)
    for level in ('info', 'warning', 'error', 'info', 'warning', 'error'):
        port.log(level, f'a {level} line')
