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
A typed client of the running nodes for scripts, after nav2_simple_commander's BasicNavigator.

>>> import rclpy                                                         # doctest: +SKIP
>>> rclpy.init()                                                         # doctest: +SKIP
>>> r = Reorienter()                                                     # doctest: +SKIP
>>> r.wait_until_ready()                                                 # doctest: +SKIP
>>> r.start_trial(angle=math.radians(-45.0), centre=(0.0, -0.3))        # doctest: +SKIP
>>> while not r.is_trial_complete():                                     # doctest: +SKIP
...     print(r.feedback())                 # TrialFeedback: the step under way
>>> result = r.result()                     # TrialResult                # doctest: +SKIP
>>> result.success, result.yaw_error_deg, result.bag                     # doctest: +SKIP

A trial's goal and its call are one request from ``reorient``'s point of view: the goal goes
out with the client's ``goal.token`` in one ``set_parameters_atomically`` request, which the
node refuses while another client's goal waits for its trial (``goal.hold``); it reads the
goal once when the trial starts and echoes the token in
``reorient/state`` and in the answer, and :meth:`Reorienter.result` checks it.  The answer is
parsed once into :class:`TrialResult` (its ``schema_version`` checked); ``answer`` keeps the
whole JSON object.  The node is spun here (an executor of the client's own on the node's
context) while waiting, unless it already belongs to an executor (then the executor's thread
delivers the answers).
"""

from dataclasses import dataclass, field
import json
import math
import threading
import time
import uuid

from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.parameter import Parameter
from std_msgs.msg import String
from std_srvs.srv import Trigger

# the major version of reorient's answer this client reads (doc/architecture.md)
SCHEMA_VERSION = 1


@dataclass
class TrialFeedback:
    """One ``reorient/state`` message of this client's trial (times [s], wall clock)."""

    step: str = ''
    steps_done: int = 0
    elapsed_s: float = 0.0
    step_elapsed_s: float = 0.0
    estimation: dict = None        # the estimation's pushes: push, of
    pusher: dict = None            # the pusher's motion: kind, phase, progress, slip_mm
    corrections: int = 0
    goal_token: str = ''

    @classmethod
    def from_state(cls, state):
        """Make one from a ``reorient/state`` JSON object (unknown keys are left out)."""
        return cls(**{k: state[k] for k in cls.__dataclass_fields__ if k in state})


@dataclass
class TrialResult:
    """
    ``reorient``'s answer, parsed once (angles [deg], lengths [mm] as the answer gives them).

    ``success`` is the node's verdict (tracked yaw error and slip under its ``success.*``);
    ``failed_step`` and ``reason`` say why not; ``answer`` is the whole JSON object.
    """

    success: bool
    schema_version: int = None
    goal_token: str = ''
    failed_step: str = None
    reason: str = None
    yaw_error_deg: float = None
    position_error_mm: float = None
    slip_mm: float = None
    margin: float = None
    config: dict = None
    steps: list = field(default_factory=list)
    duration_s: float = None
    bag: str = None
    answer: dict = field(default_factory=dict)

    @classmethod
    def from_answer(cls, answer):
        """
        Parse an answer; ``ValueError`` for one of another schema major version.

        >>> r = TrialResult.from_answer({'success': False, 'schema_version': 1,
        ...                              'reason': 'busy: a trial is running'})
        >>> r.success, r.reason, r.yaw_error_deg
        (False, 'busy: a trial is running', None)
        >>> TrialResult.from_answer({'success': True, 'schema_version': 2})
        Traceback (most recent call last):
        ...
        ValueError: reorient answered in schema version 2; this client reads 1
        """
        version = answer.get('schema_version')
        if version is not None and int(version) != SCHEMA_VERSION:
            raise ValueError(f'reorient answered in schema version {version}; this client '
                             f'reads {SCHEMA_VERSION}')
        names = set(cls.__dataclass_fields__) - {'answer', 'success'}
        return cls(success=bool(answer.get('success')), answer=dict(answer),
                   **{k: answer[k] for k in names if answer.get(k) is not None})


