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
The ``reorient`` node: one re-orientation trial on request, recorded as a rosbag2.

``reorient`` (std_srvs/Trigger) runs the paper's loop through the other nodes: ``register``
(``pose_tracker/register_reference``, unless the tracker is tracking), ``estimate``
(``friction_estimator/estimate``, when no estimate is held on ``friction/support_points`` or
``estimate`` is ``always``), ``select`` (``tec_selector/select`` after setting its goal),
``execute`` (``pusher/execute_tec`` with the same goal; a plan the pusher refuses, its path
leaving the workspace say, is followed by the next-ranked configuration,
``tec_selector/select_next``, up to ``max_configurations`` in all, each refused one in
``refused_configurations``), ``measure`` (the tracked pose after the retreat against the goal)
and ``correct`` (while the tracked pose misses the goal by more than ``correction.*``, up to
``max_corrections`` times: ``pusher/go_to`` the goal pose again, and measure; a correction that
fails is recorded with its reason and the trial is judged where the object is). The answer is
one line of JSON: ``success`` by the paper's criteria (yaw error and slip under ``success.*``),
``yaw_error_deg``, ``position_error_mm``, ``slip_mm``, ``config``, ``rank`` (its place in the
selector's ranking), ``margin``, ``steps`` (each with its duration), ``failed_step`` and
``reason`` on failure, and ``bag``; the same goes out on ``reorient/result``
(diagnostic_msgs/DiagnosticStatus, key-values; transient-local) and the progress on
``reorient/state`` (std_msgs/String, JSON) at each step's start and end and every
``progress_period`` (0.5 s) during a trial: ``step``, ``steps_done``, ``elapsed_s``,
``step_elapsed_s``, the estimation's pushes done (``estimation``: ``push``, ``of``, from
``friction/push``), the pusher's motion (``pusher``: ``kind``, ``phase``, ``progress``,
``slip_mm``, from ``pusher/state``) and ``corrections`` done; each step's start and end is
logged too. A call while a trial runs is refused; ``reorient/cancel`` stops the trial, the
estimator's routine and the pusher's motion.  A Ctrl-C on ``ros2 service call /reorient``
leaves the trial running: ``reorient/cancel`` stops it.

The goal is ``goal.rotation_centre`` (object frame) and ``goal.angle`` (the paper's turn about a
given centre: selected by ``tec_selector``, pushed by ``pusher/execute_tec``), or with
``goal.source`` ``goal_pose`` the latest ``goal_pose`` (or ``pose``: ``goal.pose``; table
frame), any SE(2) pose: the
pusher plans TEC turns and ZMTEP translations to it (``pusher/go_to``, no ``select`` step) and
the answer has the plan with each step's margin (``plan``).  Each trial is recorded
(``bag.directory``; mcap or sqlite3) from serialized messages as they arrive on
``bag.topics``, camera images thinned to one in ``bag.image_every``; latched topics
(:data:`LATCHED_TOPICS`) are subscribed transient-local, so they come with their last message
from before the trial, the others reliable.

