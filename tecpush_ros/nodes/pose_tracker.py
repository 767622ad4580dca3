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
The ``pose_tracker`` node: the object's planar pose from the RGB-D stream (paper IV-A).

Subscribes ``camera/color/image_raw`` (rgb8, bgr8 or mono8), ``camera/depth/image_raw``
(32FC1 metres or 16UC1 millimetres), ``camera/color/camera_info`` (QoS ``camera_qos.*``) and
``camera/pose`` (PoseStamped, the optical frame in the table frame); colour, depth and camera
pose are paired by stamp.  Service ``~/register_reference`` (std_srvs/Trigger) registers the
object's top at ``reference.pose``; ``~/reacquire`` registers it again from the latest frame
where depth finds the footprint near the last tracked pose (for an object lost between
pushes).  Publishes ``object/pose`` (PoseStamped, table frame, the
image's stamp), ``object/pose_in_gripper`` (wrist camera only), ``/diagnostics`` and
``~/debug_image`` (only while someone subscribes).
"""

import collections
import json
import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import Trigger
from tecpush_ros.core.camera import debug_image, plane_to_pixels
from tecpush_ros.core.frames import planar_matrix
from tecpush_ros.core.geometry import se2_apply
from tecpush_ros.core.tracking import (MIN_FEATURE_SPREAD, PlanarTracker, reacquire_reference,
                                       register_reference, ROBUST_METHODS)
from tecpush_ros.ros.conversions import (camera_info_to_K, colour_array, ConversionError,
                                         image_to_msg, matrix_to_pose, pose2d_to_pose,
                                         pose_from_values, pose_stamped, pose_to_matrix,
                                         stamp_to_seconds, to_depth_m, to_gray)
from tecpush_ros.ros.lean import LeanNode
from tecpush_ros.ros.parameters import (B, check_initial, check_number, check_polygon, D, DA,
                                        declare_parameters, INT, refuse_bad, S)
from tecpush_ros.ros.runtime import run


# name: (default, type, description, (low, high) or None)
PARAMETERS = {
    'object.polygon': ([0.08, -0.06, 0.08, 0.06, -0.08, 0.06, -0.08, -0.06], DA,
                       'convex footprint, flattened x0, y0, x1, y1, ... [m], object frame', None),
    'reference.pose': ([0.5, 0.0, 0.0], DA, 'object pose x, y, yaw [m, m, rad] in the table '
                       'frame when ~/register_reference is called', None),
    'ratio': (0.75, D, "Lowe's ratio test threshold", (0.05, 0.99)),
    'ransac_reproj_px': (3.0, D, 'RANSAC inlier threshold [px]', (0.1, 50.0)),
    'min_inliers': (15, INT, 'fewest homography inliers of a tracked frame', (4, 10000)),
    'min_inlier_ratio': (0.25, D, 'lowest inlier ratio of a tracked frame', (0.0, 1.0)),
    'max_rms_px': (2.0, D, 'largest inlier reprojection RMS of a tracked frame [px]',
                   (0.01, 50.0)),
    'n_features': (80, INT, 'SIFT keypoints kept per frame, strongest first (0 = all)',
                   (0, 100000)),
    'scale': (0.0, D, 'image scale SIFT runs at (1 = full resolution; 0 = chosen at '
              'registration from the size of the top in the image)', (0.0, 1.0)),
    'max_rigid_residual': (0.002, D, 'largest RMS residual of the rigid fit on the top plane '
                           '[m]; more is a lost track', (1e-5, 0.1)),
    'max_speed': (0.5, D, 'fastest object motion between tracked frames [m/s]; a farther pose '
                  'is a lost track', (0.0, 100.0)),
    'max_angular_speed': (4.0, D, 'fastest object turn between tracked frames [rad/s]',
                          (0.0, 1000.0)),
    'margin_px': (20, INT, 'margin of the predicted search region [px]', (0, 1000)),
    'predict': (True, B, 'search only where the last pose predicts the object', None),
    'refine': (True, B, 'refine at full resolution (dense alignment of the top, or LK on '
               'corners) and search from the predicted pose by LK', None),
    'dense': (True, B, 'finish each pose by dense photometric alignment of the top (3 DOF)',
              None),
    'predict_first': (True, B, 'try LK from the predicted pose before SIFT (SIFT then runs '
                      'only when that fails its checks)', None),
    'min_agreement': (0.3, D, "lowest share of the top's cells (4 x 4) that must look like the "
                      'reference (correlation 0.8): for a pose without SIFT consensus, and for '
                      'a dense pose to replace the sparse one', (0.0, 1.0)),
    'coast': (0.5, D, 'keep searching where the last motion leads for this long after a '
              'loss [s]', (0.0, 10.0)),
    'full_fallback': (True, B, "search a frame every other search lost once more by the paper's "
                      'SIFT (full resolution, every keypoint, classic RANSAC): dear, only on '
                      'such frames', None),
    'min_feature_spread': (MIN_FEATURE_SPREAD, D, 'registration refuses a top whose SIFT '
                           "keypoints spread over less than this share of the top's RMS "
                           'radius (too little texture to hold its yaw; 0: never)',
                           (0.0, 1.0)),
    'matcher': ('bf', S, 'descriptor matcher: bf or flann', None),
    'robust': ('rho', S, 'robust homography estimator: rho, ransac or usac', None),
    'sync_tolerance': (0.002, D, 'largest stamp difference of paired colour, depth and '
                       'camera pose [s]', (0.0, 1.0)),
    'max_pending': (4, INT, 'frames kept while waiting for their pair; older ones are dropped',
                    (1, 100)),
    'camera_on_wrist': (True, B, 'the camera moves with the gripper: publish '
                        'object/pose_in_gripper', None),
    'camera_in_tcp': ([0.0, 0.0, -0.3, 0.0, 0.0, 0.0, 1.0], DA,
                      'optical frame in the top-down TCP frame (z along the fingers, y from '
                      'finger 1 to 2): x, y, z [m], qx, qy, qz, qw', None),
    'table_frame': ('table', S, 'fixed frame of object/pose', None),
    'tcp_frame': ('tcp', S, 'frame of object/pose_in_gripper', None),
    'diagnostics_period': (1.0, D, 'period of /diagnostics [s], wall clock (it keeps coming '
                           'while the simulation is paused); start-up only', (0.05, 60.0)),
    'camera_qos.reliability': ('reliable', S, 'QoS reliability of the camera subscriptions: '
                               'reliable (pybullet_sim publishes reliable) or best_effort (most '
                               'camera drivers, sensor-data QoS); at start-up', None),
    'camera_qos.depth': (10, INT, 'QoS history depth of the camera subscriptions; at start-up',
                         (1, 100)),
}
RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
               'best_effort': ReliabilityPolicy.BEST_EFFORT}
CHOICES = {'matcher': ('bf', 'flann'), 'camera_qos.reliability': tuple(RELIABILITY),
           'robust': tuple(sorted(ROBUST_METHODS))}
RESET_FRAMES = 3   # consecutive frames from an earlier time that mean the camera's clock reset
TRACKER_KEYS = ('ratio', 'ransac_reproj_px', 'min_inliers', 'min_inlier_ratio', 'max_rms_px',
                'n_features', 'scale', 'margin_px', 'predict', 'refine', 'matcher', 'robust',
                'max_rigid_residual', 'max_speed', 'max_angular_speed', 'dense', 'predict_first',
                'min_agreement', 'coast', 'full_fallback', 'min_feature_spread')


def check_parameter(name, value):
    """Return an error string for a bad parameter value, or ``None`` when acceptable."""
    spec = PARAMETERS.get(name)
    if spec is None:
        return None
    _, ptype, _, rng = spec
    if ptype in (D, INT):
        err = check_number(name, value, rng)
        if err:
            return err
    if ptype == DA:
        arr = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            return f'{name} has non-finite values'
        sizes = {'reference.pose': 3, 'camera_in_tcp': 7}
        if name in sizes and len(arr) != sizes[name]:
            return f'{name} needs {sizes[name]} numbers, got {len(arr)}'
        if name == 'object.polygon':
            return check_polygon(name, arr)
        if name == 'camera_in_tcp' and np.linalg.norm(arr[3:]) < 1e-9:
            return 'camera_in_tcp quaternion is zero'
    if name == 'matcher' and value not in CHOICES['matcher']:
        return f"matcher must be 'bf' or 'flann', got {value!r}"
    if name == 'camera_qos.reliability' and value not in RELIABILITY:
        return f'camera_qos.reliability must be one of {sorted(RELIABILITY)}, got {value!r}'
    if name == 'robust' and value not in ROBUST_METHODS:
        return f'robust must be one of {sorted(ROBUST_METHODS)}, got {value!r}'
    return None


class PoseTracker(LeanNode):
    """Tracks the object's top texture and publishes its planar pose."""

    def __init__(self, **kwargs):
        """Declare parameters, topics, the service and the diagnostics timer."""
        super().__init__('pose_tracker', **kwargs)
        declare_parameters(self, PARAMETERS, CHOICES)
        check_initial(self, PARAMETERS, check_parameter)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.tracker = None
        self.plane_z = None
        self._depth = collections.OrderedDict()
        self._poses = collections.OrderedDict()
        self._colour = collections.OrderedDict()
        self._K = None
        self._info_size = None
        self._latest = None
        self._last_stamp = -math.inf
        self.counts = collections.Counter()
        self._window = collections.deque(maxlen=50)
        self._last_result = None
        self._last_good = None
        self._state = 'no reference registered'
        sensor = QoSProfile(depth=self._param('camera_qos.depth'),
                            reliability=RELIABILITY[self._param('camera_qos.reliability')])
        self._earlier = 0   # consecutive colour frames stamped over a second before the last
        self.create_subscription(CameraInfo, 'camera/color/camera_info', self._on_info, sensor)
        self.synchronizer = None
        try:   # message_filters where it exists (every ROS 2 install); our pairing elsewhere
            import message_filters
        except ImportError:
            message_filters = None
        if message_filters is not None:
            class Checked(message_filters.SimpleFilter):
                """Pass on only what ``check`` accepts: bad frames take no queue place."""

                def __init__(self, upstream, check):
                    super().__init__()
                    self.check = check
                    upstream.registerCallback(self.add)

                def add(self, msg):
                    if self.check(msg) is not None:
                        self.signalMessage(msg)
            subs = [Checked(message_filters.Subscriber(self, Image, 'camera/color/image_raw',
                                                       qos_profile=sensor),
                            lambda m: True if self._valid_colour(m) else None),
                    Checked(message_filters.Subscriber(self, Image, 'camera/depth/image_raw',
                                                       qos_profile=sensor),
                            lambda m: self._checked_depth(m, stale=False)),
                    Checked(message_filters.Subscriber(self, PoseStamped, 'camera/pose',
                                                       qos_profile=sensor),
                            self._checked_camera_pose)]
            self.synchronizer = message_filters.ApproximateTimeSynchronizer(
                subs, self._param('max_pending'), max(self._param('sync_tolerance'), 1e-6))
            self.synchronizer.registerCallback(self._on_synchronized)
        else:
            self.create_subscription(Image, 'camera/color/image_raw', self._on_colour, sensor)
            self.create_subscription(Image, 'camera/depth/image_raw', self._on_depth, sensor)
            self.create_subscription(PoseStamped, 'camera/pose', self._on_camera_pose, sensor)
        self._pose_pub = self.create_publisher(PoseStamped, 'object/pose', 10)
        self._grip_pub = self.create_publisher(PoseStamped, 'object/pose_in_gripper', 10)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._debug_pub = self.create_publisher(Image, '~/debug_image', 2)
        self.create_service(Trigger, '~/register_reference', self._on_register)
        self.create_service(Trigger, '~/reacquire', self._on_reacquire)
        self.create_timer(self._param('diagnostics_period'), self._publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            'configuration: ' + ', '.join(f'{k}={self._param(k)}' for k in PARAMETERS)
            + f'; pairing by {"message_filters" if self.synchronizer else "own buffers"}')

    def _param(self, name):
        return self.get_parameter(name).value

    def _on_set_parameters(self, params):
        result = refuse_bad(check_parameter)(params)
        if result.successful and self.tracker is not None and any(
                p.name in TRACKER_KEYS for p in params):
            self.get_logger().info('tracker parameters take effect at the next '
                                   '~/register_reference')
        return result

    def _make_tracker(self):
        kw = {k: self._param(k) for k in TRACKER_KEYS}
        return PlanarTracker(**kw)

    # -- inputs ----------------------------------------------------------------------------
    @staticmethod
    def _key(stamp):
        return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)

    def _keep(self, store, key, value, limit):
        store[key] = value
        while len(store) > limit:
            store.popitem(last=False)
            if store is self._colour:
                self.counts['dropped'] += 1

    def _on_info(self, msg):
        try:
            self._K = camera_info_to_K(msg)
            self._info_size = (int(msg.height), int(msg.width))
        except (ConversionError, ValueError) as e:
            self.counts['bad_camera_info'] += 1
            self.get_logger().warning(f'camera_info ignored: {e}', throttle_duration_sec=2.0)

    def _checked_camera_pose(self, msg):
        """Return the camera pose matrix of ``msg``, or None (logged) when it is malformed."""
        try:
            return pose_to_matrix(msg.pose)
        except ConversionError as e:
            self.get_logger().warning(f'camera/pose ignored: {e}', throttle_duration_sec=2.0)
            return None

    def _on_camera_pose(self, msg):
        T = self._checked_camera_pose(msg)
        if T is None:
            return
        self._keep(self._poses, self._key(msg.header.stamp), T, 200)
        self._try_process()

    def _checked_depth(self, msg, stale=True):
        """
        Return the depth [m] of ``msg``, or None (counted, logged) when it cannot be used.

        Checked before it takes a place in a buffer: a stream of bad or stray frames must not
        push out the good ones.  With ``stale``, a frame over a second older than the last one
        processed is dropped too unless the node's clock went back (the own pairing; with
        message_filters the reset is told after the pairing, which needs those frames).
        """
        try:
            depth = to_depth_m(msg)
        except ConversionError as e:
            self.counts['bad_depth'] += 1
            self.get_logger().warning(f'depth image ignored: {e}', throttle_duration_sec=2.0)
            return None
        if self._info_size and depth.shape != self._info_size:
            self.counts['size_mismatch'] += 1
            self.get_logger().warning(f'depth image {depth.shape} is not the camera_info size '
                                      f'{self._info_size}: ignored', throttle_duration_sec=2.0)
            return None
        old = self._last_stamp - 1_000_000_000
        if stale and self._key(msg.header.stamp) < old and \
                self.get_clock().now().nanoseconds >= old:
            return None      # over a second older than the last frame, and no clock reset
            #                  (its colour frame, if any, is counted out of order)
        return depth

    def _on_depth(self, msg):
        depth = self._checked_depth(msg)
        if depth is None:
            return
        self._keep(self._depth, self._key(msg.header.stamp), depth,
                   self._param('max_pending') + 2)
        self._try_process()

    def _in_order(self, key):
        """
        Refuse a frame older than the last one processed.

        A jump back of over a second is a clock reset (sim/reset, a replayed bag): start over,
        searching the full frame.
        """
        if key > self._last_stamp:
            self._earlier = 0
            return True
        # A reset is a jump back consistent across clocks: the node's own clock (sim time from
        # /clock) went back too, or several frames in a row come from the earlier time.  One
        # stray frame (stamp 0, say) is dropped and leaves the buffers alone.
        back = key < self._last_stamp - 1_000_000_000
        self._earlier = self._earlier + 1 if back else 0
        clock_back = self.get_clock().now().nanoseconds < self._last_stamp - 1_000_000_000
        if back and (clock_back or self._earlier >= RESET_FRAMES):
            self._earlier = 0
            self.get_logger().info('time jumped back (clock reset): frame buffers cleared')
            self._colour.clear()
            self._depth.clear()
            self._poses.clear()
            self._last_stamp = -math.inf
            if self.tracker is not None:
                self.tracker.last_pose = self.tracker._prev_pose = None
            return True
        self.counts['out_of_order'] += 1
        self.get_logger().warning('colour frame older than the last one processed: dropped',
                                  throttle_duration_sec=2.0)
        return False

    def _valid_colour(self, msg):
        """Tell whether ``msg`` is a colour image of the camera's size (counted if not)."""
        try:
            shape = colour_array(msg).shape[:2]   # checked, not converted: that is later
        except ConversionError as e:
            self.counts['bad_colour'] += 1
            self.get_logger().warning(f'colour image ignored: {e}', throttle_duration_sec=2.0)
            return False
        if self._info_size and shape != self._info_size:
            self.counts['size_mismatch'] += 1
            self.get_logger().warning(f'colour image {shape} is not the camera_info size '
                                      f'{self._info_size}: ignored', throttle_duration_sec=2.0)
            return False
        return True

    def _on_colour(self, msg):
        # a bad frame neither takes a buffer place nor counts towards a clock reset
        if not self._valid_colour(msg):
            return
        key = self._key(msg.header.stamp)
        if not self._in_order(key):
            return
        self._keep(self._colour, key, msg, self._param('max_pending'))
        self._try_process()

    def _on_synchronized(self, colour, depth_msg, pose_msg):
        """Colour, depth and camera pose paired by message_filters."""
        if not self._valid_colour(colour):
            return
        key = self._key(colour.header.stamp)
        if not self._in_order(key):
            return
        try:
            depth = to_depth_m(depth_msg)
            T = pose_to_matrix(pose_msg.pose)
        except ConversionError as e:
            self.counts['bad_depth'] += 1
            self.get_logger().warning(f'frame ignored: {e}', throttle_duration_sec=2.0)
            return
        self._last_stamp = key
        self._process(colour, depth, T)

    def _match(self, store, key):
        tol = int(self._param('sync_tolerance') * 1e9)
        best = min(store, key=lambda k: abs(k - key), default=None)
        if best is None or abs(best - key) > tol:
            return None
        return store[best]

    def _try_process(self):
        """Process the newest colour frame whose depth and camera pose have arrived."""
        for key in reversed(list(self._colour)):
            depth = self._match(self._depth, key)
            T = self._match(self._poses, key)
            if depth is None or T is None:
                continue
            msg = self._colour[key]
            older = [k for k in self._colour if k <= key]
            for k in older:
                del self._colour[k]
            self.counts['dropped'] += len(older) - 1
            self._last_stamp = key
            self._process(msg, depth, T)
            return

    # -- tracking --------------------------------------------------------------------------
    def _polygon(self):
        return np.asarray(self._param('object.polygon'), dtype=float).reshape(-1, 2)

    def _process(self, msg, depth, T):
        t0 = time.perf_counter()
        self.counts['frames'] += 1
        if self._K is None:
            self.counts['no_camera_info'] += 1
            self.get_logger().warning('no camera_info yet: frame skipped',
                                      throttle_duration_sec=2.0)
            return
        try:
            gray = to_gray(msg)
        except ConversionError as e:
            self.counts['bad_colour'] += 1
            self.get_logger().warning(f'colour image ignored: {e}', throttle_duration_sec=2.0)
            return
        if gray.shape != depth.shape or (self._info_size and gray.shape != self._info_size):
            self.counts['size_mismatch'] += 1
            self.get_logger().warning(
                f'image {gray.shape}, depth {depth.shape} and camera_info {self._info_size} '
                'sizes differ: frame skipped', throttle_duration_sec=2.0)
            return
        self._latest = (gray, depth, self._K, T, msg)
        if self.tracker is None or self.tracker.ref is None:
            self._state = 'no reference registered: call ~/register_reference'
            return
        # The top's height is the registered one, checked in depth where the object is now
        # (inside the tracker): a height measured at the last pose goes stale after a jump.
        res = self.tracker.track(gray, self._K, T, depth=depth,
                                 stamp=stamp_to_seconds(msg.header.stamp))
        if res.ok and res.reason.startswith('no valid depth'):
            self.counts['no_depth'] += 1
            self.get_logger().warning(f'{res.reason}: the registered top height '
                                      f'{self.tracker.plane_z:.4f} m is used',
                                      throttle_duration_sec=1.0)
        if res.ok and np.isfinite(res.plane_z):
            self.plane_z = res.plane_z
        latency = 1000.0 * (time.perf_counter() - t0)
        self._window.append((stamp_to_seconds(msg.header.stamp), latency, res.ok))
        self._last_result = res
        if not res.ok:
            self.counts['lost'] += 1
            self._state = f'lost: {res.reason}'
            self.get_logger().warning(f'track lost: {res.reason}', throttle_duration_sec=1.0)
        else:
            self.counts['tracked'] += 1
            self._state = 'tracking'
            self._last_good = res.pose
            self._publish_pose(res.pose, msg.header.stamp, T)
        if self._debug_pub.get_subscription_count() > 0:
            self._publish_debug(msg, gray, res, T)

    def _publish_pose(self, pose, stamp, T):
        x, y, yaw = pose
        # The object frame is at table level, as in the scenario and sim/object_pose.
        self._pose_pub.publish(pose_stamped(pose2d_to_pose(x, y, yaw),
                                            self._param('table_frame'), stamp))
        if self._param('camera_on_wrist'):
            # The object frame (z up, at table level) in the top-down TCP frame: a full 3-D
            # pose, since the TCP's z axis points into the table.
            T_tcp_cam = pose_to_matrix(pose_from_values(self._param('camera_in_tcp')))
            T_table_tcp = T @ np.linalg.inv(T_tcp_cam)
            T_tcp_obj = np.linalg.solve(T_table_tcp, planar_matrix(pose))
            self._grip_pub.publish(pose_stamped(matrix_to_pose(T_tcp_obj),
                                                self._param('tcp_frame'), stamp))

    def _publish_debug(self, msg, gray, res, T):
        outline = None if not res.ok else plane_to_pixels(
            se2_apply(res.pose, self._polygon()), self._K, T, self.plane_z)
        img = debug_image(gray, res.roi, outline, res.matches, self._state)
        self._debug_pub.publish(image_to_msg(img, 'rgb8', msg.header.frame_id,
                                             msg.header.stamp))

    # -- service and diagnostics ------------------------------------------------------------
    def _answer(self, response, ok, **body):
        """Fill a Trigger ``response`` with one line of JSON, logged."""
        response.success = ok
        response.message = json.dumps({'success': ok, **body})
        if ok:
            self.get_logger().info(response.message)
        else:
            self.get_logger().error(response.message)
        return response

    def _on_register(self, request, response):
        def answer(ok, **body):
            return self._answer(response, ok, **body)

        if self._latest is None:
            return answer(False, reason='no complete frame yet: need camera/color/image_raw, '
                          'camera/depth/image_raw, camera/color/camera_info and camera/pose '
                          'with matching stamps')
        gray, depth, K, T, msg = self._latest
        pose = tuple(float(v) for v in self._param('reference.pose'))
        poly = self._polygon()
        try:
            tracker = self._make_tracker()
            z = register_reference(tracker, gray, depth, K, T, poly, pose,
                                   stamp=stamp_to_seconds(msg.header.stamp))
        except ValueError as e:
            return answer(False, reason=f'nothing trackable at reference.pose {list(pose)}: {e}')
        self.tracker, self.plane_z, self._last_good = tracker, z, pose
        self._state = 'reference registered'
        reg = tracker.registration
        if not reg.get('refine', True) and self._param('refine'):
            self.get_logger().warning(f'refinement unavailable: {reg["refine_reason"]}')
        return answer(True, **reg, plane_z=z, pose=list(pose),
                      stamp=stamp_to_seconds(msg.header.stamp))

    def _on_reacquire(self, request, response):
        """Register again from the latest frame where depth finds the footprint."""
        def answer(ok, **body):
            return self._answer(response, ok, **body)

        if self.tracker is None or self.tracker.ref is None or self._last_good is None:
            return answer(False, reason='no reference registered: call ~/register_reference')
        if self._latest is None:
            return answer(False, reason='no complete frame yet')
        gray, depth, K, T, msg = self._latest
        stamp = stamp_to_seconds(msg.header.stamp)
        try:
            tracker = self._make_tracker()
            pose, info = reacquire_reference(tracker, gray, depth, K, T, self._polygon(),
                                             self._last_good, self.tracker.plane_z,
                                             stamp=stamp)
        except ValueError as e:
            return answer(False, reason=f'not reacquired near {list(self._last_good)}: {e}')
        self.tracker, self._last_good = tracker, tuple(float(v) for v in pose)
        self._state = 'reference registered'
        self.counts['reacquired'] += 1
        return answer(True, **info, stamp=stamp)

    def _publish_diagnostics(self):
        st = DiagnosticStatus(name='pose_tracker: tracking', hardware_id='camera')
        tracking = self._state == 'tracking' or self._state == 'reference registered'
        st.level = DiagnosticStatus.OK if tracking else DiagnosticStatus.WARN
        st.message = self._state
        win = list(self._window)
        rate = 0.0
        if len(win) > 1 and win[-1][0] > win[0][0]:
            rate = sum(ok for _, _, ok in win[1:]) / (win[-1][0] - win[0][0])
        res = self._last_result
        values = {'rate_hz': rate,
                  'latency_ms': float(np.median([w[1] for w in win])) if win else float('nan'),
                  'inliers': res.inliers if res else 0,
                  'inlier_ratio': res.inlier_ratio if res else 0.0,
                  'rms_px': res.rms_px if res else float('nan'),
                  'method': res.method if res else '',
                  'agreement': res.agreement if res else float('nan'),
                  'plane_z': self.plane_z if self.plane_z is not None else float('nan')}
        for key in ('frames', 'tracked', 'lost', 'dropped', 'out_of_order'):
            values[key] = self.counts[key]
        values.update(self.counts)
        st.values = [KeyValue(key=k, value=f'{v:.4g}' if isinstance(v, float) else str(v))
                     for k, v in values.items()]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)


def main(args=None):
    """Run the node until Ctrl-C or SIGTERM; return the exit code (1: it could not start)."""
    return run(PoseTracker, 'pose_tracker', args)


if __name__ == '__main__':
    raise SystemExit(main())