class Reorienter:
    """
    Start and follow ``reorient`` trials; call the estimator, the selector, cancel.

    ``node``: an rclpy node to make the clients on (service names relative to its namespace);
    ``None`` makes one named ``node_name`` (:meth:`destroy` destroys it).
    """

    def __init__(self, node=None, reorient='reorient', estimator='friction_estimator',
                 selector='tec_selector', tracker='pose_tracker', pusher='pusher',
                 wait_for_service=10.0, node_name='reorienter'):
        """Make the clients and the ``reorient/state`` subscription."""
        self._own = node is None
        self.node = rclpy.create_node(node_name) if node is None else node
        self.wait_for_service = float(wait_for_service)
        self._names = {'reorient': reorient, 'estimate': f'{estimator}/estimate',
                       'select': f'{selector}/select', 'cancel': f'{reorient}/cancel'}
        self._graph = [reorient, f'{reorient}/cancel', f'{reorient}/set_parameters_atomically',
                       f'{tracker}/register_reference', f'{estimator}/estimate',
                       f'{selector}/select', f'{pusher}/execute_tec', f'{pusher}/go_to']
        self._trigger = {k: self.node.create_client(Trigger, v) for k, v in self._names.items()}
        # atomically: rclpy's set_parameters runs the node's checks one parameter at a time,
        # so a goal and its token must go as one set for the node to see them together
        self._params = self.node.create_client(SetParametersAtomically,
                                               f'{reorient}/set_parameters_atomically')
        self._lock = threading.Lock()
        self._token, self._future, self._result, self._feedback = None, None, None, None
        self._spent = set()      # tokens whose trial ran: a goal not yet run keeps its token
        self.last_error = None
        self.missing = []
        self.node.create_subscription(String, f'{reorient}/state', self._on_state, 10)
        self._executor = None
        if self.node.executor is None:      # spun here while waiting, on the node's context
            from rclpy.executors import SingleThreadedExecutor
            self._executor = SingleThreadedExecutor(context=self.node.context)
            self._executor.add_node(self.node)

    # ------------------------------------------------------------------ plumbing
    def _on_state(self, msg):
        try:
            state = json.loads(msg.data)
        except ValueError:
            return
        with self._lock:
            if self._token is not None and state.get('goal_token') == self._token:
                self._feedback = TrialFeedback.from_state(state)

    def _spinning_here(self):
        return self._executor is not None and self.node.executor is self._executor

    def _spin_once(self, timeout):
        if self._spinning_here():
            self._executor.spin_once(timeout_sec=timeout)
        else:
            time.sleep(timeout)

    def _wait(self, future, timeout):
        if self._spinning_here():
            self._executor.spin_until_future_complete(future, timeout_sec=timeout)
        else:
            done = threading.Event()
            future.add_done_callback(lambda f: done.set())
            done.wait(timeout)
        return future.result() if future.done() else None

    def _call(self, key, timeout):
        cli = self._trigger[key]
        if not cli.wait_for_service(timeout_sec=self.wait_for_service):
            return {'success': False, 'reason': f'{cli.srv_name} is not available'}
        ans = self._wait(cli.call_async(Trigger.Request()), timeout)
        if ans is None:
            return {'success': False, 'reason': f'{cli.srv_name} did not answer in '
                                                f'{timeout:.0f} s'}
        return _parsed(ans)

    def _set(self, params, timeout=10.0):
        if not self._params.wait_for_service(timeout_sec=self.wait_for_service):
            return {'success': False, 'reason': f'{self._params.srv_name} is not available'}
        res = self._wait(self._params.call_async(SetParametersAtomically.Request(
            parameters=[p.to_parameter_msg() for p in params])), timeout)
        if res is None:
            return {'success': False, 'reason': 'the reorient node did not take the goal'}
        ok = bool(res.result.successful)
        return {'success': ok, **({} if ok else {'reason': res.result.reason})}

    # ------------------------------------------------------------------ the graph
    def wait_until_ready(self, timeout=60.0):
        """
        Wait until every node of the loop serves; return whether they all came.

        The services of ``reorient``, the tracker, the estimator, the selector and the pusher
        are looked up in the graph (their servers; no client is made); ``missing`` names those that
        had not come when ``timeout`` [s] ran out.
        """
        end = time.monotonic() + timeout
        ns = self.node.get_namespace().rstrip('/')
        while True:
            self.missing = [s for s in self._graph if self.node.count_services(f'{ns}/{s}') < 1]
            if not self.missing or time.monotonic() > end:
                if self.missing:
                    self.node.get_logger().warning(f'not ready: {", ".join(self.missing)}')
                return not self.missing
            self._spin_once(0.1)

    # ------------------------------------------------------------------ a trial
    def _new_token(self):
        """Return this client's token: the same until a trial ran with it (the node holds it)."""
        if self._token is None or self._token in self._spent:
            self._token = uuid.uuid4().hex[:12]
        return self._token

    def _start(self, params):
        """Set the goal with this client's token in one request, then call ``reorient``."""
        if self._future is not None and not self._future.done():
            self.last_error = 'a trial of this client is under way'
            return False
        token = self._new_token()
        goal = self._set(params + [Parameter('goal.token', value=token)])
        if not goal['success']:
            self.last_error = goal['reason']
            return False
        cli = self._trigger['reorient']
        if not cli.wait_for_service(timeout_sec=self.wait_for_service):
            self.last_error = f'{cli.srv_name} is not available'
            return False
        with self._lock:
            self._token, self._result, self._feedback = token, None, None
        self._future = cli.call_async(Trigger.Request())
        self.last_error = None
        return True

    def _turn(self, angle, centre):
        params = [Parameter('goal.source', value='parameters')]
        if angle is not None:
            if not math.isfinite(angle) or angle == 0.0:
                self.last_error = f'angle must be finite and non-zero: {angle}'
                return None
            params.append(Parameter('goal.angle', value=float(angle)))
        if centre is not None:
            params.append(Parameter('goal.rotation_centre', value=[float(v) for v in centre]))
        return params

    def set_goal(self, angle=None, centre=None):
        """
        Set (and hold) a turn goal for the next ``reorient`` call, whoever makes it.

        Returns whether ``reorient`` took it; ``last_error`` says why not.
        """
        params = self._turn(angle, centre)
        if params is None:
            return False
        goal = self._set(params + [Parameter('goal.token', value=self._new_token())])
        self.last_error = None if goal['success'] else goal['reason']
        return goal['success']

    def start_trial(self, angle=None, centre=None):
        """
        Start a turn by ``angle`` [rad] about ``centre`` [m] (object frame); don't wait.

        Either left ``None`` keeps the node's value.  Returns whether the trial was sent;
        ``last_error`` says why not (a bad goal, another client's goal waiting, no node).
        """
        params = self._turn(angle, centre)
        return False if params is None else self._start(params)

    def start_pose(self, x, y, yaw):
        """Start a trial to the SE(2) pose ``(x [m], y [m], yaw [rad])``, table frame."""
        pose = [float(v) for v in (x, y, yaw)]
        if not all(math.isfinite(v) for v in pose):
            self.last_error = f'the goal pose must be 3 finite numbers: {pose}'
            return False
        return self._start([Parameter('goal.pose', value=pose),
                            Parameter('goal.source', value='pose')])

    def is_trial_complete(self, timeout=0.1):
        """Tell whether the trial started last has answered (spins up to ``timeout`` [s])."""
        if self._future is None:
            return True
        if not self._future.done():
            self._spin_once(timeout)
        return self._future.done()

    def feedback(self):
        """Return the latest :class:`TrialFeedback` of this client's trial, or ``None``."""
        with self._lock:
            return self._feedback

    def result(self):
        """
        Return the :class:`TrialResult` of the trial started last, ``None`` before its answer.

        A trial that ran another client's goal (its ``goal_token`` not this client's) is
        returned with ``success`` false and the reason.
        """
        if self._future is None or not self._future.done():
            return None
        if self._result is None:
            answer = _parsed(self._future.result())
            token = answer.get('goal_token')
            if token is not None:
                self._spent.add(token)
            if token is not None and token != self._token:
                answer.update(success=False, failed_step='goal',
                              reason=f'the trial ran goal token {token!r}, not this '
                                     f'client\'s {self._token!r}: {answer.get("reason", "")}')
            self._result = TrialResult.from_answer(answer)
        return self._result

    def wait_for_result(self, timeout=1800.0):
        """Wait for the trial started last; its :class:`TrialResult` (``None`` on timeout)."""
        end = time.monotonic() + timeout
        while not self.is_trial_complete(0.2):
            if time.monotonic() > end:
                return None
        return self.result()

    def cancel(self, timeout=10.0):
        """Stop the trial under way (the estimator's routine and the pusher's motion)."""
        return self._call('cancel', timeout)

    # ------------------------------------------------------------------ blocking forms
    def reorient(self, angle=None, centre=None, timeout=1800.0):
        """Run one turn trial and wait for it: :meth:`start_trial`, then its result."""
        if not self.start_trial(angle, centre):
            return TrialResult(False, failed_step='goal', reason=self.last_error,
                               answer={'success': False, 'failed_step': 'goal',
                                       'reason': self.last_error})
        return self._finished(timeout)

    def go_to(self, x, y, yaw, timeout=1800.0):
        """Run one trial to an SE(2) pose and wait for it (the answer has the ``plan``)."""
        if not self.start_pose(x, y, yaw):
            return TrialResult(False, failed_step='goal', reason=self.last_error,
                               answer={'success': False, 'failed_step': 'goal',
                                       'reason': self.last_error})
        return self._finished(timeout)

    def _finished(self, timeout):
        res = self.wait_for_result(timeout)
        if res is None:
            reason = f'reorient did not answer in {timeout:.0f} s'
            return TrialResult(False, reason=reason, answer={'success': False, 'reason': reason})
        return res

    def estimate(self, timeout=900.0):
        """Run the friction estimation routine; return its answer (a dict)."""
        return self._call('estimate', timeout)

    def select(self, timeout=60.0):
        """Run the TEC selection for the selector's goal; return its answer (a dict)."""
        return self._call('select', timeout)

    def destroy(self):
        """Stop spinning the node; destroy it if this client made it (not one it was given)."""
        if self._executor is not None:
            if self._spinning_here():
                self._executor.remove_node(self.node)
            self._executor.shutdown()
        if self._own:
            self.node.destroy_node()


def _parsed(ans):
    try:
        out = json.loads(ans.message)
    except ValueError:
        out = {'message': ans.message}
    if not isinstance(out, dict):
        out = {'message': ans.message}
    out.setdefault('success', bool(ans.success))
    return out