One module: one Node subclass with its parameter table, the port through which
:class:`~tecpush_ros.core.trial.Trial` (the sequencing, no ROS) calls the other nodes, and the
trial's bag recorder, which subscribes on the node.
"""

import json
import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import SetParameters
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from std_srvs.srv import Trigger
from tecpush_ros.core.trial import StepFailed, Trial, TrialSystem
from tecpush_ros.ros.callbacks import on_clock_back
from tecpush_ros.ros.conversions import (cloud_to_supports, ConversionError, pose_to_pose2d,
                                         result_status, stamp_to_seconds)
from tecpush_ros.ros.helper import HelperNode, live_logger, publish_live, wait_for_service
from tecpush_ros.ros.lean import LeanNode
from tecpush_ros.ros.parameters import (check_table_value, checked_parameter, D, DA, INT, LATCHED,
                                        OUTPUT_DIRECTORY, output_path, S, SA, setup_parameters)
from tecpush_ros.ros.recording import bag_path, BagRecorder, message_class, STORAGES
from tecpush_ros.ros.runtime import run


# topic: message type, for the recording (relative names; remappings apply)
TOPIC_TYPES = {
    'camera/color/image_raw': 'sensor_msgs/msg/Image',
    'camera/depth/image_raw': 'sensor_msgs/msg/Image',
    'camera/color/camera_info': 'sensor_msgs/msg/CameraInfo',
    'camera/pose': 'geometry_msgs/msg/PoseStamped',
    'object/pose': 'geometry_msgs/msg/PoseStamped',
    'object/pose_in_gripper': 'geometry_msgs/msg/PoseStamped',
    'sim/object_pose': 'geometry_msgs/msg/PoseStamped',
    'sim/contact_wrench': 'geometry_msgs/msg/WrenchStamped',
    'ft_sensor/wrench': 'geometry_msgs/msg/WrenchStamped',
    'sim/slip': 'std_msgs/msg/Float64',
    'pusher/pose': 'geometry_msgs/msg/PoseStamped',
    'pusher/command': 'geometry_msgs/msg/PoseStamped',
    'pusher/state': 'std_msgs/msg/String',
    'pusher/plan': 'nav_msgs/msg/Path',
    'gripper/joint_states': 'sensor_msgs/msg/JointState',
    'gripper/command': 'std_msgs/msg/Float64',
    'tec/selected': 'geometry_msgs/msg/PoseArray',
    'tec/stroke': 'std_msgs/msg/Float64',
    'tec/candidates': 'visualization_msgs/msg/MarkerArray',
    'friction/support_points': 'sensor_msgs/msg/PointCloud2',
    'friction/support_samples': 'sensor_msgs/msg/PointCloud2',
    'friction/com': 'geometry_msgs/msg/PointStamped',
    'friction/markers': 'visualization_msgs/msg/MarkerArray',
    'friction/push': 'std_msgs/msg/String',
    'friction/result': 'std_msgs/msg/String',
    'goal_pose': 'geometry_msgs/msg/PoseStamped',
    'reorient/state': 'std_msgs/msg/String',
    'reorient/result': 'diagnostic_msgs/msg/DiagnosticStatus',
    '/clock': 'rosgraph_msgs/msg/Clock',
}
IMAGES = ('camera/color/image_raw', 'camera/depth/image_raw')
# The trial's own answer is written to its bag once, at its end, not through a subscription:
# that would also take the last trial's latched answer, and this one's a second time.
OWN_RESULT = 'reorient/result'
# published transient-local: recorded so, with the last message from before the trial
LATCHED_TOPICS = ('pusher/plan', 'tec/selected', 'tec/stroke', 'tec/candidates',
                  'friction/support_points', 'friction/support_samples', 'friction/com',
                  'friction/markers', 'friction/result', 'reorient/result')

# name: (default, type, description, (low, high) or None)
PARAMETERS = {
    'goal.rotation_centre': ([0.0, -0.25], DA, 'rotation centre [m], object frame', None),
    'goal.angle': (math.radians(60.0), D, 'signed rotation angle [rad], non-zero',
                   (-2 * math.pi, 2 * math.pi)),
    'goal.source': ('parameters', S, 'parameters (a turn: goal.rotation_centre, goal.angle), '
                    'goal_pose (the latest, table frame) or pose (goal.pose): an SE(2) pose '
                    'by pusher/go_to', None),
    'goal.pose': ([0.5, 0.0, 0.0], DA, 'the goal with goal.source pose: x [m], y [m], yaw '
                  '[rad], table frame', None),
    'goal.token': ('', S, 'set by a client in the same request as its goal: echoed in '
                   'reorient/state and the answer; while it waits for its trial (up to '
                   'goal.hold), a goal set with another token is refused', None),
    'goal.hold': (10.0, D, 'how long a goal set with a token is held for its trial against '
                  'other goals [s], wall clock', (0.0, 3600.0)),
    'estimate': ('auto', S, 'estimate friction: auto (when none is held), always, never', None),
    'register': ('auto', S, "register the tracker's reference: auto (unless object/pose is "
                 'fresh: the tracker is tracking), always (at its reference.pose), never', None),
    'max_pose_age': (1.0, D, 'object/pose older than this is not fresh [s]', (0.01, 60.0)),
    'success.max_yaw_error_deg': (5.0, D, 'largest final yaw error of a success [deg]',
                                  (0.0, 180.0)),
    'success.max_slip_mm': (5.0, D, 'largest pusher-object slip of a success [mm]',
                            (0.0, 1000.0)),
    'settle_time': (1.0, D, 'longest wait after a motion for the tracked object to come to '
                    'rest (within 0.1 mm and 0.02 deg over 0.1 s) before it is measured [s], '
                    'wall clock', (0.0, 10.0)),
    'max_configurations': (3, INT, 'configurations tried in turn when the pusher refuses the '
                           "selected one's plan (the next from tec_selector/select_next), "
                           'before translating back first', (1, 20)),
    'max_corrections': (2, INT, 'corrections (pusher/go_to the goal again) while the tracked '
                        'pose misses it by more than correction.* (0: open loop)', (0, 10)),
    'correction.yaw_tolerance_deg': (0.3, D, 'a yaw error above this is corrected [deg]',
                                     (0.0, 180.0)),
    'correction.position_tolerance_mm': (0.7, D, 'a position error above this is corrected '
                                         '[mm]', (0.0, 1000.0)),
    'nodes.tracker': ('pose_tracker', S, 'name of the tracker node', None),
    'nodes.estimator': ('friction_estimator', S, 'name of the estimator node', None),
    'nodes.selector': ('tec_selector', S, 'name of the selector node', None),
    'nodes.pusher': ('pusher', S, 'name of the pusher node', None),
    'timeouts.register': (30.0, D, 'longest wait for a registration [s]', (1.0, 600.0)),
    'timeouts.estimate': (900.0, D, 'longest wait for the estimate [s]', (1.0, 7200.0)),
    'timeouts.select': (60.0, D, 'longest wait for the selection [s]', (1.0, 600.0)),
    'timeouts.execute': (600.0, D, 'longest wait for the push [s]', (1.0, 7200.0)),
    'table_frame': ('table', S, 'frame of object/pose and goal_pose', None),
    'progress_period': (0.5, D, 'reorient/state during a trial every this long [s], wall '
                        'clock; start-up only', (0.05, 60.0)),
    'bag.directory': ('bags', S, 'each trial is a rosbag2 here (empty: no recording; inside '
                      'output_directory)', None),
    **OUTPUT_DIRECTORY,
    'bag.storage': ('mcap', S, 'rosbag2 storage: mcap or sqlite3', None),
    'bag.image_every': (50, INT, 'record one camera image in this many (0: none)', (0, 1000)),
    'bag.topics': (list(TOPIC_TYPES), SA, 'topics recorded (of TOPIC_TYPES)', None),
}
MAY_BE_EMPTY = ('bag.directory', 'output_directory', 'goal.token')
# the goal of a trial, read once when it starts
GOAL = ('goal.rotation_centre', 'goal.angle', 'goal.source', 'goal.pose', 'goal.token')
# the major version of the answer's schema (doc/architecture.md): a field is only added
# within a version; one removed or renamed raises it
SCHEMA_VERSION = 1
CHOICES = {'goal.source': ('parameters', 'goal_pose', 'pose'),
           'estimate': ('auto', 'always', 'never'), 'register': ('auto', 'always', 'never'),
           'bag.storage': tuple(STORAGES)}


def check_parameter(name, value):
    """Return an error string for a bad parameter value, or ``None`` when it is acceptable."""
    spec = PARAMETERS.get(name)
    if spec is None:
        return None
    if spec[1] == S and not value and name not in MAY_BE_EMPTY:
        return f'{name} must not be empty'
    if name in CHOICES and value not in CHOICES[name]:
        return f'{name} must be one of {", ".join(CHOICES[name])}, got {value!r}'
    if name == 'bag.topics':
        unknown = [t for t in value if t not in TOPIC_TYPES]
        if unknown:
            return f'bag.topics: unknown topics {unknown} (known: {sorted(TOPIC_TYPES)})'
    if name == 'goal.pose' and (len(value) != 3 or not all(math.isfinite(v) for v in value)):
        return f'goal.pose must be 3 finite numbers (x, y, yaw), got {list(value)}'
    return check_table_value(name, value, spec, points=('goal.rotation_centre',),
                             nonzero=('goal.angle',))


class Reorient(LeanNode):
    """Runs re-orientation trials through the tracker, estimator, selector and pusher."""

    def __init__(self, **kwargs):
        """Declare parameters, topics and services (kwargs go to Node)."""
        super().__init__('reorient', **kwargs)
        setup_parameters(self, PARAMETERS, check_parameter, outputs=('bag.directory',),
                         choices=CHOICES)
        self._lock = threading.Lock()
        self._pose = None                    # (stamp, (x, y, yaw)) from object/pose
        self._goal = None                    # PoseStamped from goal_pose
        on_clock_back(self, self._forget_pose)
        self._estimate_held = False
        self._busy = False
        self._busy_lock = threading.Lock()   # check-and-set of _busy; the goal's hold
        self._held = None                    # (token, wall time) of a goal waiting for its trial
        self._goal_now = None                # the running trial's goal (GOAL), read at its start
        self.add_on_set_parameters_callback(self._on_goal_set)
        self.add_post_set_parameters_callback(self._after_goal_set)
        self._cancel = threading.Event()
        self._stopping = threading.Event()
        self._bag = None
        self._goal_pose2d = None             # the SE(2) target of a goal_pose trial
        self._out_goal = None                # the trial's goal as the answer has it
        self._start = None                   # the tracked pose before the push
        self._trial_start = None             # the tracked pose when the trial began
        self._bag_subs = []
        self._image_count = {}
        self._main_lock = threading.Lock()
        self._main_done = threading.Event()
        self._main_fn = self._main_error = None
        self._main_gc = self.create_guard_condition(self._on_main_request)
        self.create_subscription(PoseStamped, 'object/pose', self._on_pose, 20)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, 10)
        self.create_subscription(PointCloud2, 'friction/support_points', self._on_cloud,
                                 LATCHED)
        self._state_pub = self.create_publisher(String, 'reorient/state', 10)
        self._progress = {}                  # the trial's progress: reorient/state
        self._progress_lock = threading.Lock()
        self.create_subscription(String, 'friction/push', self._on_push, 10)
        self.create_subscription(String, 'pusher/state', self._on_pusher_state, 10)
        self.create_timer(self._param('progress_period'), self._publish_progress,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._result_pub = self.create_publisher(DiagnosticStatus, 'reorient/result', LATCHED)
        self._helper = HelperNode(self, 'trial')
        helper = self._helper.node
        group = ReentrantCallbackGroup()
        self._helper.create_service(Trigger, 'reorient', self._on_reorient,
                                    callback_group=group)
        self._helper.create_service(Trigger, 'reorient/cancel', self._on_cancel,
                                    callback_group=group)
        self._trig = {}
        names = {k: self._param(f'nodes.{k}')
                 for k in ('tracker', 'estimator', 'selector', 'pusher')}
        for key, srv in (('register', f'{names["tracker"]}/register_reference'),
                         ('estimate', f'{names["estimator"]}/estimate'),
                         ('estimate_cancel', f'{names["estimator"]}/cancel'),
                         ('select', f'{names["selector"]}/select'),
                         ('select_next', f'{names["selector"]}/select_next'),
                         ('execute', f'{names["pusher"]}/execute_tec'),
                         ('translate', f'{names["pusher"]}/translate'),
                         ('go_to', f'{names["pusher"]}/go_to'),
                         ('stop', f'{names["pusher"]}/stop')):
            self._trig[key] = helper.create_client(Trigger, srv, callback_group=group)
        for key in ('selector', 'pusher'):
            self._trig[f'{key}_params'] = helper.create_client(
                SetParameters, f'{names[key]}/set_parameters', callback_group=group)
        self.get_logger().info('reorient ready: call reorient (std_srvs/Trigger)')

    def _param(self, name):
        goal = self._goal_now
        if goal is not None and name in goal:      # a trial's goal stays what it started with
            return goal[name]
        return checked_parameter(self, name, check_parameter)

    @staticmethod
    def _goal_token_of(params):
        """Return the ``goal.token`` a set of goal parameters comes with ('' without), or None."""
        names = {p.name: p.value for p in params}
        if not any(n.startswith('goal.') and n != 'goal.hold' for n in names):
            return None
        return names.get('goal.token', '')

    def _on_goal_set(self, params):
        """Refuse a goal of another token while a client's goal waits for its trial."""
        token = self._goal_token_of(params)
        if token is None:
            return SetParametersResult(successful=True)
        with self._busy_lock:
            held = self._held
            if held is not None and held[0] != token:
                left = held[1] + self.get_parameter('goal.hold').value - time.monotonic()
                if left > 0:
                    return SetParametersResult(successful=False, reason=(
                        f"goal held: a client's goal (token {held[0]!r}) waits for its trial "
                        f'({left:.1f} s more); set the goal with that token, or wait'))
        return SetParametersResult(successful=True)

    def _after_goal_set(self, params):
        token = self._goal_token_of(params)
        if token is not None:
            with self._busy_lock:
                self._held = (token, time.monotonic()) if token else None

    # ---------------------------------------------------------------- inputs
    def _on_pose(self, msg):
        try:
            pose = pose_to_pose2d(msg.pose)
        except ConversionError as e:
            self.get_logger().error(f'ignored object/pose: {e}', throttle_duration_sec=1.0)
            return
        with self._lock:
            self._pose = (stamp_to_seconds(msg.header.stamp), pose)

    def _on_goal(self, msg):
        try:
            pose_to_pose2d(msg.pose)
        except ConversionError as e:
            self.get_logger().error(f'ignored goal_pose: {e}', throttle_duration_sec=1.0)
            return
        with self._lock:
            self._goal = msg

    def _on_push(self, msg):
        try:
            push = json.loads(msg.data)
            done = {'push': int(push['index']) + 1, 'of': int(push['of'])}
        except (ValueError, KeyError, TypeError):
            return                            # not the estimator's record: no progress
        self._update_progress(estimation=done)

    def _on_pusher_state(self, msg):
        try:
            st = json.loads(msg.data)
            motion = {k: st.get(k) for k in ('kind', 'phase', 'progress', 'slip_mm')}
        except (ValueError, AttributeError):
            return
        self._update_progress(pusher=motion)

    def _update_progress(self, **fields):
        with self._progress_lock:
            if self._progress:                # only while a trial runs
                self._progress.update(fields)

    def _publish_progress(self):
        with self._progress_lock:
            if not self._progress:
                return
            now = time.monotonic()
            fields = {k: v for k, v in self._progress.items() if not k.startswith('_')}
            fields['elapsed_s'] = round(now - self._progress['_t0'], 2)
            fields['step_elapsed_s'] = round(now - self._progress['_step_t0'], 2)
        self._state(**fields)

    def _forget_pose(self):
        with self._lock:
            self._pose = None

    def _on_cloud(self, msg):
        try:
            cloud_to_supports(msg)
        except ConversionError as e:   # a malformed estimate is no estimate
            self.get_logger().error(f'ignored friction/support_points: {e}',
                                    throttle_duration_sec=1.0)
            return
        self._estimate_held = True

    # ---------------------------------------------------------------- recording
    def _start_recording(self):
        directory = self._param('bag.directory')
        if not directory:
            return None
        self._bag = BagRecorder(bag_path(output_path(self, directory), 'reorient'),
                                self._param('bag.storage'))
        self._image_count = {}
        every = self._param('bag.image_every')
        # QoS from the table, not BEST_AVAILABLE: that resolves at creation, and a topic whose
        # publisher is not yet discovered became transient-local, deaf to volatile publishers
        volatile = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.VOLATILE)

        def subscribe():
            for topic in self._param('bag.topics'):
                if topic in IMAGES and every == 0 or topic == OWN_RESULT:
                    continue
                cls = message_class(TOPIC_TYPES[topic])
                name = self.resolve_topic_name(topic)
                latched = topic in LATCHED_TOPICS
                self._bag_subs.append(self.create_subscription(
                    cls, topic, self._writer(name, TOPIC_TYPES[topic], topic in IMAGES, every,
                                             latched), LATCHED if latched else volatile,
                    raw=True))
        self._in_main_thread(subscribe)
        return str(self._bag.path)

    def _in_main_thread(self, fn, timeout=10.0):
        """
        Run ``fn`` in the node's own executor thread and wait for it.

        The trial runs in the helper's thread; subscriptions destroyed from there while the
        node's executor waited on them crashed it (rclpy InvalidHandle, seen in a bench run).
        """
        with self._main_lock:
            self._main_fn, self._main_error = fn, None
            self._main_done.clear()
            self._main_gc.trigger()
            if not self._main_done.wait(timeout):
                raise RuntimeError("the node's executor did not run the request")
            if self._main_error is not None:
                raise self._main_error

    def _on_main_request(self):
        try:
            self._main_fn()
        except Exception as e:   # noqa: B902 - handed to the waiting thread
            self._main_error = e
        finally:
            self._main_done.set()

    def _writer(self, name, msgtype, image, every, latched):
        def write(data):
            bag = self._bag
            if bag is None:
                return
            if image:
                k = self._image_count.get(name, 0)
                self._image_count[name] = k + 1
                if k % every:
                    return
            bag.write_raw(name, msgtype, data, latched)
        return write

    def _shutting_down(self):
        return self._stopping.is_set() or not self.context.ok()

    def _stop_recording(self, ended, in_executor=True):
        bag, self._bag = self._bag, None
        subs, self._bag_subs = self._bag_subs, []

        def drop():
            for sub in subs:
                self.destroy_subscription(sub)
        if subs and in_executor:
            try:
                self._in_main_thread(drop)
            except RuntimeError as e:
                self.get_logger().error(f'recording subscriptions left: {e}')
        if bag is None:
            return None
        bag.close(ended)
        return bag.error

    # ---------------------------------------------------------------- the trial
    def _stop_started(self):
        """Stop what the trial under way started: the estimator's routine, the pusher's motion."""
        if self._busy and self.context.ok():
            for key in ('estimate_cancel', 'stop'):
                if self._trig[key].service_is_ready():
                    self._trig[key].call_async(Trigger.Request())

    def _on_cancel(self, request, response):
        self._cancel.set()
        self._stop_started()
        response.success = True
        response.message = json.dumps({'success': True, 'cancelling': self._busy})
        return response

    def _on_reorient(self, request, response):
        with self._busy_lock:      # two calls at once on the multi-threaded executor: one runs
            busy, self._busy = self._busy, True
            if not busy:           # the goal is this trial's from here: read it once
                self._goal_now = {n: self.get_parameter(n).value for n in GOAL}
                self._held = None
        if busy:
            out = {'success': False, 'reason': 'busy: a trial is running',
                   'schema_version': SCHEMA_VERSION}
        else:
            self._cancel.clear()
            try:
                out = self.trial()
            finally:
                with self._busy_lock:
                    self._busy, self._goal_now = False, None
        response.success = bool(out['success'])
        response.message = json.dumps(out, separators=(',', ':'))
        return response

    def _state(self, **fields):
        goal = self._goal_now
        if goal is not None:
            fields['goal_token'] = goal['goal.token']
        publish_live(self, self._state_pub, String(data=json.dumps(fields, separators=(',', ':'))))

    def _wait(self, future, timeout, step):
        done = threading.Event()
        future.add_done_callback(lambda f: done.set())
        end = time.monotonic() + timeout
        while not done.wait(0.1):
            if self._stopping.is_set():
                raise StepFailed(step, 'the node is shutting down')
            if self._cancel.is_set():
                raise StepFailed(step, 'cancelled')
            if time.monotonic() > end:
                raise StepFailed(step, f'no answer within {timeout:.0f} s')
        return future.result()

    def _service_up(self, cli, step):
        """Wait up to 5 s for ``cli``'s server; a shutdown of the node fails ``step``."""
        if wait_for_service(cli, 5.0, self._stopping):
            return True
        if self._stopping.is_set():
            raise StepFailed(step, 'the node is shutting down')
        return False

    def _call(self, key, step, timeout):
        cli = self._trig[key]
        if not self._service_up(cli, step):
            raise StepFailed(step, f'{cli.srv_name} is not available: is its node running?')
        ans = self._wait(cli.call_async(Trigger.Request()), timeout, step)
        try:
            body = json.loads(ans.message)
        except ValueError:
            body = {'message': ans.message}
        return ans.success, body

    def _goal_pose(self):
        """Return the latest ``goal_pose`` ``(3,)`` (table frame) of a goal_pose trial."""
        with self._lock:
            goal = self._goal
        if goal is None:
            raise StepFailed('select', 'goal.source is goal_pose, but no goal_pose arrived')
        if goal.header.frame_id not in ('', self._param('table_frame')):
            raise StepFailed('select', f'goal_pose is in frame {goal.header.frame_id!r}, '
                             f'expected {self._param("table_frame")!r}')
        return np.asarray(pose_to_pose2d(goal.pose), float)

    def _set_params(self, key, step, **values):
        """Set ``values`` on the selector's or the pusher's node (``key``); StepFailed if not."""
        cli = self._trig[f'{key}_params']
        if not self._service_up(cli, step):
            raise StepFailed(step, f'{cli.srv_name} is not available')
        req = SetParameters.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
        res = self._wait(cli.call_async(req), 10.0, step)
        bad = [r.reason for r in res.results if not r.successful]
        if bad:
            raise StepFailed(step, f'{cli.srv_name} refused {", ".join(values)}: {bad}')

    def _tracked(self):
        with self._lock:
            return self._pose

    def trial(self):
        """Run one trial; return the JSON-ready answer (also published, and in the bag)."""
        out = {'success': False, 'schema_version': SCHEMA_VERSION,
               'goal_token': self._param('goal.token'), 'steps': [], 'bag': None}
        t_start = time.monotonic()
        with self._progress_lock:
            self._progress = {'step': 'record', 'steps_done': 0, 'corrections': 0,
                              '_t0': t_start, '_step_t0': t_start}
        try:
            out['bag'] = self._start_recording()
        except (OSError, ValueError, RuntimeError) as e:
            out.update(failed_step='record', reason=f'cannot record: {e}')
        try:
            if 'reason' in out:
                raise StepFailed('record', out['reason'])
            Trial(NodePort(self), self._param).run(out)
        except StepFailed as e:
            out.update(failed_step=e.step, reason=str(e))
            if e.detail is not None:
                out['detail'] = e.detail
            live_logger(self).error(f'reorient failed in {e.step}: {e}')
        out['duration_s'] = round(time.monotonic() - t_start, 3)
        bag = self._bag
        if bag is not None:    # first: a shutdown can leave the topic unable to publish
            bag.write(self.resolve_topic_name('reorient/result'), result_status(out), True)
        publish_live(self, self._result_pub, result_status(out))
        # a shutdown (SIGINT, SIGTERM) fails the step under way: the bag says interrupted (the
        # node's executor has stopped then: destroy_node takes the recording subscriptions)
        stopping = self._shutting_down()
        error = self._stop_recording(
            'completed' if out['success'] else 'interrupted' if stopping else
            f'failed in {out.get("failed_step")}: {out.get("reason")}', in_executor=not stopping)
        if error:
            out['bag_error'] = error
        with self._progress_lock:
            self._progress = {}
        self._state(step='done', success=out['success'], elapsed_s=out['duration_s'],
                    failed_step=out.get('failed_step'))
        live_logger(self).info(
            f'trial done: success {out["success"]}, yaw error {out.get("yaw_error_deg")} deg, '
            f'slip {out.get("slip_mm")} mm, {out["duration_s"]:.1f} s'
            + (f'; failed in {out["failed_step"]}: {out.get("reason")}'
               if out.get('failed_step') else ''))
        return out

    # ---------------------------------------------------------------- shutdown
    def destroy_node(self):
        """End a trial under way (its bag closed as interrupted), then destroy the node."""
        self._stopping.set()
        # a stop by a signal has shut the context down: no call goes out then, and the pusher
        # and the estimator stop on their own when this node's clients leave the graph
        self._stop_started()
        # the trial ends at its next wait (within 0.1 s) and closes its own bag with its
        # result in it; the helper waits for it; then whatever is left is closed
        self._helper.destroy()
        self._stop_recording('interrupted', in_executor=False)   # the node takes them down
        return super().destroy_node()


