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
A Python client of the running nodes for scripts, after nav2_simple_commander's BasicNavigator.

>>> import rclpy                                          # doctest: +SKIP
>>> rclpy.init()                                          # doctest: +SKIP
>>> r = Reorienter(rclpy.create_node('my_script'))        # doctest: +SKIP
>>> result = r.reorient(angle=math.radians(-45.0), centre=(0.0, -0.3))   # doctest: +SKIP
>>> result['success'], result['yaw_error_deg'], result['bag']            # doctest: +SKIP
>>> result = r.go_to(0.55, -0.05, math.radians(120.0))   # any SE(2) pose  # doctest: +SKIP
>>> [(s['kind'], s['margin']) for s in result['plan']['steps']]          # doctest: +SKIP

Every call returns the service's one-line JSON answer parsed into a dict (``success`` always
in it; ``reason`` when it failed, also for a service that is not running or did not answer).
The node is spun here while waiting unless it already belongs to an executor (then the
executor's thread delivers the answer).
"""

import json
import math
import threading
import time

from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger


class Reorienter:
    """Calls ``reorient``, ``friction_estimator/estimate``, ``tec_selector/select``, cancel."""

    def __init__(self, node, reorient='reorient', estimator='friction_estimator',
                 selector='tec_selector', wait_for_service=10.0):
        """Make the clients on ``node`` (service names relative to its namespace)."""
        self.node = node
        self.wait_for_service = float(wait_for_service)
        self._names = {'reorient': reorient, 'estimate': f'{estimator}/estimate',
                       'select': f'{selector}/select', 'cancel': f'{reorient}/cancel'}
        self._trigger = {k: node.create_client(Trigger, v) for k, v in self._names.items()}
        self._params = node.create_client(SetParameters, f'{reorient}/set_parameters')

    def _wait(self, future, timeout):
        if self.node.executor is None:
            rclpy.spin_until_future_complete(self.node, future, timeout_sec=timeout)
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
        try:
            out = json.loads(ans.message)
        except ValueError:
            out = {'message': ans.message}
        out.setdefault('success', bool(ans.success))
        return out

    def _set(self, params, timeout):
        if not self._params.wait_for_service(timeout_sec=self.wait_for_service):
            return {'success': False, 'reason': f'{self._params.srv_name} is not available'}
        res = self._wait(self._params.call_async(SetParameters.Request(
            parameters=[p.to_parameter_msg() for p in params])), timeout)
        if res is None:
            return {'success': False, 'reason': 'the reorient node did not take the goal'}
        bad = [r.reason for r in res.results if not r.successful]
        return {'success': not bad, **({'reason': '; '.join(bad)} if bad else {})}

    def set_goal(self, angle=None, centre=None, timeout=10.0):
        """Set the ``reorient`` node's goal: ``angle`` [rad], ``centre`` (object frame) [m]."""
        params = []
        if angle is not None:
            if not math.isfinite(angle) or angle == 0.0:
                return {'success': False, 'reason': f'angle must be finite and non-zero: {angle}'}
            params.append(Parameter('goal.angle', value=float(angle)))
        if centre is not None:
            params.append(Parameter('goal.rotation_centre', value=[float(v) for v in centre]))
        if not params:
            return {'success': True}
        params.append(Parameter('goal.source', value='parameters'))
        return self._set(params, timeout)

    def go_to(self, x, y, yaw, timeout=1800.0):
        """
        Run one trial to the SE(2) pose ``(x [m], y [m], yaw [rad])`` (table frame).

        The pusher plans TEC turns and ZMTEP translations to it; the answer has the ``plan``
        with each step's margin, and ``corrections``.
        """
        t0 = time.monotonic()
        pose = [float(v) for v in (x, y, yaw)]
        if not all(math.isfinite(v) for v in pose):
            return {'success': False, 'failed_step': 'goal',
                    'reason': f'the goal pose must be 3 finite numbers: {pose}'}
        goal = self._set([Parameter('goal.pose', value=pose),
                          Parameter('goal.source', value='pose')], 10.0)
        if not goal['success']:
            return {**goal, 'failed_step': 'goal'}
        return self._call('reorient', max(1.0, timeout - (time.monotonic() - t0)))

    def reorient(self, angle=None, centre=None, timeout=1800.0):
        """Run one trial (with this goal, if given); return its answer."""
        t0 = time.monotonic()
        goal = self.set_goal(angle, centre)
        if not goal['success']:
            return {**goal, 'failed_step': 'goal'}
        return self._call('reorient', max(1.0, timeout - (time.monotonic() - t0)))

    def estimate(self, timeout=900.0):
        """Run the friction estimation routine; return its answer."""
        return self._call('estimate', timeout)

    def select(self, timeout=60.0):
        """Run the TEC selection for the selector's goal; return its answer."""
        return self._call('select', timeout)

    def cancel(self, timeout=10.0):
        """Stop a trial under way (and the pusher's motion)."""
        return self._call('cancel', timeout)
