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
The ``pybullet_sim`` node: pybullet in place of the arm, the gripper and the RGB-D camera.

Subscribes ``pusher/command`` (PoseStamped: the TCP setpoint, table frame) and
``gripper/command`` (Float64: stroke [m]).  Publishes ``/clock``, ``pusher/pose``,
``gripper/joint_states``, ``joint_states`` (the arm's joints, where the scenario has an arm,
then the fingers'), ``sim/object_pose`` (ground truth), ``sim/contact_wrench`` (the
fingers' force on the object, table frame, moment about the object origin) and ``sim/slip``
(Float64 [m], validation only: the judge's signals, never a node's input); the wrist
force-torque sensor ``ft_sensor/wrench`` (WrenchStamped, frame ``tcp``: the object's wrench on
the tool with the scenario's ``force_sensor`` noise and bias, at its rate: the force a node
may use); and the camera: ``camera/color/image_raw`` (rgb8),
``camera/depth/image_raw`` (32FC1, m), ``camera/color/camera_info``,
``camera/depth/camera_info`` and ``camera/pose`` (PoseStamped; also /tf where tf2_ros exists).
Services ``sim/reset``, ``sim/pause``, ``sim/resume`` (std_srvs/Trigger).  Every stamp is sim
time; run the other nodes with ``use_sim_time:=true``.  ``/diagnostics`` (every
``diagnostics_period`` of wall time) gives the real-time factor reached (``real_time_factor``,
simulated seconds per wall second over the period; WARN under 0.9 of the target): topic rates
in wall time (``ros2 topic hz``) are the sim-time rates times it, ``ros2 topic hz -s`` gives
the sim-time rates.
"""

import json
import math
import os
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TransformStamped, WrenchStamped
from rcl_interfaces.msg import ParameterType
from rclpy.clock import Clock as RosClock, ClockType
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
from tecpush_ros.core.scenario import load_scenario
from tecpush_ros.ros.conversions import (camera_info_msg, ConversionError, image_to_msg,
                                         matrix_to_pose, pose2d_to_pose, pose_from_values,
                                         pose_stamped, pose_to_tcp, seconds_to_stamp,
                                         stamp_to_seconds)
from tecpush_ros.ros.lean import LeanNode
from tecpush_ros.ros.parameters import (check_initial, check_number, D, declare_parameters,
                                        refuse_bad, S, StartupError)
from tecpush_ros.ros.runtime import release_free_memory
from tecpush_ros.ros.runtime import run
from tecpush_ros.sim.schedule import hold_for_tracker, Periodic, RealTimeMeter
from tecpush_ros.sim.world import SetpointRefused, SimSettings, SimWorld


# name: (default, type, description, (low, high) or None)
PARAMETERS = {
    'scenario': ('default', S, 'scenario name or YAML file, in config/scenarios or '
                 "scenario_directories (or the start-up file's directory); at sim/reset", None),
    'scenario_directories': ('', S, 'more directories scenarios and textures are read from, '
                             "separated by ':'; start-up only", None),
    'seed': (0, ParameterType.PARAMETER_INTEGER, 'seed of everything random (camera noise)',
             (0, 2 ** 31 - 1)),
    'friction_model': ('coulomb', S, 'ground friction: coulomb (applied at the feet) or '
                       'pybullet (its cone friction); at sim/reset', None),
    'camera_mount': ('', S, 'wrist or fixed; "" takes the scenario\'s; at sim/reset', None),
    'time_step': (1.0 / 240.0, D, 'physics step [s]; at sim/reset', (1e-4, 0.02)),
    'real_time_factor': (1.0, D, 'sim seconds per wall second; 0 runs as fast as the '
                         'processes keep up (see fast.max_tracker_lead)', (0.0, 100.0)),
    'fast.max_tracker_lead': (0.15, D, 'at real_time_factor 0 the simulation waits while it '
                              "leads the live tracker's object/pose by more than this [s of "
                              'sim time] (0: never waits)', (0.0, 10.0)),
    'camera_rate': (16.7, D, 'RGB-D frame rate [Hz], sim time; 0 disables the camera',
                    (0.0, 100.0)),
    'state_rate': (50.0, D, 'rate of pose, joint-state, wrench and slip topics [Hz]',
                   (1.0, 1000.0)),
    'clock_rate': (50.0, D, '/clock rate [Hz] of sim time: the resolution of the clock of '
                   'every use_sim_time node, each of which takes every message', (1.0, 1000.0)),
    'table_frame': ('table', S, 'fixed frame of every pose', None),
    'camera_frame': ('camera_color_optical_frame', S, 'optical frame of the camera', None),
    'diagnostics_period': (1.0, D, 'period of /diagnostics [s], wall clock: the real-time '
                           'factor reached over it; start-up only', (0.05, 60.0)),
    'tcp_tilt_tolerance': (math.radians(1.0), D, 'largest angle of a pusher/command TCP z axis '
                           'from straight down [rad]; others are refused', (0.0, 0.5)),
}
STRING_CHOICES = {'friction_model': ('coulomb', 'pybullet'),
                  'camera_mount': ('', 'wrist', 'fixed')}


def check_parameter(name, value):
    """Return an error string for a bad parameter value, or ``None`` when acceptable."""
    spec = PARAMETERS.get(name)
    if spec is None:
        return None
    _, ptype, _, rng = spec
    if ptype in (D, ParameterType.PARAMETER_INTEGER):
        err = check_number(name, value, rng)
        if err:
            return err
    if name in STRING_CHOICES and value not in STRING_CHOICES[name]:
        return f'{name} must be one of {STRING_CHOICES[name]}, got {value!r}'
    if ptype == S and name in ('scenario', 'table_frame', 'camera_frame') and not value:
        return f'{name} must not be empty'
    return None


def read_directories(value, scenario):
    """
    Return the directories scenarios are read from besides the shipped ones.

    ``value`` is ``scenario_directories`` (``:``-separated); a start-up ``scenario`` that names
    an existing file adds that file's directory (it was named at start-up, as they are).
    """
    dirs = [os.path.abspath(os.path.expanduser(d)) for d in value.split(os.pathsep) if d]
    if os.path.isfile(scenario):
        dirs.append(os.path.dirname(os.path.abspath(scenario)))
    return dirs


class PybulletSim(LeanNode):
    """Steps a :class:`~tecpush_ros.sim.world.SimWorld` and publishes it in sim time."""

    TICK = 0.005   # [s] wall period of the stepping timer
    # Behind real time, the world slows down rather than stepping in long batches that no
    # command reaches (a stream of setpoints must arrive between steps): at most 16.7 ms of sim
    # time a tick, under the pusher's 20 ms control period.  With 12 (50 ms), every node in
    # one process (``demo --single-process``) had the finger lag its setpoints by up to 9.8 mm
    # and leave the edge by 2.6 mm during an estimation push.
    # real_time_factor 0 (as fast as possible) steps as many a tick, for the same reason: with
    # 25 (104 ms) the commands of a stream reached the world one a tick, ever later, the arm
    # 27 mm behind its setpoints at the end of a push and there 0.4-1.0 s after its last one
    MAX_STEPS_PER_TICK = 4

    def __init__(self, **kwargs):
        """Declare parameters, load the scenario, build the world and the interfaces."""
        super().__init__('pybullet_sim', **kwargs)
        declare_parameters(self, PARAMETERS, STRING_CHOICES)
        # Scenario and texture files come from the package and the directories named at
        # start-up, never from anywhere a run-time parameter names.
        self._read_dirs = read_directories(self._param('scenario_directories'),
                                           self._param('scenario'))
        check_initial(self, PARAMETERS, self._check)
        self.add_on_set_parameters_callback(refuse_bad(self._check))
        self.world = None
        try:
            self._build_world()
        except (OSError, ValueError) as e:
            raise StartupError(f'cannot build the world: {e}') from None
        reliable = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE)
        # Reliable, 10 deep: with the large-message DDS profile every frame arrives.
        camera_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        pub = self.create_publisher
        self._clock_pub = pub(Clock, '/clock', 10)
        self._tcp_pub = pub(PoseStamped, 'pusher/pose', reliable)
        self._joints_pub = pub(JointState, 'gripper/joint_states', reliable)
        # every joint: the arm's (scenario ``arm: {model: panda}``), then the fingers
        self._arm_joints_pub = pub(JointState, 'joint_states', reliable)
        self._object_pub = pub(PoseStamped, 'sim/object_pose', reliable)
        self._wrench_pub = pub(WrenchStamped, 'sim/contact_wrench', reliable)
        self._slip_pub = pub(Float64, 'sim/slip', reliable)
        self._ft_pub = pub(WrenchStamped, 'ft_sensor/wrench', reliable)
        self._color_pub = pub(Image, 'camera/color/image_raw', camera_qos)
        self._depth_pub = pub(Image, 'camera/depth/image_raw', camera_qos)
        self._info_pub = pub(CameraInfo, 'camera/color/camera_info', camera_qos)
        self._depth_info_pub = pub(CameraInfo, 'camera/depth/camera_info', camera_qos)
        self._camera_pose_pub = pub(PoseStamped, 'camera/pose', camera_qos)
        self.create_subscription(PoseStamped, 'pusher/command', self._on_pusher_command, 10)
        # the tracker's poses, for real_time_factor 0 not to run ahead of it
        self._tracked = (None, None)     # (stamp [s, sim], receipt [s, monotonic])
        self.create_subscription(PoseStamped, 'object/pose', self._on_tracked_pose, 10)
        self.create_subscription(Float64, 'gripper/command', self._on_gripper_command, 10)
        self.create_service(Trigger, 'sim/reset', self._on_reset)
        self.create_service(Trigger, 'sim/pause', self._on_pause)
        self.create_service(Trigger, 'sim/resume', self._on_resume)
        self._tf = None
        try:
            from tf2_ros import TransformBroadcaster
            self._tf = TransformBroadcaster(self)
        except ImportError:
            self.get_logger().info('tf2_ros not available: camera/pose only, no /tf')
        self.paused = False
        self._sync()
        self._timer = self.create_timer(self.TICK, self._tick)
        self._diag_pub = pub(DiagnosticArray, '/diagnostics', 10)
        self._meter = RealTimeMeter(time.monotonic(), self.world.time)
        self._frames = 0   # camera frames published, for their wall-time rate
        self._frames_meter = RealTimeMeter(time.monotonic(), 0)
        self.create_timer(self._param('diagnostics_period'), self._publish_diagnostics,
                          clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f'scenario {self.world.sc.name!r}, camera {self.world.settings.camera_mount}, '
            f'friction {self.world.settings.friction_model}, step {self._h:.5f} s')

    # -- set-up ----------------------------------------------------------------------------
    def _param(self, name):
        return self.get_parameter(name).value

    def _check(self, name, value):
        err = check_parameter(name, value)
        if err or name != 'scenario':
            return err
        try:
            load_scenario(value, self._read_dirs)
        except (OSError, ValueError) as e:
            return f'scenario {value!r}: {e}'
        return None

    def _build_world(self):
        """(Re)build the world from the parameters; keep the old one if that fails."""
        sc = load_scenario(self._param('scenario'), self._read_dirs)
        settings = SimSettings.from_scenario(
            sc, friction_model=self._param('friction_model'),
            camera_mount=self._param('camera_mount') or None, time_step=self._param('time_step'))
        world = SimWorld(sc, settings, seed=self._param('seed'))
        old, self.world = self.world, world
        if old is not None:
            old.close()
            del old
            release_free_memory()     # the old world's heap back to the system
        self._h = settings.time_step
        # each stream at the first step at or after each of its periods, in sim time; /clock
        # also in wall time while paused (held at the paused time)
        self._clock_due, self._state_due, self._camera_due = Periodic(), Periodic(), Periodic()
        self._clock_due_paused = Periodic()

    def _sync(self):
        """Restart the wall-to-sim time bookkeeping (after start, reset, resume)."""
        self._wall0 = time.monotonic()
        self._sim0 = self.world.time

    def destroy_node(self):
        """Free the physics client with the node."""
        if self.world is not None:
            self.world.close()
            self.world = None
        return super().destroy_node()

    # -- inputs ----------------------------------------------------------------------------
    def _on_pusher_command(self, msg):
        frame = msg.header.frame_id
        if frame not in ('', self._param('table_frame')):
            self.get_logger().warning(
                f'pusher/command refused: frame {frame!r}, expected '
                f'{self._param("table_frame")!r}', throttle_duration_sec=1.0)
            return
        try:
            x, y, z, yaw = pose_to_tcp(msg.pose, self._param('tcp_tilt_tolerance'))
            stamp = stamp_to_seconds(msg.header.stamp)
            # a stamped stream is followed at its own velocity from its stamps (sim time)
            self.world.command_tcp(x, y, z, yaw, stamp if stamp > 0 else None)
        except (ConversionError, SetpointRefused) as e:
            self.get_logger().warning(f'pusher/command refused: {e}', throttle_duration_sec=1.0)

    def _on_gripper_command(self, msg):
        try:
            self.world.command_stroke(float(msg.data))
        except SetpointRefused as e:
            self.get_logger().warning(f'gripper/command refused: {e}', throttle_duration_sec=1.0)

    def _on_reset(self, request, response):
        try:
            self._build_world()
        except (OSError, ValueError, KeyError) as e:
            response.success = False
            response.message = json.dumps({'success': False, 'reason': f'reset failed: {e}'})
            self.get_logger().error(response.message)
            return response
        self._sync()
        response.success = True
        response.message = json.dumps({'success': True, 'scenario': self.world.sc.name,
                                       'object_pose': list(self.world.object_pose())})
        return response

    def _on_pause(self, request, response):
        self.paused = True
        response.success = True
        response.message = json.dumps({'success': True, 'time': self.world.time})
        return response

    def _on_tracked_pose(self, msg):
        self._tracked = (stamp_to_seconds(msg.header.stamp), time.monotonic())

    def _on_resume(self, request, response):
        self.paused = False
        self._sync()
        response.success = True
        response.message = json.dumps({'success': True, 'time': self.world.time})
        return response

    # -- stepping --------------------------------------------------------------------------
    def _tick(self):
        w = self.world
        if not self.paused:
            rtf = self._param('real_time_factor')
            if rtf > 0:
                target = self._sim0 + rtf * (time.monotonic() - self._wall0)
                n = int((target - w.time) / self._h)
                if n > self.MAX_STEPS_PER_TICK:   # falling behind: do not spiral
                    n = self.MAX_STEPS_PER_TICK
                    self._sync()
            else:        # as fast as the processes keep up: not ahead of a busy tracker
                stamp, seen = self._tracked
                held = hold_for_tracker(w.time, stamp, None if seen is None else
                                        time.monotonic() - seen,
                                        self._param('fast.max_tracker_lead'))
                n = 0 if held else self.MAX_STEPS_PER_TICK
            for _ in range(max(n, 0)):
                w.step()
                self._publish_due()
        elif self._clock_due_paused.due(time.monotonic(), self._param('clock_rate')):
            self._clock_pub.publish(Clock(clock=seconds_to_stamp(w.time)))   # held

    def _publish_due(self):
        t = self.world.time
        if self._clock_due.due(t, self._param('clock_rate')):
            self._clock_pub.publish(Clock(clock=seconds_to_stamp(t)))
        if self._state_due.due(t, self._param('state_rate')):
            self._publish_state()
        w = self.world
        if w.force_sensor.due(t):
            fx, fy, tz = w.sensed_wrench()
            ft = WrenchStamped()
            ft.header.stamp, ft.header.frame_id = seconds_to_stamp(t), 'tcp'
            ft.wrench.force.x, ft.wrench.force.y, ft.wrench.torque.z = (
                float(fx), float(fy), float(tz))
            self._ft_pub.publish(ft)
        if self._camera_due.due(t, self._param('camera_rate')):
            self._publish_camera()

    def diagnostics(self):
        """Return the :class:`DiagnosticStatus` of the simulation since the last call."""
        now = time.monotonic()
        factor = self._meter.sample(now, self.world.time)
        frame_rate = self._frames_meter.sample(now, self._frames)
        target = self._param('real_time_factor')
        st = DiagnosticStatus(name='pybullet_sim: simulation', hardware_id='pybullet')
        st.level = DiagnosticStatus.OK
        if self.paused:
            st.message = 'paused'
        elif target == 0:
            st.message = f'as fast as possible: {factor:.2f} x real time'
        elif factor is not None and factor < 0.9 * target:
            st.level = DiagnosticStatus.WARN
            st.message = (f'behind real time: {factor:.2f} of the {target:g} asked; wall-time '
                          'topic rates are lower by as much (ros2 topic hz -s: sim time)')
        else:
            st.message = f'{factor:.2f} x real time'
        values = {'real_time_factor': factor, 'real_time_factor_target': target,
                  'sim_time_s': self.world.time, 'paused': self.paused,
                  'camera_rate_hz': self._param('camera_rate'),
                  'camera_frames_per_wall_s': frame_rate}
        st.values = [KeyValue(key=k, value=f'{v:.4g}' if isinstance(v, float) else str(v))
                     for k, v in values.items()]
        return st

    def _publish_diagnostics(self):
        arr = DiagnosticArray(status=[self.diagnostics()])
        arr.header.stamp = seconds_to_stamp(self.world.time)
        self._diag_pub.publish(arr)

    def _publish_state(self):
        w = self.world
        stamp = seconds_to_stamp(w.time)
        frame = self._param('table_frame')
        tcp = matrix_to_pose(w.tcp_matrix())   # measured, top-down TCP frame
        self._tcp_pub.publish(pose_stamped(tcp, frame, stamp))
        self._broadcast(tcp, 'tcp', stamp)
        if self._tf is not None:   # the arm's links, named as in its URDF, for RViz
            for name, pos, q in w.arm_links():
                self._broadcast(pose_from_values([*pos, *q]), name, stamp)
        ox, oy, oyaw = w.object_pose()
        self._object_pub.publish(pose_stamped(pose2d_to_pose(ox, oy, oyaw), frame, stamp))
        js = JointState(name=['finger_1_joint', 'finger_2_joint'])
        js.header.stamp = stamp
        js.position, js.velocity, js.effort = (list(map(float, v))
                                               for v in w.finger_joint_states())
        self._joints_pub.publish(js)
        arm = w.arm_joint_states() or ([], [], [], [])
        every = JointState(name=list(arm[0]) + list(js.name))
        every.header.stamp = stamp
        every.position, every.velocity, every.effort = (
            [float(x) for x in a] + list(b) for a, b in zip(
                arm[1:], (js.position, js.velocity, js.effort)))
        self._arm_joints_pub.publish(every)
        fx, fy, mz = w.contact_wrench()
        wr = WrenchStamped()
        wr.header.stamp, wr.header.frame_id = stamp, frame
        wr.wrench.force.x, wr.wrench.force.y, wr.wrench.torque.z = float(fx), float(fy), float(mz)
        self._wrench_pub.publish(wr)
        self._slip_pub.publish(Float64(data=float(w.slip())))

    def _publish_camera(self):
        w = self.world
        stamp = seconds_to_stamp(w.time)
        cam = self._param('camera_frame')
        rgb, depth, T = w.render()
        self._color_pub.publish(image_to_msg(rgb, 'rgb8', cam, stamp))
        self._frames += 1
        self._depth_pub.publish(image_to_msg(depth, '32FC1', cam, stamp))
        info = camera_info_msg(w.K, w.width, w.height, cam, stamp)
        self._info_pub.publish(info)
        self._depth_info_pub.publish(info)
        table = self._param('table_frame')
        pose = matrix_to_pose(T)
        self._camera_pose_pub.publish(pose_stamped(pose, table, stamp))
        self._broadcast(pose, cam, stamp)

    def _broadcast(self, pose, child, stamp):
        """Send ``table_frame -> child`` on /tf where tf2_ros exists."""
        if self._tf is None:
            return
        tf = TransformStamped()
        tf.header.stamp, tf.header.frame_id = stamp, self._param('table_frame')
        tf.child_frame_id = child
        tf.transform.translation.x = pose.position.x
        tf.transform.translation.y = pose.position.y
        tf.transform.translation.z = pose.position.z
        tf.transform.rotation = pose.orientation
        self._tf.sendTransform(tf)


def main(args=None):
    """Run the node until Ctrl-C or SIGTERM; return the exit code (1: it could not start)."""
    return run(PybulletSim, 'pybullet_sim', args)


if __name__ == '__main__':
    raise SystemExit(main())
