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
The ``friction_estimator`` node: the paper's eight single-contact pushes and the QP fit.

``~/estimate`` (std_srvs/Trigger) runs the routine through the ``pusher``: for each contact
point spaced along the footprint's perimeter it sets the pusher's ``straight.contact_point``
and ``straight.distance`` and calls ``pusher/push_straight``; the ``object/pose`` and
``pusher/pose`` (with ``gripper/joint_states``) it recorded during each push give the pushes;
:func:`~tecpush_ros.core.estimation.estimate_weights` fits the supports.  It then publishes
``friction/support_points`` (PointCloud2: x, y, z, weight [N], object frame, transient-local),
which ``tec_selector`` takes in place of its configured supports, and ``friction/com``
(PointStamped, transient-local), and answers one line of JSON.  ``~/cancel`` stops the routine
after the push under way.
"""

from collections import deque
import json
import threading

from geometry_msgs.msg import PointStamped, PoseStamped
import numpy as np
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import SetParameters
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState, PointCloud2
from std_srvs.srv import Trigger
from tecpush_ros.conversions import (ConversionError, joint_stroke, pose_to_pose2d, pose_to_tcp,
                                     stamp_to_seconds, supports_to_cloud)
from tecpush_ros.core.estimation import (contacts_from_fingers, estimate_weights,
                                         EstimationError, perimeter_contacts, Push,
                                         support_grid)
from tecpush_ros.core.geometry import Polygon
from tecpush_ros.core.pusher import finger_centres
from tecpush_ros.nodes.params import (check_table_value, checked_parameter, HelperNode, LATCHED,
                                      run, setup_parameters)

D = ParameterType.PARAMETER_DOUBLE
DA = ParameterType.PARAMETER_DOUBLE_ARRAY
INT = ParameterType.PARAMETER_INTEGER
S = ParameterType.PARAMETER_STRING
SA = ParameterType.PARAMETER_STRING_ARRAY

# name: (default, type, description, (low, high) or None)
PARAMETERS = {
    'object.polygon': ([0.08, -0.06, 0.08, 0.06, -0.08, 0.06, -0.08, -0.06], DA,
                       'convex footprint, flattened x0, y0, x1, y1, ... [m], object frame', None),
    'grid': (15, INT, 'hypothesised supports: grid x grid over the footprint', (3, 60)),
    'method': ('qp', S, "qp (the paper's, piqp) or lp (Lynch's, HiGHS)", None),
    'pushes': (8, INT, 'single-contact pushes, spaced along the perimeter', (3, 64)),
    'push_distance': (0.05, D, 'length of each push [m]', (1e-3, 0.3)),
    'edge_margin': (0.01, D, 'contacts kept this far from the vertices [m]', (0.0, 0.1)),
    'mu_g_weight': (1.912, D, 'mu_g m g [N]: the weights sum to it', (1e-6, 1e4)),
    'regularisation': (1e-6, D, 'QP regulariser, relative to the mean diagonal', (0.0, 1.0)),
    'window': (2, INT, 'finite-difference half window [frames]', (1, 10)),
    'max_gap': (0.5, D, 'longest gap in the tracked poses during a push [s]', (0.01, 10.0)),
    'time_limit': (1.0, D, 'solver time limit [s]', (0.01, 60.0)),
    'gripper.finger_radius': (0.01, D, 'finger cylinder radius [m]', (0.0, 0.1)),
    'gripper.joints': (['finger_1_joint', 'finger_2_joint'], SA,
                       'joints of gripper/joint_states whose positions add up to the stroke',
                       None),
    'pusher': ('pusher', S, 'name of the pusher node (its services and parameters)', None),
    'push_timeout': (120.0, D, 'longest wait for one push [s], wall clock', (1.0, 3600.0)),
    'frame_id': ('object', S, 'frame of the published supports and CoM', None),
}


def check_parameter(name, value):
    """Return an error string for a bad parameter value, or ``None`` when it is acceptable."""
    spec = PARAMETERS.get(name)
    if spec is None:
        return None
    if spec[1] == S and not value:
        return f'{name} must not be empty'
    if name == 'method' and value not in ('qp', 'lp'):
        return f'method must be qp or lp, got {value!r}'
    return check_table_value(name, value, spec)


class FrictionEstimator(Node):
    """Runs the estimation pushes through the pusher and publishes the fitted supports."""

    def __init__(self, **kwargs):
        """Declare parameters, topics and services (kwargs go to Node)."""
        super().__init__('friction_estimator', **kwargs)
        setup_parameters(self, PARAMETERS, check_parameter)
        latched = LATCHED
        self._lock = threading.Lock()
        self._poses = deque(maxlen=4000)     # (stamp, (x, y, yaw)) from object/pose
        self._tcp = deque(maxlen=8000)       # (stamp, x, y, yaw) from pusher/pose
        self._stroke = None
        self.create_subscription(PoseStamped, 'object/pose', self._on_pose, 20)
        self.create_subscription(PoseStamped, 'pusher/pose', self._on_tcp,
                                 qos_profile_sensor_data)
        self.create_subscription(JointState, 'gripper/joint_states', self._on_joints,
                                 qos_profile_sensor_data)
        self._cloud_pub = self.create_publisher(PointCloud2, 'friction/support_points', latched)
        self._com_pub = self.create_publisher(PointStamped, 'friction/com', latched)
        self._busy = False
        self._cancel = False
        # The routine waits for the pusher's answers in a helper node on its own executor, so
        # that this node keeps recording poses meanwhile (as the pusher does for its motions).
        self._helper = HelperNode(self, 'routine')
        helper = self._helper.node
        group = ReentrantCallbackGroup()
        name = self.get_name()
        helper.create_service(Trigger, f'{name}/estimate', self._on_estimate,
                              callback_group=group)
        helper.create_service(Trigger, f'{name}/cancel', self._on_cancel, callback_group=group)
        pusher = self._param('pusher')
        self._push_cli = helper.create_client(Trigger, f'{pusher}/push_straight',
                                              callback_group=group)
        self._param_cli = helper.create_client(SetParameters, f'{pusher}/set_parameters',
                                               callback_group=group)
        self.get_logger().info('friction_estimator ready: call ~/estimate')

    def _param(self, name):
        return checked_parameter(self, name, check_parameter)

    # ---------------------------------------------------------------- inputs
    def _on_pose(self, msg):
        try:
            pose = pose_to_pose2d(msg.pose)
        except ConversionError as e:
            self.get_logger().error(f'ignored object/pose: {e}', throttle_duration_sec=1.0)
            return
        with self._lock:
            self._poses.append((stamp_to_seconds(msg.header.stamp), pose))

    def _on_tcp(self, msg):
        try:
            x, y, _, yaw = pose_to_tcp(msg.pose, 0.1)
        except ConversionError as e:
            self.get_logger().error(f'ignored pusher/pose: {e}', throttle_duration_sec=1.0)
            return
        with self._lock:
            self._tcp.append((stamp_to_seconds(msg.header.stamp), x, y, yaw))

    def _on_joints(self, msg):
        try:
            stroke = joint_stroke(msg, self._param('gripper.joints'))
        except ConversionError:
            return
        with self._lock:
            self._stroke = stroke

    # ---------------------------------------------------------------- the routine
    def _on_cancel(self, request, response):
        self._cancel = True
        response.success = True
        response.message = json.dumps({'success': True, 'cancelling': self._busy})
        return response

    def _on_estimate(self, request, response):
        if self._busy:
            out = {'success': False, 'reason': 'busy: an estimation is running'}
        else:
            self._busy, self._cancel = True, False
            try:
                out = self.estimate()
            except (EstimationError, ValueError, RuntimeError) as e:
                out = {'success': False, 'reason': str(e)}
            finally:
                self._busy = False
        if not out['success']:
            self.get_logger().error(f'estimation failed: {out["reason"]}')
        response.success = bool(out['success'])
        response.message = json.dumps(out, separators=(',', ':'))
        return response

    def _wait(self, future, timeout):
        done = threading.Event()
        future.add_done_callback(lambda f: done.set())
        if not done.wait(timeout):
            raise RuntimeError(f'no answer within {timeout:.0f} s')
        return future.result()

    def _push(self, k, cp, distance):
        """Run push ``k`` at ``cp`` through the pusher; return its answer (dict)."""
        if not (self._param_cli.wait_for_service(5.0) and self._push_cli.wait_for_service(5.0)):
            raise RuntimeError(f'the pusher ({self._param("pusher")}) is not running')
        req = SetParameters.Request(parameters=[
            Parameter('straight.contact_point', value=[float(v) for v in cp]).to_parameter_msg(),
            Parameter('straight.distance', value=float(distance)).to_parameter_msg()])
        res = self._wait(self._param_cli.call_async(req), 10.0)
        bad = [r.reason for r in res.results if not r.successful]
        if bad:
            raise RuntimeError(f'push {k + 1}: the pusher refused its parameters: {bad}')
        ans = self._wait(self._push_cli.call_async(Trigger.Request()),
                         self._param('push_timeout'))
        out = json.loads(ans.message)
        if not ans.success:
            raise RuntimeError(f'push {k + 1} failed in {out.get("failed_step")}: '
                               f'{out.get("reason")}')
        return out

    def _recorded(self, t0, t1, normal):
        """Return the :class:`Push` recorded between ``t0`` and ``t1`` [s]."""
        with self._lock:
            poses = [(t, p) for t, p in self._poses if t0 <= t <= t1]
            tcp = np.array(self._tcp) if self._tcp else np.zeros((0, 4))
            stroke = self._stroke
        if stroke is None or len(tcp) < 2:
            raise RuntimeError('no pusher/pose or gripper/joint_states recorded')
        if len(poses) < 5:
            raise RuntimeError(f'only {len(poses)} object poses during the push: tracking lost?')
        ts = np.array([t for t, _ in poses])
        ps = np.array([p for _, p in poses])
        x = np.interp(ts, tcp[:, 0], tcp[:, 1])
        y = np.interp(ts, tcp[:, 0], tcp[:, 2])
        yaw = np.interp(ts, tcp[:, 0], np.unwrap(tcp[:, 3]))
        f1 = finger_centres(np.c_[x, y, yaw], np.full(len(ts), stroke))[:, 0]
        contacts = contacts_from_fingers(ps, f1, normal, self._param('gripper.finger_radius'))
        return Push(ts, ps, contacts, np.asarray(normal, float))

    def estimate(self):
        """Run the routine and the fit; publish and return the JSON-ready result."""
        polygon = Polygon(np.asarray(self._param('object.polygon'), float).reshape(-1, 2))
        cps, normals = perimeter_contacts(polygon, self._param('pushes'),
                                          self._param('edge_margin'))
        pushes, steps = [], []
        for k, (cp, n) in enumerate(zip(cps, normals)):
            if self._cancel:
                raise RuntimeError(f'cancelled after {k} pushes')
            ans = self._push(k, cp, self._param('push_distance'))
            phases = {p['phase']: p for p in ans['plan']['phases']}
            t0 = ans['start_time'] + phases['push']['t0']
            t1 = ans['start_time'] + phases.get('hold', phases['push'])['t1']
            pushes.append(self._recorded(t0, t1, n))
            steps.append({'contact': [round(float(v), 4) for v in cp],
                          'poses': len(pushes[-1].stamps), 'duration': ans['duration']})
            self.get_logger().info(f'push {k + 1}/{len(cps)} done: '
                                   f'{len(pushes[-1].stamps)} poses')
        points = support_grid(polygon, self._param('grid'))
        e = estimate_weights(points, pushes, self._param('method'),
                             self._param('regularisation'), self._param('window'),
                             self._param('max_gap'), self._param('time_limit'))
        frame = self._param('frame_id')
        stamp = self.get_clock().now().to_msg()
        keep = e.weights > 1e-6
        self._cloud_pub.publish(supports_to_cloud(
            e.points[keep], e.scaled(self._param('mu_g_weight'))[keep], frame, stamp))
        com = PointStamped()
        com.header.frame_id, com.header.stamp = frame, stamp
        com.point.x, com.point.y = float(e.com[0]), float(e.com[1])
        self._com_pub.publish(com)
        return {'success': True, 'method': e.method, 'com': [round(float(v), 5) for v in e.com],
                'supports': int(keep.sum()), 'solve_ms': round(e.solve_ms, 2),
                'residuals_mm': [round(1e3 * r, 4) for r in e.residuals], 'pushes': steps}

    # ---------------------------------------------------------------- shutdown
    def destroy_node(self):
        """Stop the helper, then destroy the node."""
        self._cancel = True
        self._helper.destroy()
        return super().destroy_node()


def main(args=None):
    """Run the node until Ctrl-C or SIGTERM; return the exit code (1: it could not start)."""
    return run(FrictionEstimator, 'friction_estimator', args)


if __name__ == '__main__':
    raise SystemExit(main())
