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
The ``pusher`` node: plans, checks and streams the gripper's motions, watched by the tracker.

Subscribes ``tec/selected`` (PoseArray, object frame) and ``tec/stroke`` (Float64), both
transient-local from ``tec_selector``; ``object/pose`` (PoseStamped, the tracker's);
``pusher/pose`` (PoseStamped, the measured top-down TCP) and ``gripper/joint_states``
(JointState, the measured stroke); ``goal_pose`` (PoseStamped) and ``friction/support_points``
(PointCloud2, transient-local).  Streams ``pusher/command`` (PoseStamped, top-down TCP,
table frame) and ``gripper/command`` (Float64, stroke [m]) at ``control_rate``; publishes each
plan on ``pusher/plan`` (nav_msgs/Path) before moving and ``pusher/state`` (std_msgs/String,
one-line JSON).  Services (std_srvs/Trigger, one-line JSON answers): ``~/execute_tec``,
``~/push_straight``, ``~/translate``, ``~/go_to`` (each answers when the motion has ended) and
``~/stop``.  ``~/go_to`` puts the object at an SE(2) goal (the latest ``goal_pose``, or
``se2.goal``): :class:`~tecpush_ros.core.planning.SE2Planner` plans TEC turns about chosen
centres and ZMTEP translations with the supports held, every step's motion is checked before
anything moves and the whole chain goes out on ``pusher/plan``; each step is then planned
from the object's tracked pose and run with the watch.
The motion's clock is the node's: with ``use_sim_time`` a paused simulator pauses it.

One module: one Node subclass with its parameter table; its motions' services, the watch's
inputs and the control timer share the motion under way.
"""

from collections import deque
import json
import math
import threading
import time

from geometry_msgs.msg import PoseArray, PoseStamped
from nav_msgs.msg import Path
import numpy as np
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger
from tecpush_ros.core.execution import MotionRun
from tecpush_ros.core.geometry import fixed_point, se2_compose, se2_inverse, wrap_angle
from tecpush_ros.core.motions import (gripper_from, motion_options, plan_limits, plan_motion,
                                      polygon_from, run_se2_steps, se2_end, se2_planner,
                                      supports_from)
from tecpush_ros.core.planning import check_motions
from tecpush_ros.core.pusher import (check_plan, MotionOptions, MotionPlan, PlanRefused,
                                     StickingWatch)
from tecpush_ros.core.tec import TecConfig
from tecpush_ros.ros.callbacks import on_clock_back, on_goal_parameters
from tecpush_ros.ros.conversions import (cloud_to_supports, ConversionError, joint_stroke,
                                         plan_to_path, pose_array_to_tec, pose_stamped,
                                         pose_to_pose2d, pose_to_tcp, seconds_to_stamp,
                                         stamp_to_seconds, tcp_to_pose)
from tecpush_ros.ros.helper import HelperNode
from tecpush_ros.ros.lean import LeanNode
from tecpush_ros.ros.parameters import (B, check_table_value, checked_parameter, D, DA, LATCHED, S,
                                        SA, setup_parameters)
from tecpush_ros.ros.runtime import release_free_memory
from tecpush_ros.ros.runtime import run


MOTION = MotionOptions()
# name: (default, type, description, (low, high) or None)
PARAMETERS = {
    'object.polygon': ([0.08, -0.06, 0.08, 0.06, -0.08, 0.06, -0.08, -0.06], DA,
                       'convex footprint, flattened x0, y0, x1, y1, ... [m], object frame', None),
    'object.height': (0.05, D, 'top of the object above the table [m]', (1e-3, 1.0)),
    'supports.points': ([0.07, 0.05, -0.07, 0.05, -0.07, -0.05, 0.07, -0.05], DA,
                        'support points, flattened x, y [m], object frame; replaced by '
                        'friction/support_points', None),
    'supports.weights': ([0.478, 0.478, 0.478, 0.478], DA, 'mu_g N_i of each support [N]',
                         None),
    'mu_p': (0.38, D, 'pusher-object friction coefficient (ZMTEP selection)', (0.0, 2.0)),
    'gripper.max_stroke': (0.14, D, 'largest finger-centre distance [m]', (1e-3, 1.0)),
    'gripper.min_stroke': (0.0, D, 'smallest finger-centre distance [m]', (0.0, 1.0)),
    'gripper.finger_radius': (0.01, D, 'finger cylinder radius [m]', (0.0, 0.1)),
    'gripper.joints': (['finger_1_joint', 'finger_2_joint'], SA,
                       'joints of gripper/joint_states whose positions add up to the stroke',
                       None),
    'workspace.x': ([0.20, 0.85], DA, 'TCP and finger range along table x [m]', None),
    'workspace.y': ([-0.40, 0.40], DA, 'range along table y [m]', None),
    'workspace.z': ([0.002, 0.5], DA, 'fingertip height range [m]', None),
    'arm.model': ('none', S, 'the arm whose reach every plan is checked against: none (the '
                  "workspace box only) or panda (pybullet_data's Franka Panda)", None),
    'arm.base': ([0.0, 0.0, 0.0], DA, "the arm's base on the table (x [m], y [m], yaw [rad])",
                 None),
    'max_speed': (0.25, D, 'largest TCP speed of any plan [m/s]', (1e-4, 2.0)),
    'max_angular_speed': (2.0, D, 'largest TCP turn rate of any plan [rad/s]', (1e-3, 10.0)),
    'motion.push_speed': (MOTION.push_speed, D, 'TEC push: speed of the footprint vertex '
                          'farthest from the rotation centre; straight pushes and translations: '
                          'of the finger [m/s]', (1e-4, 0.5)),
    'motion.travel_speed': (MOTION.travel_speed, D, 'speed of free travel, of the approach '
                            'until slow_distance and of the retreat [m/s]', (1e-3, 1.0)),
    'motion.approach_speed': (MOTION.approach_speed, D, 'speed of the last slow_distance of the '
                              'approach [m/s]', (1e-4, 0.5)),
    'motion.slow_distance': (MOTION.slow_distance, D, 'last part of the approach done at '
                             'approach_speed [m]', (1e-4, 0.3)),
    'motion.angular_speed': (MOTION.angular_speed, D, 'turn rate of free motions [rad/s]',
                             (1e-3, 5.0)),
    'motion.stroke_speed': (MOTION.stroke_speed, D, 'jaw opening and closing speed [m/s]',
                            (1e-4, 0.5)),
    'motion.contact_gap': (MOTION.contact_gap, D, 'last part of the closing done slowly [m]',
                           (0.0, 0.02)),
    'motion.contact_speed': (MOTION.contact_speed, D, 'closing speed over the contact gap '
                             '[m/s]', (1e-4, 0.1)),
    'motion.settle_time': (MOTION.settle_time, D, 'hold after closing, before the push [s]',
                           (0.0, 5.0)),
    'motion.approach_distance': (MOTION.approach_distance, D, 'pre-contact stand-off [m]',
                                 (1e-3, 0.3)),
    'motion.retreat_distance': (MOTION.retreat_distance, D, 'retreat after the push [m]',
                                (1e-3, 0.3)),
    'motion.clearance': (MOTION.clearance, D, 'extra opening per finger while approaching [m]',
                         (0.0, 0.05)),
    'motion.straight_push_height': (MOTION.straight_push_height, D, 'fingertip height of '
                                    'straight pushes [m]', (0.0, 0.5)),
    'motion.push_height': (MOTION.push_height, D, 'fingertip height of two-edge pushes [m]',
                           (0.0, 0.5)),
    'motion.transfer_height': (MOTION.transfer_height, D, 'fingertip height of free travel '
                               '[m], above the object', (0.0, 1.0)),
    'motion.transfer_clearance': (MOTION.transfer_clearance, D, 'a transfer goes straight at the '
                                  'height it starts (no lift) where both fingers keep this far '
                                  'from the footprint [m]; 0: always lift to transfer_height',
                                  (0.0, 0.1)),
    'control_rate': (50.0, D, 'setpoint rate [Hz] (wall clock); start-up only', (1.0, 1000.0)),
    'goal.rotation_centre': ([0.0, -0.25], DA, 'rotation centre [m], object frame; goal_pose '
                             'overrides', None),
    'goal.angle': (math.radians(60.0), D, 'signed rotation angle [rad]; goal_pose overrides',
                   (-2 * math.pi, 2 * math.pi)),
    'straight.contact_point': ([0.0, -0.06], DA, 'contact of ~/push_straight [m], object frame',
                               None),
    'straight.distance': (0.05, D, 'push distance of ~/push_straight [m]', (1e-3, 0.3)),
    'translate.displacement': ([0.05, 0.0], DA, 'displacement of ~/translate [m], table frame',
                               None),
    'se2.source': ('latest', S, 'goal of ~/go_to: latest (whichever of goal_pose and a set of '
                   'se2.goal came last), goal_pose or parameters (se2.goal)', None),
    'se2.goal': ([0.5, 0.0, 0.0], DA, 'goal of ~/go_to with se2.source parameters: x [m], '
                 'y [m], yaw [rad], table frame', None),
    'se2.min_margin': (0.05, D, "every step's configuration has at least this sticking "
                       'margin', (0.0, 1.0)),
    'se2.margin_enough': (0.1, D, 'a weakest margin above this scores no more (a comfortable '
                          'direct turn beats a detour)', (0.0, 10.0)),
    'se2.step_cost': (0.05, D, 'score lost by each step after the first', (0.0, 10.0)),
    'se2.length_cost': (0.1, D, "score lost per metre of the object's path [1/m]",
                        (0.0, 100.0)),
    'watch.enabled': (True, B, 'watch the push through object/pose (false: open loop, for '
                      'use without a tracker)', None),
    'watch.abort_position': (0.005, D, 'slip bound: object origin against the gripper [m]',
                             (1e-4, 0.1)),
    'watch.abort_yaw': (math.radians(5.0), D, 'slip bound: object yaw against the gripper '
                        '[rad]', (1e-3, 1.0)),
    'watch.abort_lost': (0.5, D, 'longest time without object/pose during a push [s]',
                         (0.01, 10.0)),
    'watch.max_pose_age': (0.5, D, 'object/pose older than this cannot start a motion [s]',
                           (0.01, 100.0)),
    'watch.requester': (True, B, 'stop a motion when a client of its service leaves the graph '
                        '(its requester stopped or died: Ctrl-C, SIGTERM, SIGKILL), checked '
                        'every 0.1 s', None),
    'watch.pose_wait': (2.0, D, 'a motion asked for without a fresh object/pose waits this '
                        'long for one before it is refused [s] (wall clock)', (0.0, 30.0)),
    'table_frame': ('table', S, 'frame of poses and commands', None),
}


ARM_MODELS = ('none', 'panda')
ARRIVAL_TOL = (2e-3, math.radians(1.0))   # [m], [rad]: the arm at a motion's last setpoint
ARRIVAL_TIMEOUT = 2.0                     # [s] (wall clock) it is waited for before answering
SE2_SOURCES = ('latest', 'goal_pose', 'parameters')


CHOICES = {'arm.model': tuple(ARM_MODELS), 'se2.source': tuple(SE2_SOURCES)}


def check_parameter(name, value):
    """Return an error string for a bad parameter value, or ``None`` when it is acceptable."""
    spec = PARAMETERS.get(name)
    if spec is None:
        return None
    if spec[1] == S and not value:
        return f'{name} must not be empty'
    if name == 'arm.model' and value not in ARM_MODELS:
        return f'arm.model must be one of {", ".join(ARM_MODELS)}, not {value!r}'
    if name == 'arm.base' and (len(value) != 3 or not all(math.isfinite(v) for v in value)):
        return f'arm.base must be 3 finite numbers (x, y, yaw), got {list(value)}'
    if name == 'se2.goal' and (len(value) != 3 or not all(math.isfinite(v) for v in value)):
        return f'se2.goal must be 3 finite numbers (x, y, yaw), got {list(value)}'
    if name == 'se2.source' and value not in SE2_SOURCES:
        return f'se2.source must be one of {", ".join(SE2_SOURCES)}, not {value!r}'
    return check_table_value(name, value, spec, pairs=('supports.points',),
                             ranges=('workspace.x', 'workspace.y', 'workspace.z'),
                             points=('goal.rotation_centre', 'straight.contact_point',
                                     'translate.displacement'),
                             nonnegative=('supports.weights',), nonzero=('goal.angle',))


class Busy(RuntimeError):
    """A motion was asked for while one runs."""


class Pusher(LeanNode):
    """Plans, checks and streams the pusher's motions; watches them through the tracker."""

    def __init__(self, **kwargs):
        """Declare parameters, topics and services (kwargs go to Node)."""
        super().__init__('pusher', **kwargs)
        setup_parameters(self, PARAMETERS, check_parameter, choices=CHOICES)
        latched = LATCHED
        self._lock = threading.RLock()
        sub = self.create_subscription
        sub(PoseArray, 'tec/selected', self._on_selected, latched)
        sub(Float64, 'tec/stroke', self._on_stroke, latched)
        sub(PoseStamped, 'object/pose', self._on_object_pose, 10)
        sub(PoseStamped, 'pusher/pose', self._on_tcp_pose, qos_profile_sensor_data)
        sub(JointState, 'gripper/joint_states', self._on_joints, qos_profile_sensor_data)
        sub(PoseStamped, 'goal_pose', self._on_goal, 10)
        sub(PointCloud2, 'friction/support_points', self._on_supports, latched)
        self._cmd_pub = self.create_publisher(PoseStamped, 'pusher/command', 10)
        self._grip_pub = self.create_publisher(Float64, 'gripper/command', 10)
        self._plan_pub = self.create_publisher(Path, 'pusher/plan', latched)
        self._state_pub = self.create_publisher(String, 'pusher/state', 10)
        self.create_service(Trigger, '~/stop', self._on_stop)
        # A motion service answers when the motion has ended: it waits in a helper node on
        # its own executor thread (params.HelperNode), with this node's service names
        # (pusher/execute_tec, ...), while the control timer, the inputs and ~/stop go on
        # here; a lock guards the shared state.
        self._helper = HelperNode(self, 'motion_services', threads=2)
        for name, kind in (('execute_tec', 'tec'), ('push_straight', 'straight'),
                           ('translate', 'translate'), ('go_to', 'se2')):
            self._helper.create_service(Trigger, f'{self.get_name()}/{name}',
                                        self._service(kind, f'{self.get_name()}/{name}'),
                                        callback_group=ReentrantCallbackGroup())
        self._selected = None     # TecConfig from tec/selected
        self._stroke = None       # from tec/stroke
        self._object = None       # (stamp [s], (x, y, yaw)) latest object/pose
        self._tcp = None          # (x, y, z, yaw) latest pusher/pose
        self._tcp_history = deque(maxlen=2000)   # (stamp, x, y, yaw)
        self._measured_stroke = None
        self._goal = None
        on_goal_parameters(self, self._forget_goal_pose)
        self._se2_param_latest = False   # se2.goal set after the last goal_pose arrived
        self.add_post_set_parameters_callback(self._on_se2_goal)
        self._supports = None
        self._motion = None       # dict of the running motion
        self._sequence = None     # {'stop': reason or None} while ~/go_to runs its steps
        on_clock_back(self, self._forget_stamped)
        # Setpoints go out at a steady (wall-clock) rate: a sim-time timer fires as /clock
        # arrives, 20-90 ms apart at 50 Hz.  The plan's time is the node clock's, so a paused
        # simulator pauses the motion.
        self._timer = self.create_timer(1.0 / self._param('control_rate'), self._tick,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info('pusher ready: ~/execute_tec, ~/push_straight, ~/translate, '
                               '~/go_to, ~/stop')

    # ---------------------------------------------------------------- inputs
    def _param(self, name):
        return checked_parameter(self, name, check_parameter)

    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_selected(self, msg):
        try:
            cp1, n1, cp2, n2 = pose_array_to_tec(msg)
        except ConversionError as e:
            self.get_logger().error(f'ignored tec/selected: {e}', throttle_duration_sec=1.0)
            return
        with self._lock:
            self._selected = TecConfig(cp1, cp2, n1, n2)

    def _on_stroke(self, msg):
        if not math.isfinite(msg.data) or msg.data <= 0:
            self.get_logger().error(f'ignored tec/stroke: {msg.data} is not a positive stroke',
                                    throttle_duration_sec=1.0)
            return
        with self._lock:
            self._stroke = float(msg.data)

    def _on_object_pose(self, msg):
        frame = msg.header.frame_id
        if frame not in ('', self._param('table_frame')):
            self.get_logger().error(f'ignored object/pose in frame {frame!r}: expected '
                                    f'{self._param("table_frame")!r}', throttle_duration_sec=1.0)
            return
        try:
            pose = pose_to_pose2d(msg.pose)
        except ConversionError as e:
            self.get_logger().error(f'ignored object/pose: {e}', throttle_duration_sec=1.0)
            return
        stamp = stamp_to_seconds(msg.header.stamp)
        with self._lock:
            self._object = (stamp, pose)
            m = self._motion
            if m is None:
                return
            run = m['run']
            if run.watch is None or run.abort_reason is not None or not run.in_push:
                return
            tcp = None
            if run.plan.kind != 'straight':   # one contact: the object may turn; not lost
                tcp = self._tcp_at(stamp)
                if tcp is None:
                    return
            why = run.observe(stamp, tcp, pose, self._now())
            if why:
                self._stopped(run)

    def _on_tcp_pose(self, msg):
        try:
            x, y, z, yaw = pose_to_tcp(msg.pose, math.radians(5.0))
        except ConversionError as e:
            self.get_logger().error(f'ignored pusher/pose: {e}', throttle_duration_sec=1.0)
            return
        stamp = stamp_to_seconds(msg.header.stamp)
        with self._lock:
            self._tcp = (x, y, z, yaw)
            if self._tcp_history and stamp < self._tcp_history[-1][0]:
                self._tcp_history.clear()   # time went back: the simulator was reset
            self._tcp_history.append((stamp, x, y, yaw))

    def _on_joints(self, msg):
        try:
            stroke = joint_stroke(msg, self._param('gripper.joints'))
        except ConversionError as e:
            self.get_logger().error(f'ignored gripper/joint_states: {e}',
                                    throttle_duration_sec=5.0)
            return
        with self._lock:
            self._measured_stroke = stroke

    def _forget_stamped(self):
        self._object = None
        self._tcp_history.clear()

    def _forget_goal_pose(self):
        with self._lock:
            if self._goal is not None:
                self.get_logger().info('goal.* set: the last goal_pose no longer applies')
            self._goal = None

    def _on_goal(self, msg):
        try:
            pose_to_pose2d(msg.pose)
        except ConversionError as e:
            self.get_logger().error(f'ignored goal_pose: {e}', throttle_duration_sec=1.0)
            return
        with self._lock:
            self._goal = msg
            self._se2_param_latest = False

    def _on_se2_goal(self, params):
        if any(p.name == 'se2.goal' for p in params):
            with self._lock:
                self._se2_param_latest = True

    def _on_supports(self, msg):
        try:
            supports = cloud_to_supports(msg)
        except ConversionError as e:
            self.get_logger().error(f'ignored friction/support_points: {e}',
                                    throttle_duration_sec=1.0)
            return
        with self._lock:
            self._supports = supports

    def _tcp_at(self, stamp):
        """Measured planar TCP at ``stamp``, interpolated in the history; None if not held."""
        h = self._tcp_history
        if not h or stamp < h[0][0] - 1e-9 or stamp > h[-1][0] + 0.05:
            return None
        ts = np.fromiter((e[0] for e in h), float, len(h))
        i = int(np.searchsorted(ts, stamp))
        if i == 0 or i >= len(h):
            e = h[min(i, len(h) - 1)]
            return e[1], e[2], e[3]
        a, b = h[i - 1], h[i]
        s = (stamp - a[0]) / (b[0] - a[0]) if b[0] > a[0] else 1.0
        return (a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2]),
                a[3] + s * wrap_angle(b[3] - a[3]))

    # ---------------------------------------------------------------- planning
    def _model(self):
        try:
            points, weights = supports_from(self._param, self._supports)
        except ValueError as e:
            raise PlanRefused(str(e)) from None
        return polygon_from(self._param), points, weights, gripper_from(self._param)

    def _options(self):
        return motion_options(self._param)

    def _limits(self, gripper):
        return plan_limits(self._param, gripper, self._reach())

    def _reach(self):
        """Return the arm's reachability query for the plan check (None without an arm)."""
        key = (self._param('arm.model'), tuple(self._param('arm.base')))
        if key[0] == 'none':
            return None
        if getattr(self, '_arm_reach', (None, None))[0] != key:
            from tecpush_ros.sim.arm import ArmReach
            self._arm_reach = (key, ArmReach(key[1]))
        return self._arm_reach[1]

    def _await_object_pose(self):
        """
        Wait up to ``watch.pose_wait`` [s] (wall clock) for a fresh ``object/pose``.

        Each subscriber discovers a tracker (re)started a moment ago in its own time: a request
        sent as soon as its caller has seen the tracker's first pose can find none here yet.
        Returns at once when the latest pose is fresh; :meth:`_start_state` refuses after.
        """
        def fresh():
            with self._lock:
                obj = self._object
            return obj is not None and -0.1 <= self._now() - obj[0] <= self._param(
                'watch.max_pose_age')
        self._wait_until(fresh, self._param('watch.pose_wait'), 0.02)

    def _wait_until(self, ready, timeout, period):
        """
        Poll ``ready()`` every ``period`` [s] until true, ``timeout`` [s] or a shutdown.

        Returns ``(ready, waited [s])`` (wall clock).
        """
        t0 = time.monotonic()
        while True:
            if ready():
                return True, time.monotonic() - t0
            if time.monotonic() - t0 >= timeout or not self.context.ok():
                return False, time.monotonic() - t0
            time.sleep(period)

    def _start_state(self):
        """Return the TCP, stroke and object pose now; PlanRefused when one is missing or old."""
        if self._tcp is None:
            raise PlanRefused('no pusher/pose received: is the arm (or pybullet_sim) running?')
        if self._object is None:
            raise PlanRefused('no object/pose received: is pose_tracker running and '
                              'registered?')
        age = self._now() - self._object[0]
        if age < -0.1:
            raise PlanRefused(f'object/pose is stamped {-age:.2f} s in the future: from before '
                              'a clock reset?')
        if age > self._param('watch.max_pose_age'):
            raise PlanRefused(f'object/pose is {age:.2f} s old (bound '
                              f'{self._param("watch.max_pose_age"):.2f} s): tracking lost?')
        stroke = self._measured_stroke
        if stroke is None:
            stroke = self._param('gripper.max_stroke')
        return self._tcp, stroke, self._object[1]

    def _goal_rotation(self, object_pose):
        """``(centre (2,) object frame, angle, source)`` of the TEC goal."""
        if self._goal is None:
            return (np.asarray(self._param('goal.rotation_centre'), float),
                    float(self._param('goal.angle')), 'parameters')
        frame = self._goal.header.frame_id
        if frame not in ('', self._param('table_frame')):
            raise PlanRefused(f'goal_pose is in frame {frame!r}, expected the table frame '
                              f'{self._param("table_frame")!r}')
        disp = se2_compose(se2_inverse(object_pose), pose_to_pose2d(self._goal.pose))
        centre = fixed_point(disp)
        if centre is None:
            raise PlanRefused('goal_pose is a pure translation of the object: call ~/translate')
        return centre, float(wrap_angle(disp[2])), 'goal_pose'

    def plan(self, kind, step=None):
        """
        Build and check the plan of ``kind``; PlanRefused says why it cannot be done.

        ``kind`` ``'step'`` is one :class:`~tecpush_ros.core.planning.PlanStep` of ``~/go_to``
        (``step``), planned from the object's pose now.
        """
        with self._lock:
            polygon, points, weights, gripper = self._model()
            tcp, stroke, pose = self._start_state()
            opts = self._options()
            if opts.transfer_height < self._param('object.height') + 0.005:
                raise PlanRefused(f'motion.transfer_height {opts.transfer_height:.3f} m is not '
                                  "above the object's top by 5 mm")
            limits = self._limits(gripper)
            stroke = min(max(stroke, gripper.effective_min_stroke), gripper.max_stroke)
            footprint = polygon.transformed(pose)
            height = self._param('object.height')

            def check(p):
                check_plan(p, limits, footprint, height, 1.0 / self._param('control_rate'))

            selected = rotation = None
            if kind == 'tec' and self._selected is not None and self._stroke is not None:
                selected = (self._selected, self._stroke)
                centre, angle, source = self._goal_rotation(pose)
                rotation = (centre, angle)
            plan, info = plan_motion(kind, self._param, tcp, stroke, pose, polygon, points,
                                     weights, gripper, opts, check, selected, rotation, step)
            if kind == 'tec':
                info = {'goal': source, 'rotation_centre_object': [float(v) for v in centre],
                        'selected': self._selected.as_dict()}
            plan.info.update(info)
            return plan, pose, opts, gripper

    # ---------------------------------------------------------------- execution
    def _requester(self, service):
        """Return a :class:`RequesterWatch` of ``service`` (None: ``watch.requester`` false)."""
        if not self._param('watch.requester'):
            return None
        return self._helper.requester_watch(service)

    def _service(self, kind, service):
        def callback(request, response):
            requester = self._requester(service)
            result = (self.go_to(requester) if kind == 'se2' else
                      self.execute(kind, requester=requester))
            response.success = bool(result['success'])
            response.message = json.dumps(result, separators=(',', ':'))
            # the motion's plans and records freed: their heap back to the system (the soak
            # read this node's memory 159 MB to 196 MB and back after its trials)
            release_free_memory()
            return response
        return callback

    def _se2_goal(self):
        """Return the goal pose ``(3,)`` (table frame) of ``~/go_to``."""
        source = self._param('se2.source')
        if source == 'parameters' or (source == 'latest' and self._se2_param_latest):
            return np.asarray(self._param('se2.goal'), float)
        if self._goal is None:
            raise PlanRefused(f'se2.source is {source}, but no goal_pose arrived' + (
                ' and se2.goal was not set' if source == 'latest' else ''))
        frame = self._goal.header.frame_id
        if frame not in ('', self._param('table_frame')):
            raise PlanRefused(f'goal_pose is in frame {frame!r}, expected the table frame '
                              f'{self._param("table_frame")!r}')
        return np.asarray(pose_to_pose2d(self._goal.pose), float)

    def go_to(self, requester=None):
        """
        Plan the steps to the SE(2) goal, check them all, run them in turn; the JSON result.

        A ``requester`` (:class:`~tecpush_ros.ros.helper.RequesterWatch`) that leaves stops
        the step under way and starts no other.

        The answer has ``plan`` (:meth:`~tecpush_ros.core.planning.SE2Plan.as_dict`: each
        step's kind, centre or displacement, configuration and margin), ``plan_ms``,
        ``steps`` (each step's motion result), ``end_pose``, ``yaw_error_deg`` and
        ``position_error_mm`` (tracked, against the goal), ``slip_mm`` (the largest of the
        steps); on failure ``failed_step`` (``plan``, or ``step K (kind): phase``) and
        ``reason``.
        """
        self._await_object_pose()
        t0 = time.perf_counter()
        try:
            with self._lock:   # the inputs now; the search runs without the lock
                if self._motion is not None or self._sequence is not None:
                    raise Busy('busy: a motion is running; call ~/stop first')
                polygon, points, weights, gripper = self._model()
                tcp, stroke, pose = self._start_state()
                goal = self._se2_goal()
                opts, limits = self._options(), self._limits(gripper)
                stroke = min(max(stroke, gripper.effective_min_stroke), gripper.max_stroke)
                planner = se2_planner(self._param, polygon, points, weights, gripper)
                height, period = self._param('object.height'), 1.0 / self._param('control_rate')
                frame = self._param('table_frame')
                self._sequence = {'stop': None}     # reserved: other motions are refused
        except (PlanRefused, ValueError, Busy) as e:
            self.get_logger().error(f'go_to refused: {e}')
            return {'success': False, 'kind': 'se2', 'failed_step': 'plan', 'reason': str(e)}
        motions = []

        def validate(p):
            motions[:] = check_motions(p, tcp, stroke, polygon, height, gripper, opts, limits,
                                       period)
        try:
            plan = planner.plan(pose, goal, validate)
        except (PlanRefused, ValueError) as e:
            with self._lock:
                self._sequence = None
            self.get_logger().error(f'go_to refused: {e}')
            return {'success': False, 'kind': 'se2', 'failed_step': 'plan', 'reason': str(e)}
        if motions:
            chain = MotionPlan('se2', [g for m in motions for g in m.segments])
            self._plan_pub.publish(plan_to_path(chain, frame, self.get_clock().now().to_msg()))
        out = {'success': False, 'kind': 'se2', 'goal': [round(float(v), 5) for v in goal],
               'plan': plan.as_dict(), 'plan_ms': round(1e3 * (time.perf_counter() - t0), 1),
               'steps': []}
        self.get_logger().info(f'go_to: {len(plan.steps)} steps ({plan.info["label"]}), '
                               f'weakest margin {plan.weakest_margin:.3f}')

        def stopped():
            gone = requester.gone() if requester is not None else None
            with self._lock:
                if gone and not self._sequence['stop']:
                    self._sequence['stop'] = gone
                return self._sequence['stop']
        try:
            out.update(run_se2_steps(plan, lambda k, step: self.execute('step', step, requester),
                                     stopped))
        finally:
            with self._lock:
                self._sequence = None
        if not out['success']:
            return out
        with self._lock:
            end = self._object[1] if self._object else None
        if end is not None:
            out.update(se2_end(end, goal))
        return out

    def execute(self, kind, step=None, requester=None):
        """
        Plan, check and run one motion; return the JSON-ready result when it has ended.

        ``kind`` ``'step'`` runs ``step`` of the ``~/go_to`` under way (its chain was
        published already); any other motion is refused while one runs or ``~/go_to`` does.
        A ``requester`` (:class:`~tecpush_ros.ros.helper.RequesterWatch`) that leaves the
        graph stops the motion (its way out, as ``~/stop``): a motion nobody waits for does
        not run on.
        """
        if kind != 'step':
            self._await_object_pose()
        selected = None
        try:
            with self._lock:
                if kind == 'tec' and self._selected is not None:
                    # the configuration this call plans: its caller can tell a stale one
                    selected = self._selected.as_dict()
                if self._motion is not None:
                    run = self._motion['run']
                    raise Busy(f'busy: a {run.plan.kind} motion is running '
                               f'(phase {run.phase}); call ~/stop first')
                if self._sequence is not None and kind != 'step':
                    raise Busy('busy: ~/go_to is running its steps; call ~/stop first')
                plan, pose, opts, gripper = self.plan(kind, step)
                done = threading.Event()
                watch = None
                if self._param('watch.enabled'):
                    watch = StickingWatch(self._param('watch.abort_position'),
                                          self._param('watch.abort_yaw'),
                                          self._param('watch.abort_lost'))
                if kind != 'step':   # first: building and sending a long Path takes a while
                    self._plan_pub.publish(plan_to_path(plan, self._param('table_frame'),
                                                        self.get_clock().now().to_msg()))
                # the motion executor the in-process trials measure too (core.execution)
                m = {'run': MotionRun(plan, self._now(), watch, gripper, opts),
                     'done': done, 'start_pose': pose, 'requester': requester}
                self._motion = m
        except (PlanRefused, ValueError, Busy) as e:
            self.get_logger().error(f'{kind} refused: {e}')
            out = {'success': False, 'kind': kind, 'failed_step': 'plan', 'reason': str(e)}
            if selected is not None:   # set for a tec call only
                out['selected'] = selected
            return out
        self.get_logger().info(f'{kind}: {plan.duration:.1f} s planned')
        while not done.wait(0.05):
            pass
        if not m['run'].done:
            return {'success': False, 'kind': kind, 'reason': 'shutting down'}
        arrived, waited = self._await_arrival(m['run'].active.end_tcp())
        with self._lock:
            end = self._object[1] if self._object else None
        out = m['run'].result(m['start_pose'], end)
        out.update(arrived=arrived, arrival_wait_s=round(waited, 3))
        return out

    def _await_arrival(self, target):
        """
        Wait until the measured TCP is at ``target`` ``(4,)``, the motion's last setpoint.

        The arm follows its setpoints with a lag: a motion that ends at its retreat, near the
        object, is answered once the arm is there (within :data:`ARRIVAL_TOL`), so that the
        next motion is planned from where the arm is rather than from where it was some steps
        before.  ``(arrived, waited [s])``; after :data:`ARRIVAL_TIMEOUT` (wall clock) the
        answer goes anyway with ``arrived`` false (the next plan's check decides).
        """
        def there():
            with self._lock:
                tcp = self._tcp
            return tcp is not None and math.dist(tcp[:3], target[:3]) <= ARRIVAL_TOL[0] and \
                abs(wrap_angle(tcp[3] - target[3])) <= ARRIVAL_TOL[1]
        return self._wait_until(there, ARRIVAL_TIMEOUT, 0.01)

    def _stopped(self, run):
        """Say that ``run`` switched to its way out (lock held)."""
        self.get_logger().warning(f'{run.plan.kind} stopped in {run.failed_phase}: '
                                  f'{run.abort_reason}')

    def _abort(self, run, why):
        """Switch the running motion to its way out (lock held)."""
        if run.abort_reason is None:
            run.abort(why, self._now())
            self._stopped(run)

    def _on_stop(self, request, response):
        with self._lock:
            m = self._motion
            if self._sequence is not None:     # no step of ~/go_to starts after this
                self._sequence['stop'] = 'stopped by ~/stop'
            if m is None and self._sequence is not None:
                response.success, msg = True, {'success': True, 'stopped': 'se2',
                                               'phase': 'between steps'}
            elif m is None:
                response.success, msg = True, {'success': True, 'stopped': None,
                                               'reason': 'no motion was running'}
            else:
                run = m['run']
                self._abort(run, 'stopped by ~/stop')
                response.success, msg = True, {'success': True, 'stopped': run.plan.kind,
                                               'phase': run.failed_phase}
        response.message = json.dumps(msg, separators=(',', ':'))
        return response

    def _tick(self):
        with self._lock:
            m = self._motion
            if m is None:
                return
            run = m['run']
            now = self._now()
            was = run.abort_reason
            gone = m['requester'].gone() if m['requester'] and was is None else None
            sp = run.tick(now, stop=gone)
            if was is None and run.abort_reason is not None:
                self._stopped(run)
            if sp is None:
                return
            frame = self._param('table_frame')
            stamp = seconds_to_stamp(now)   # the time the setpoint is for
            self._cmd_pub.publish(pose_stamped(tcp_to_pose(*sp.tcp), frame, stamp))
            self._grip_pub.publish(Float64(data=sp.stroke))
            w = run.watch
            self._state_pub.publish(String(data=json.dumps({
                'kind': run.plan.kind, 'phase': sp.phase,
                'progress': round(sp.progress, 4), 'stopping': sp.stopping,
                'slip_mm': round(1e3 * w.position, 3) if w else None,
                'slip_deg': round(math.degrees(w.yaw), 3) if w else None},
                separators=(',', ':'))))
            if sp.done:
                self._motion = None
                m['done'].set()

    def destroy_node(self):
        """Release a waiting service call, then destroy the node."""
        with self._lock:
            if self._motion is not None:
                self._motion['done'].set()
        self._helper.destroy()
        reach = getattr(self, '_arm_reach', (None, None))[1]
        if reach is not None:
            reach.close()
        return super().destroy_node()


def main(args=None):
    """Run the node until Ctrl-C or SIGTERM; return the exit code (1: it could not start)."""
    return run(Pusher, 'pusher', args)


if __name__ == '__main__':
    raise SystemExit(main())