class NodePort(TrialSystem):
    """The trial's port over this node's service clients and subscriptions."""

    def __init__(self, node):
        """Serve the trial of ``node`` (a :class:`Reorient`)."""
        self.node = node

    @property
    def estimate_held(self):
        """Tell whether ``friction/support_points`` has come (or a trial estimated)."""
        return self.node._estimate_held

    @estimate_held.setter
    def estimate_held(self, value):
        self.node._estimate_held = bool(value)

    def call(self, key, step, timeout):
        """Call the Trigger service ``key``; ``(ok, answer)``."""
        return self.node._call(key, step, timeout)

    def set_params(self, node, step, **values):
        """Set ``values`` on the selector or the pusher."""
        self.node._set_params(node, step, **values)

    def pose(self):
        """Return the latest tracked ``(stamp, pose)``."""
        return self.node._tracked()

    def now(self):
        """Return the node's clock [s] (sim time with use_sim_time)."""
        return self.node.get_clock().now().nanoseconds * 1e-9

    def goal_pose(self):
        """Return the latest ``goal_pose`` message's pose, table frame."""
        return self.node._goal_pose()

    def stopping(self):
        """Tell whether the node is shutting down."""
        return self.node._shutting_down()

    def log(self, level, text):
        """Log on the node's logger (one call site a severity: rclpy caches them)."""
        logger = self.node.get_logger()
        if level == 'error':
            logger.error(text)
        elif level == 'warning':
            logger.warning(text)
        else:
            logger.info(text)

    def progress(self, **fields):
        """Update reorient/state's fields; a new step is published at once."""
        self.node._update_progress(**fields)
        if 'step' in fields:
            self.node._publish_progress()


def main(args=None):
    """Run the node until Ctrl-C or SIGTERM; return the exit code (1: it could not start)."""
    return run(Reorient, 'reorient', args)


if __name__ == '__main__':
    raise SystemExit(main())
