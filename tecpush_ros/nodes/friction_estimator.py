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

``~/estimate`` (std_srvs/Trigger) runs the routine through the ``pusher``: for each push site
(:func:`~tecpush_ros.core.estimation.estimation_sites`: spaced along the footprint's perimeter
on edges that hold the finger ``edge_margin`` clear of their ends) it sets the pusher's
``straight.contact_point`` and ``straight.distance`` and calls ``pusher/push_straight``; a
push whose contact came off its edge, or whose plan the pusher refused, is replaced by a
spare site (:func:`~tecpush_ros.core.routine.run_pushes`; one refused for want of a fresh
object pose is asked for again three times, each after the ``tracker``'s ``~/reacquire``
has tried to find the object from the current view (the answer's ``reacquired``), then the
routine fails; the answer's ``sites``
names each push's site, length and whether it was used, ``sites_condition`` the
conditioning of the sites' wrench matrix); the ``object/pose`` and
``pusher/pose`` (with ``gripper/joint_states``) it recorded during each push give the pushes;
:func:`~tecpush_ros.core.estimation.estimate_weights` fits the supports.  It then publishes
``friction/support_points`` (PointCloud2: x, y, z, weight [N], object frame, transient-local),
which ``tec_selector`` takes in place of its configured supports, ``friction/com``
(PointStamped, transient-local) and, with ``bootstrap.samples`` > 0, the estimate's
uncertainty on ``friction/support_samples`` (PointCloud2: x, y, z, weight [N], sample; each
sample a fit to the pushes resampled with replacement, stamped as the supports; with them
``tec_selector`` selects robustly), and answers one line of JSON.  ``~/cancel`` stops the routine
and the push under way (``pusher/stop``); so does a client of ``~/estimate`` that leaves the
graph during the routine (its requester stopped or died:
:class:`~tecpush_ros.ros.helper.RequesterWatch`).

Where a force signal exists (``pusher/wrench``, WrenchStamped: the pusher's force on the
object; in simulation remap it to ``ft_sensor/wrench``), ``mu_g m g`` is fitted to it, else
taken from ``mu_g_weight``.  Each push is announced on ``friction/push`` (std_msgs/String,
JSON: contact, normal, its time window, the fit's parameters, the input topics as remapped)
and the answer repeated on ``friction/result`` (transient-local); ``friction/markers``
(MarkerArray) shows the estimate in RViz and ``figure`` names a PNG like the paper's Fig. 7.
With ``bag.directory`` set, every message the routine took in or sent out is recorded as a
rosbag2 (mcap or sqlite3) that ``estimate_friction BAG`` re-estimates offline to the same
result.
"""

from collections import deque
import json
import math
import threading
import time

from geometry_msgs.msg import PointStamped, PoseStamped, WrenchStamped
import numpy as np
from rcl_interfaces.srv import SetParameters
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import String
from std_srvs.srv import Trigger
from tecpush_ros.core.estimation import (estimation_sites, EstimationError, fit_from_parameters,
                                         force_magnitudes, force_tare, push_from_records,
                                         push_step, SCALE_SOURCES)
from tecpush_ros.core.geometry import Polygon
from tecpush_ros.core.routine import PushRefused, run_pushes
from tecpush_ros.core.tracking import reacquired_summary
from tecpush_ros.ros.callbacks import on_clock_back
from tecpush_ros.ros.conversions import (ConversionError, estimate_to_markers, joint_stroke,
                                         pose_to_pose2d, pose_to_tcp, samples_to_cloud,
                                         stamp_to_seconds, supports_to_cloud, wrench_planar_force)
from tecpush_ros.ros.helper import HelperNode, live_logger, publish_live, wait_for_service
from tecpush_ros.ros.lean import LeanNode
from tecpush_ros.ros.parameters import (B, check_table_value, checked_parameter, D, DA, INT,
                                        LATCHED, OUTPUT_DIRECTORY, output_path, S, SA,
                                        setup_parameters)
from tecpush_ros.ros.recording import bag_path, BagRecorder, STORAGES
from tecpush_ros.ros.runtime import run
from visualization_msgs.msg import MarkerArray


# name: (default, type, description, (low, high) or None)
PARAMETERS = {
    'object.polygon': ([0.08, -0.06, 0.08, 0.06, -0.08, 0.06, -0.08, -0.06], DA,
                       'convex footprint, flattened x0, y0, x1, y1, ... [m], object frame', None),
    'grid': (15, INT, 'hypothesised supports: grid x grid over the footprint', (3, 60)),
    'method': ('qp', S, "qp (the paper's, piqp) or lp (Lynch's, HiGHS)", None),
    'pushes': (8, INT, 'single-contact pushes, spaced along the perimeter on edges that '
               'hold the finger (a spare for each that slides off)', (3, 64)),
    'push_distance': (0.05, D, 'length of each push [m]', (1e-3, 0.3)),
    'edge_margin': (0.005, D, 'the finger kept this far clear of the ends of its edge [m]',
                    (0.0, 0.1)),
    'mu_g_weight': (1.912, D, 'mu_g m g [N] when no force is measured: the weights sum to it',
                    (1e-6, 1e4)),
    'scale.source': ('auto', S, 'mu_g m g from: force (pusher/wrench), parameter '
                     '(mu_g_weight), or auto (the force where one was measured)', None),
    'force.tare_window': (0.5, D, 'pusher/wrench is tared on its mean over this long [s] '
                          'before the routine, the gripper free (0: no tare)', (0.0, 10.0)),
    'cone.enabled': (False, B, "keep the pushing force in the pusher's friction cone", None),
    'cone.mu_p': (0.38, D, "the pusher's friction coefficient for the cone", (0.0, 10.0)),
    'goal.rotation_centre': ([0.0, -0.25], DA, 'rotation centre for l_g [m], object frame',
                             None),
    'goal.angle': (math.radians(60.0), D, 'signed rotation angle for l_g [rad], non-zero',
                   (-2 * math.pi, 2 * math.pi)),
    'regularisation': (1e-6, D, 'QP regulariser, relative to the mean diagonal', (0.0, 1.0)),
    'window': (5, INT, 'half window of the local slope fit of the twists [frames]', (1, 10)),
    'max_gap': (0.5, D, 'longest gap in the tracked poses during a push [s]', (0.01, 10.0)),
    'max_separation': (0.002, D, "the finger's largest travel off its edge in a push [m]",
                       (1e-4, 0.05)),
    'time_limit': (5.0, D, 'solver time limit [s] (wall clock)', (0.01, 60.0)),
    'bootstrap.samples': (16, INT, 'fits to the pushes resampled with replacement, published '
                          'on friction/support_samples for robust selection (0: none)',
                          (0, 500)),
    'bootstrap.seed': (0, INT, "the bootstrap's random seed", (0, 2 ** 31 - 1)),
    'gripper.finger_radius': (0.01, D, 'finger cylinder radius [m]', (0.0, 0.1)),
    'gripper.joints': (['finger_1_joint', 'finger_2_joint'], SA,
                       'joints of gripper/joint_states whose positions add up to the stroke',
                       None),
    'pusher': ('pusher', S, 'name of the pusher node (its services and parameters)', None),
    'tracker': ('pose_tracker', S, 'name of the pose tracker node, whose ~/reacquire is asked '
                'when the object is lost between pushes (empty: never asked)', None),
    'push_timeout': (120.0, D, 'longest wait for one push [s], wall clock', (1.0, 3600.0)),
    'frame_id': ('object', S, 'frame of the published supports and CoM', None),
    'bag.directory': ('', S, 'record each routine as a rosbag2 under this directory '
                      '(empty: no recording; inside output_directory)', None),
    'bag.storage': ('mcap', S, 'rosbag2 storage: mcap or sqlite3', None),
    'figure': ('', S, "PNG of the estimate like the paper's Fig. 7 (empty: none; inside "
               'output_directory)', None),
    **OUTPUT_DIRECTORY,
}
MAY_BE_EMPTY = ('bag.directory', 'figure', 'output_directory')
OUTPUTS = ('bag.directory', 'figure')
# the inputs a push is built from, by their unremapped names (sent with every push)
INPUTS = ('object/pose', 'pusher/pose', 'gripper/joint_states', 'pusher/wrench')
# the parameters the fit takes: sent with every push on friction/push, so a bag holds them
FIT_PARAMETERS = ('object.polygon', 'grid', 'method', 'regularisation', 'window', 'max_gap',
                  'time_limit', 'max_separation', 'cone.enabled', 'cone.mu_p', 'mu_g_weight',
                  'scale.source', 'goal.rotation_centre', 'goal.angle', 'bootstrap.samples',
                  'bootstrap.seed', 'gripper.finger_radius', 'gripper.joints', 'frame_id')


CHOICES = {'method': ('qp', 'lp'), 'scale.source': tuple(SCALE_SOURCES),
           'bag.storage': tuple(STORAGES)}


def check_parameter(name, value):
    """Return an error string for a bad parameter value, or ``None`` when it is acceptable."""
    spec = PARAMETERS.get(name)
    if spec is None:
        return None
    if spec[1] == S and not value and name not in MAY_BE_EMPTY:
        return f'{name} must not be empty'
    if name == 'method' and value not in CHOICES['method']:
        return f'method must be qp or lp, got {value!r}'
    if name == 'scale.source' and value not in SCALE_SOURCES:
        return f'scale.source must be one of {", ".join(SCALE_SOURCES)}, got {value!r}'
    if name == 'bag.storage' and value not in STORAGES:
        return f'bag.storage must be one of {", ".join(STORAGES)}, got {value!r}'
    return check_table_value(name, value, spec, points=('goal.rotation_centre',),
                             nonzero=('goal.angle',))


class FrictionEstimator(LeanNode):
    """Runs the estimation pushes through the pusher and publishes the fitted supports."""

    def __init__(self, **kwargs):
        """Declare parameters, topics and services (kwargs go to Node)."""
        super().__init__('friction_estimator', **kwargs)
        setup_parameters(self, PARAMETERS, check_parameter, outputs=OUTPUTS, choices=CHOICES)
        latched = LATCHED
        self._lock = threading.Lock()
        self._poses = deque(maxlen=20000)    # (t, x, y, yaw) from object/pose
        self._tcp = deque(maxlen=20000)      # (t, x, y, yaw) from pusher/pose
        self._strokes = deque(maxlen=20000)  # (t, stroke) from gripper/joint_states
        self._forces = deque(maxlen=20000)   # (t, fx, fy) from pusher/wrench
        self._tare = None     # the planar force [N] read before the routine, the gripper free
        self._bag = None                     # the routine's BagRecorder while it records
        on_clock_back(self, self._forget_records)
        self.create_subscription(PoseStamped, 'object/pose', self._on_pose, 20)
        self.create_subscription(PoseStamped, 'pusher/pose', self._on_tcp,
                                 qos_profile_sensor_data)
        self.create_subscription(JointState, 'gripper/joint_states', self._on_joints,
                                 qos_profile_sensor_data)
        self.create_subscription(WrenchStamped, 'pusher/wrench', self._on_wrench,
                                 qos_profile_sensor_data)
        self._cloud_pub = self.create_publisher(PointCloud2, 'friction/support_points', latched)
        self._com_pub = self.create_publisher(PointStamped, 'friction/com', latched)
        self._samples_pub = self.create_publisher(PointCloud2, 'friction/support_samples',
                                                  latched)
        self._markers_pub = self.create_publisher(MarkerArray, 'friction/markers', latched)
        self._push_pub = self.create_publisher(String, 'friction/push', 10)
        self._result_pub = self.create_publisher(String, 'friction/result', latched)
        self._busy = False
        self._busy_lock = threading.Lock()
        self._cancel = False
        self._stopping = threading.Event()
        # The routine waits for the pusher's answers in a helper node on its own executor, so
        # that this node keeps recording poses meanwhile (as the pusher does for its motions).
        self._helper = HelperNode(self, 'routine')
        helper = self._helper.node
        group = ReentrantCallbackGroup()
        name = self.get_name()
        self._helper.create_service(Trigger, f'{name}/estimate', self._on_estimate,
                                    callback_group=group)
        self._helper.create_service(Trigger, f'{name}/cancel', self._on_cancel,
                                    callback_group=group)
        pusher = self._param('pusher')
        self._push_cli = helper.create_client(Trigger, f'{pusher}/push_straight',
                                              callback_group=group)
        self._param_cli = helper.create_client(SetParameters, f'{pusher}/set_parameters',
                                               callback_group=group)
        self._stop_cli = helper.create_client(Trigger, f'{pusher}/stop', callback_group=group)
        tracker = self._param('tracker')
        self._reacquire_cli = helper.create_client(Trigger, f'{tracker}/reacquire',
                                                   callback_group=group) if tracker else None
        self._estimate_service = f'{name}/estimate'
        self._requester = None   # RequesterWatch of the routine under way
        self.get_logger().info('friction_estimator ready: call ~/estimate')

    def _param(self, name):
        return checked_parameter(self, name, check_parameter)

    # ---------------------------------------------------------------- inputs
    def _record(self, topic, msg, latched=False):
        """Write ``msg`` into the routine's bag, if one is recording."""
        bag = self._bag
        if bag is not None:
            bag.write(self.resolve_topic_name(topic), msg, latched)

    def _forget_records(self):
        with self._lock:
            for records in (self._poses, self._tcp, self._strokes, self._forces):
                records.clear()

    def _on_pose(self, msg):
        try:
            x, y, yaw = pose_to_pose2d(msg.pose)
        except ConversionError as e:
            self.get_logger().error(f'ignored object/pose: {e}', throttle_duration_sec=1.0)
            return
        with self._lock:
            self._poses.append((stamp_to_seconds(msg.header.stamp), x, y, yaw))
        self._record('object/pose', msg)

    def _on_tcp(self, msg):
        try:
            x, y, _, yaw = pose_to_tcp(msg.pose, 0.1)
        except ConversionError as e:
            self.get_logger().error(f'ignored pusher/pose: {e}', throttle_duration_sec=1.0)
            return
        with self._lock:
            self._tcp.append((stamp_to_seconds(msg.header.stamp), x, y, yaw))
        self._record('pusher/pose', msg)

    def _on_joints(self, msg):
        try:
            stroke = joint_stroke(msg, self._param('gripper.joints'))
        except ConversionError as e:
            self.get_logger().error(f'ignored gripper/joint_states: {e}',
                                    throttle_duration_sec=5.0)
            return
        with self._lock:
            self._strokes.append((stamp_to_seconds(msg.header.stamp), stroke))
        self._record('gripper/joint_states', msg)

    def _on_wrench(self, msg):
        try:
            f = wrench_planar_force(msg)
        except ConversionError as e:
            self.get_logger().error(f'ignored pusher/wrench: {e}', throttle_duration_sec=1.0)
            return
        with self._lock:
            self._forces.append((stamp_to_seconds(msg.header.stamp), *f))
        self._record('pusher/wrench', msg)

    # ---------------------------------------------------------------- the routine
    def _stop_push(self):
        """Ask the pusher to stop the push under way (its answer is not waited for)."""
        if self._busy and self.context.ok() and self._stop_cli.service_is_ready():
            self._stop_cli.call_async(Trigger.Request())

    def _on_cancel(self, request, response):
        self._cancel = True
        self._stop_push()
        response.success = True
        response.message = json.dumps({'success': True, 'cancelling': self._busy})
        return response

    def _on_estimate(self, request, response):
        with self._busy_lock:      # two calls at once on the multi-threaded executor: one runs
            busy, self._busy = self._busy, True
        if busy:
            out = {'success': False, 'reason': 'busy: an estimation is running'}
        else:
            self._cancel = False
            self._requester = self._helper.requester_watch(self._estimate_service)
            try:
                out = self.estimate()
            finally:
                self._busy = False
        if not out['success']:
            live_logger(self).error(f'estimation failed: {out["reason"]}')
        response.success = bool(out['success'])
        response.message = json.dumps(out, separators=(',', ':'))
        return response

    def _wait(self, future, timeout):
        """Wait for ``future`` up to ``timeout`` [s]; a shutdown of the node ends the wait."""
        done = threading.Event()
        future.add_done_callback(lambda f: done.set())
        end = time.monotonic() + timeout
        while not done.wait(0.1):
            if self._stopping.is_set():
                raise RuntimeError('the node is shutting down')
            gone = self._requester.gone() if self._requester is not None else None
            if gone:
                self._cancel = True
                self._stop_push()
                raise RuntimeError(f'stopped: {gone}')
            if time.monotonic() > end:
                raise RuntimeError(f'no answer within {timeout:.0f} s')
        return future.result()

    def _push(self, k, cp, distance):
        """Run push ``k`` at ``cp`` through the pusher; return its answer (dict)."""
        if not all(wait_for_service(c, 5.0, self._stopping)
                   for c in (self._param_cli, self._push_cli)):
            if self._stopping.is_set():
                raise RuntimeError('the node is shutting down')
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
            text = f'push {k + 1} failed in {out.get("failed_step")}: {out.get("reason")}'
            if out.get('failed_step') == 'plan':
                # no fresh pose to plan from (the tracker lost the object between pushes; the
                # pusher waited watch.pose_wait): the same site again, the tracker given that
                # long once more; any other refusal: this site cannot be pushed, a spare
                raise PushRefused(text, no_pose='object/pose' in str(out.get('reason')))
            raise RuntimeError(text)
        return out

    def _reacquire(self):
        """Have the tracker find the object again from the current view; say how."""
        if self._reacquire_cli is None:
            raise ValueError('the tracker parameter is empty: not asked')
        if not wait_for_service(self._reacquire_cli, 2.0, self._stopping):
            raise ValueError(f'{self._param("tracker")}/reacquire is not offered')
        ans = self._wait(self._reacquire_cli.call_async(Trigger.Request()), 10.0)
        out = json.loads(ans.message)
        if not ans.success:
            raise ValueError(out.get('reason'))
        return reacquired_summary(out)

    def _recorded(self, t0, t1, normal, edge):
        """Return the :class:`Push` recorded between ``t0`` and ``t1`` [s]."""
        # poses stamped inside the window may still be on their way: wait (up to 1 s wall
        # clock) for one stamped after it, so that the bag's window holds what the fit used
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            with self._lock:
                if self._poses and self._poses[-1][0] > t1 and self._tcp and \
                        self._tcp[-1][0] > t1:
                    break
            time.sleep(0.01)
        with self._lock:
            poses, tcp = np.array(self._poses), np.array(self._tcp)
            strokes, forces = np.array(self._strokes), np.array(self._forces)
        return push_from_records(poses, tcp, strokes, normal,
                                 self._param('gripper.finger_radius'), t0, t1,
                                 force_magnitudes(forces, self._tare) if len(forces) else None,
                                 edge)

    def estimate(self):
        """Run the routine and the fit, recording it if asked; return the JSON-ready answer."""
        params = {k: self._param(k) for k in FIT_PARAMETERS}
        out = {'success': False, 'bag': None}
        directory = self._param('bag.directory')
        try:
            if directory:
                self._bag = BagRecorder(bag_path(output_path(self, directory), 'friction'),
                                        self._param('bag.storage'))
                out['bag'] = str(self._bag.path)
            out.update(self._routine(params))
        except (EstimationError, ValueError, RuntimeError, OSError) as e:
            out['reason'] = str(e)
        finally:
            bag, self._bag = self._bag, None
            if bag is not None:
                bag.write(self.resolve_topic_name('friction/result'),
                          String(data=json.dumps(out, separators=(',', ':'))), True)
                # a shutdown (SIGINT, SIGTERM) fails the push under way: say interrupted
                stopped = self._stopping.is_set() or not self.context.ok()
                bag.close('completed' if out['success'] else 'interrupted' if stopped else
                          f'failed: {out.get("reason")}')
                if bag.error:
                    out['bag_error'] = bag.error
                    live_logger(self).error(f'the recording {bag.path} failed: {bag.error}')
        publish_live(self, self._result_pub, String(data=json.dumps(out, separators=(',', ':'))))
        return out

    def _publish(self, topic, pub, msg, latched=False):
        publish_live(self, pub, msg)
        self._record(topic, msg, latched)

    def _routine(self, params):
        polygon = Polygon(np.asarray(params['object.polygon'], float).reshape(-1, 2))
        sites = estimation_sites(polygon, self._param('pushes'),
                                 self._param('gripper.finger_radius'), self._param('edge_margin'))
        steps = []
        window = self._param('force.tare_window')
        with self._lock:
            forces = np.array(self._forces).reshape(-1, 3)
        now = self.get_clock().now().nanoseconds * 1e-9
        # the sensor's offset with nothing touching the tool (a real one is tared so, too)
        self._tare = force_tare(forces, now, window) if window > 0 else None
        # recorded at full precision: the offline estimate from the bag subtracts the same
        tare = None if self._tare is None else [float(v) for v in self._tare]
        distance = self._param('push_distance')

        def push(i, cp, n, edge):
            ans = self._push(i, cp, distance)
            phases = {p['phase']: p for p in ans['plan']['phases']}
            t0 = ans['start_time'] + phases['push']['t0']
            t1 = ans['start_time'] + phases.get('hold', phases['push'])['t1']
            w0 = time.monotonic()
            record = self._recorded(t0, t1, n, edge)
            record.distance = ans['plan'].get('distance')      # shortened for the workspace?
            return record, (ans, t0, t1, time.monotonic() - w0)

        def done(i, k, cp, n, edge, push, info, used):
            ans, t0, t1, waited = info
            steps.append({**push_step(cp, push, ans['duration']), 'used': used})
            record = {'index': i, 'of': sites.n, 'site': int(k), 'used': used,
                      'contact': [float(v) for v in cp],
                      'normal': [float(v) for v in n], 'edge': np.asarray(edge).tolist(),
                      't0': t0, 't1': t1,
                      'duration': ans['duration'], 'parameters': params,
                      'force_tare': tare,
                      # where the time between two pushes goes (wall clock)
                      'arrival_wait_s': ans.get('arrival_wait_s'),
                      'record_wait_s': round(waited, 3),
                      'topics': {t: self.resolve_topic_name(t) for t in INPUTS}}
            self._publish('friction/push', self._push_pub,
                          String(data=json.dumps(record, separators=(',', ':'))))
            self.get_logger().info(f'push {i + 1} (site {k}) done: '
                                   f'{len(push.stamps)} poses')

        pushes, queue = run_pushes(sites, push, distance, cancelled=lambda: self._cancel,
                                   done=done, warn=self.get_logger().warning,
                                   reacquire=self._reacquire)
        fit = fit_from_parameters(polygon, pushes, params)
        frame = params['frame_id']
        stamp = self.get_clock().now().to_msg()
        pts, weights = fit.supports
        self._publish('friction/support_points', self._cloud_pub,
                      supports_to_cloud(pts, weights, frame, stamp), True)
        if fit.samples is not None:
            self._publish('friction/support_samples', self._samples_pub,
                          samples_to_cloud(fit.distributions()[1:], frame, stamp), True)
        com = PointStamped()
        com.header.frame_id, com.header.stamp = frame, stamp
        com.point.x, com.point.y = (float(v) for v in fit.estimate.com)
        self._publish('friction/com', self._com_pub, com, True)
        self._publish('friction/markers', self._markers_pub, estimate_to_markers(
            polygon, pts, weights, fit.estimate.com, fit.l_g, frame, stamp), True)
        out = {'success': True, **fit.summary(), 'pushes': steps, 'sites': queue.log,
               'sites_condition': sites.condition, 'force_tare': tare,
               'reacquired': queue.reacquired}
        figure = self._param('figure')
        if figure:
            from tecpush_ros.core.plotting import plot_estimate
            try:
                out['figure'] = plot_estimate(
                    str(output_path(self, figure, make_parent=True)), polygon, fit.estimate.points,
                    fit.estimate.weights, fit.estimate.com, fit.l_g,
                    params['goal.rotation_centre'], title='friction estimate (node)')
            except (ValueError, OSError) as e:   # the estimate stands; the figure does not
                out['figure_error'] = str(e)
                self.get_logger().error(f'no figure written: {e}')
        return out

    # ---------------------------------------------------------------- shutdown
    def destroy_node(self):
        """Stop the helper, close a recording under way (as interrupted), destroy the node."""
        self._cancel = True
        self._stopping.set()
        # the routine ends at its next wait (within 0.1 s) and closes its own bag with its
        # result in it; the helper waits for it; then whatever is left is closed
        self._helper.destroy()
        bag, self._bag = self._bag, None
        if bag is not None:
            bag.close('interrupted')
        return super().destroy_node()


def main(args=None):
    """Run the node until Ctrl-C or SIGTERM; return the exit code (1: it could not start)."""
    return run(FrictionEstimator, 'friction_estimator', args)


if __name__ == '__main__':
    raise SystemExit(main())
