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
The ``tec_selector`` node: ranks two-edge-contact configurations for a goal rotation.

Subscribes ``friction/support_points`` (PointCloud2 x, y, z, weight; object frame;
transient-local), ``friction/support_samples`` (the estimate's bootstrap: x, y, z, weight,
sample; stamped as the supports they belong to), ``goal_pose`` (PoseStamped) and
``object/pose`` (PoseStamped, to express a table-frame goal in the object frame).  Service
``~/select`` (std_srvs/Trigger) runs the selection and answers one line of JSON;
``~/select_next`` (Trigger) publishes the next-ranked configuration of that selection unlike
every one published since (no contact within ``next.min_separation`` of one of theirs), for
a caller whose pusher refused the last (its path leaves the workspace, say).  With samples
that belong to the supports in use, every candidate is evaluated under each (the uncertainty
set, each distribution also at ``mu_p`` times each of ``robust.mu_p_factors``) and the
answer has the chosen one's ``success_probability`` and ``worst_margin``;
``selection`` ``robust`` ranks by that worst margin (without samples, over the point estimate
at each pusher friction), ``point`` by the point estimate's.
Publishes ``tec/selected`` (PoseArray, transient-local), ``tec/stroke`` (Float64,
transient-local) and ``tec/candidates`` (MarkerArray).
"""

import hashlib
import json
import math
import threading

from geometry_msgs.msg import PoseArray, PoseStamped
import numpy as np
from rcl_interfaces.msg import ParameterType
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
from tecpush_ros.core.geometry import se2_compose, se2_inverse
from tecpush_ros.core.mechanics import twist_about
from tecpush_ros.core.motions import (evaluate_selection, polygon_from, selection_answer,
                                      selection_inputs, supports_from)
from tecpush_ros.core.scenario import displacement_twist
from tecpush_ros.core.tec import (DEFER_MIN_MARGIN, GRIP_FORCE_RATIO, next_ranked,
                                  selection_summary, SELECTIONS)
from tecpush_ros.ros.callbacks import on_clock_back, on_goal_parameters
from tecpush_ros.ros.conversions import (candidates_to_markers, cloud_to_samples,
                                         cloud_to_supports, ConversionError, pose_to_pose2d,
                                         tec_to_pose_array)
from tecpush_ros.ros.lean import LeanNode
from tecpush_ros.ros.parameters import (check_table_value, checked_parameter, D, DA, LATCHED,
                                        OUTPUT_DIRECTORY, output_path, setup_parameters)
from tecpush_ros.ros.runtime import run
from visualization_msgs.msg import MarkerArray


# name: (default, type, description, (low, high) or None)
PARAMETERS = {
    'object.polygon': ([0.08, -0.06, 0.08, 0.06, -0.08, 0.06, -0.08, -0.06], DA,
                       'convex footprint, flattened x0, y0, x1, y1, ... [m], object frame', None),
    'supports.points': ([0.07, 0.05, -0.07, 0.05, -0.07, -0.05, 0.07, -0.05], DA,
                        'support points, flattened x, y pairs [m], object frame; replaced by '
                        'friction/support_points when it arrives', None),
    'supports.weights': ([0.478, 0.478, 0.478, 0.478], DA,
                         'friction magnitude mu_g N_i of each support [N]', None),
    'mu_p': (0.38, D, 'pusher-object friction coefficient; 0 uses Assertion 1', (0.0, 2.0)),
    'workspace.x': ([0.20, 0.85], DA, "the pusher's TCP and finger range along table x [m]: "
                    'a configuration whose fingers leave it during the turn ranks after those '
                    f'that keep inside with a margin of {DEFER_MIN_MARGIN:g}', None),
    'workspace.y': ([-0.40, 0.40], DA, 'the same along table y [m]', None),
    'gripper.max_stroke': (0.14, D, 'largest finger-centre distance [m]', (1e-3, 1.0)),
    'gripper.min_stroke': (0.0, D, 'smallest finger-centre distance [m]', (0.0, 1.0)),
    'gripper.finger_radius': (0.01, D, 'finger cylinder radius [m]', (0.0, 0.1)),
    'sampling.resolution': (0.005, D, 'contact sampling step along each edge [m]',
                            (1e-4, 0.1)),
    'sampling.edge_margin': (0.005, D, 'contacts kept this far from vertices [m]', (0.0, 0.1)),
    'concurrency_tolerance': (0.002, D, 'Assertion 1 tolerance on the distance of '
                              'l_n1 ∩ l_n2 from l_g [m] (mu_p = 0)', (0.0, 0.05)),
    'require_normal_span': (True, ParameterType.PARAMETER_BOOL,
                            'reject edge pairs whose normals cannot span the force', None),
    'verdict.min_margin': (0.0, D, 'an achievable pair also has this sticking margin '
                           '(doc/sweeps.md)', (0.0, 1.0)),
    'verdict.mu_p_factor': (1.0, D, 'the sticking test runs with mu_p times this safety '
                            'factor', (0.01, 1.0)),
    'verdict.max_concurrency_ratio': (0.0, D, 'l_n1 ∩ l_n2 at most this times the '
                                      "object's circumradius from l_g (0: no bound)",
                                      (0.0, 10.0)),
    'verdict.max_force_ratio': (GRIP_FORCE_RATIO, D, 'the least sticking contact force over '
                                'the required wrench at most this, or the object turns in '
                                "the grip (0: no bound, the paper's test)", (0.0, 1000.0)),
    'goal.rotation_centre': ([0.0, -0.25], DA, 'rotation centre [m], object frame', None),
    'goal.angle': (math.radians(60.0), D, 'signed rotation angle [rad], non-zero',
                   (-2 * math.pi, 2 * math.pi)),
    'selection': ('point', ParameterType.PARAMETER_STRING,
                  "point: best margin under the point estimate (the paper's); robust: best "
                  'worst margin over it and friction/support_samples (where they belong to '
                  'it), each also at mu_p times robust.mu_p_factors', None),
    'robust.mu_p_factors': ([0.5], DA, 'the uncertainty set also has each distribution at '
                            'mu_p times each of these, in (0, 1] (the pusher friction known '
                            'only so well)', None),
    'next.min_separation': (0.02, D, '~/select_next skips configurations with a contact this '
                            'close to one of a configuration published since ~/select [m]',
                            (0.0, 1.0)),
    'frame_id': ('object', ParameterType.PARAMETER_STRING, 'object frame name', None),
    'png_path': ('', ParameterType.PARAMETER_STRING,
                 'write a Fig. 6-style PNG here after each selection ("" = never; inside '
                 'output_directory)', None),
    **OUTPUT_DIRECTORY,
}


CHOICES = {'selection': tuple(SELECTIONS)}
AHEAD_WAIT_S = 30.0   # [s] the longest ~/select waits for the evaluation started ahead


def check_parameter(name, value):
    """Return an error string for a bad parameter value, or ``None`` when it is acceptable."""
    spec = PARAMETERS.get(name)
    if spec is None:
        return None
    if name == 'selection' and value not in SELECTIONS:
        return f'selection must be one of {", ".join(SELECTIONS)}, got {value!r}'
    if name == 'robust.mu_p_factors' and not all(math.isfinite(f) and 0.0 < f <= 1.0
                                                 for f in value):
        return f'robust.mu_p_factors must each be in (0, 1], got {list(value)}'
    if name == 'verdict.max_force_ratio' and 0.0 < value < 1.0:   # the least ratio is 1
        return f'verdict.max_force_ratio must be 0 (no bound) or at least 1, got {value}'
    return check_table_value(name, value, spec, pairs=('supports.points',),
                             ranges=('workspace.x', 'workspace.y'),
                             points=('goal.rotation_centre',),
                             nonnegative=('supports.weights',), nonzero=('goal.angle',))


class TecSelector(LeanNode):
    """Ranks TEC configurations and publishes the best one."""

    def __init__(self, **kwargs):
        """Declare parameters, topics and the ``~/select`` service (kwargs go to Node)."""
        super().__init__('tec_selector', **kwargs)
        setup_parameters(self, PARAMETERS, check_parameter, outputs=('png_path',),
                         choices=CHOICES)
        latched = LATCHED
        self._selected_pub = self.create_publisher(PoseArray, 'tec/selected', latched)
        self._stroke_pub = self.create_publisher(Float64, 'tec/stroke', latched)
        self._markers_pub = self.create_publisher(MarkerArray, 'tec/candidates', latched)
        self.create_subscription(PointCloud2, 'friction/support_points', self._on_supports,
                                 latched)
        self.create_subscription(PointCloud2, 'friction/support_samples', self._on_samples,
                                 latched)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, 10)
        self.create_subscription(PoseStamped, 'object/pose', self._on_object_pose, 10)
        self.create_service(Trigger, '~/select', self._on_select)
        self.create_service(Trigger, '~/select_next', self._on_select_next)
        self._last = None            # the last selection: its candidates and what was tried
        self._supports = None        # (points, weights) from friction/support_points
        self._supports_header = None
        self._samples = None         # (header, [(points, weights) ...]) of the bootstrap
        self._goal = None            # PoseStamped from goal_pose
        on_goal_parameters(self, self._forget_goal_pose)
        self._object_pose = None     # PoseStamped from object/pose
        on_clock_back(self, lambda: setattr(self, '_object_pose', None))
        self._ahead_lock = threading.Lock()
        self._ahead_run = None       # the evaluation started when an estimate arrived
        self.get_logger().info('tec_selector ready: call ~/select (~/select_next)')

    # ---------------------------------------------------------------- callbacks
    def _on_supports(self, msg):
        try:
            self._supports = cloud_to_supports(msg)
        except ConversionError as e:
            self.get_logger().error(f'ignored friction/support_points: {e}',
                                    throttle_duration_sec=1.0)
            return
        self._supports_header = msg.header
        self.get_logger().info(f'support estimate received: {len(self._supports[1])} points')
        self._ahead()

    def _on_samples(self, msg):
        try:
            self._samples = (msg.header, cloud_to_samples(msg))
        except ConversionError as e:
            self.get_logger().error(f'ignored friction/support_samples: {e}',
                                    throttle_duration_sec=1.0)
            return
        self.get_logger().info(f'support samples received: {len(self._samples[1])}')
        self._ahead()

    def _matching_samples(self):
        """Return ``(samples, None)`` for the supports in use, or ``(None, why not)``."""
        if self._supports is None:
            return None, 'the supports come from the parameters'
        if self._samples is None:
            return None, 'no friction/support_samples arrived'
        header, samples = self._samples
        if (header.stamp.sec, header.stamp.nanosec, header.frame_id) != (
                self._supports_header.stamp.sec, self._supports_header.stamp.nanosec,
                self._supports_header.frame_id):
            return None, ('friction/support_samples are not stamped as the '
                          'friction/support_points in use')
        return samples, None

    def _valid_pose(self, msg, topic):
        try:
            pose_to_pose2d(msg.pose)
        except ConversionError as e:
            self.get_logger().error(f'ignored {topic}: {e}', throttle_duration_sec=1.0)
            return False
        return True

    def _forget_goal_pose(self):
        if self._goal is not None:
            self.get_logger().info('goal.* set: the last goal_pose no longer applies')
        self._goal = None

    def _on_goal(self, msg):
        if self._valid_pose(msg, 'goal_pose'):
            self._goal = msg

    def _on_object_pose(self, msg):
        if self._valid_pose(msg, 'object/pose'):
            self._object_pose = msg

    def _on_select(self, request, response):
        try:
            summary = self.select()
        except (ValueError, ConversionError) as e:
            summary = {'success': False, 'reason': str(e)}
            self.get_logger().error(f'selection failed: {e}')
        response.success = bool(summary['success'])
        response.message = json.dumps(summary, separators=(',', ':'))
        return response

    def _on_select_next(self, request, response):
        try:
            summary = self.select_next()
        except (ValueError, ConversionError) as e:
            summary = {'success': False, 'reason': str(e)}
        if not summary['success']:
            self.get_logger().error(f'select_next: {summary["reason"]}')
        response.success = bool(summary['success'])
        response.message = json.dumps(summary, separators=(',', ':'))
        return response

    # ---------------------------------------------------------------- work
    def _param(self, name):
        return checked_parameter(self, name, check_parameter)

    def _goal_motion(self):
        """Return ``(twist, angle, source)`` of the current goal, object frame."""
        frame = self._param('frame_id')
        if self._goal is None:
            centre = np.asarray(self._param('goal.rotation_centre'), dtype=float)
            angle = float(self._param('goal.angle'))
            return twist_about(centre, math.copysign(1.0, angle)), angle, 'parameters'
        goal = pose_to_pose2d(self._goal.pose)
        if self._goal.header.frame_id in ('', frame):
            disp = goal
        elif self._object_pose is None:
            raise ValueError(f'goal_pose is in frame {self._goal.header.frame_id!r} but no '
                             'object/pose has been received to express it in the object frame')
        elif self._object_pose.header.frame_id != self._goal.header.frame_id:
            raise ValueError('goal_pose and object/pose are in different frames '
                             f'({self._goal.header.frame_id!r}, '
                             f'{self._object_pose.header.frame_id!r})')
        else:
            disp = se2_compose(se2_inverse(pose_to_pose2d(self._object_pose.pose)), goal)
        if abs(disp[2]) < 1e-6 and math.hypot(disp[0], disp[1]) < 1e-6:
            raise ValueError('goal_pose equals the current pose: nothing to do')
        return displacement_twist(disp), float(disp[2]), 'goal_pose'

    def _evaluation(self):
        """
        Return the selection's inputs now: ``(key, evaluate, scene)``.

        ``evaluate()`` ranks the candidates (:func:`~tecpush_ros.core.tec.evaluate_candidates`,
        or :func:`~tecpush_ros.core.tec.evaluate_robust` over the uncertainty set) from
        values taken now, so that it can run on another thread; ``key`` is the same for the
        same inputs; ``scene`` has what the summary needs.
        """
        polygon = polygon_from(self._param)
        points, weights = supports_from(self._param, self._supports)
        twist, angle, goal_source = self._goal_motion()
        samples, why_not = self._matching_samples()
        inputs = selection_inputs(self._param)

        def evaluate():
            return evaluate_selection(polygon, points, weights, twist, samples=samples,
                                      **inputs)
        arrays = [polygon.vertices, points, weights, twist]
        arrays += [a for pw in samples or [] for a in pw]
        key = hashlib.sha1(repr((sorted((k, repr(v)) for k, v in inputs.items()),
                                 samples is None)).encode() + b''.join(
            np.ascontiguousarray(a, float).tobytes() for a in arrays)).hexdigest()
        scene = {'polygon': polygon, 'points': points, 'weights': weights,
                 'gripper': inputs['gripper'],
                 'angle': angle, 'goal': goal_source, 'why_not': why_not,
                 'supports': ('parameters' if self._supports is None
                              else 'friction/support_points')}
        return key, evaluate, scene

    def _ahead(self):
        """
        Start ranking the candidates as soon as an estimate arrives, before ``~/select``.

        The evaluation (0.3-1 s for the robust one) runs on a thread of its own while the
        estimator finishes and the caller sets the goal; ``~/select`` takes its result when
        its inputs are still the same (the answer's ``evaluated_ahead``), else evaluates.
        """
        try:
            key, evaluate, _ = self._evaluation()
        except (ValueError, ConversionError):
            return                           # ~/select will say why
        with self._ahead_lock:
            if self._ahead_run is not None and self._ahead_run['key'] == key:
                return
            run = {'key': key, 'done': threading.Event(), 'cands': None}
            self._ahead_run = run

        def work():
            try:
                run['cands'] = evaluate()
            except (ValueError, ConversionError) as e:
                run['error'] = str(e)
            finally:
                run['done'].set()
        threading.Thread(target=work, name='selection_ahead', daemon=True).start()

    def select(self):
        """Run the selection, publish the result and return the JSON summary dict."""
        self._last = None        # a failed selection leaves nothing to go on from
        key, evaluate, scene = self._evaluation()
        with self._ahead_lock:
            run, self._ahead_run = self._ahead_run, None     # used once, or dropped
        cands = None
        if run is not None and run['key'] == key and run['done'].wait(AHEAD_WAIT_S):
            cands = run['cands']
        ahead = cands is not None
        if cands is None:
            cands = evaluate()
        polygon, points, weights = scene['polygon'], scene['points'], scene['weights']
        gripper, angle = scene['gripper'], scene['angle']
        pose = (None if self._object_pose is None
                else pose_to_pose2d(self._object_pose.pose))
        summary = selection_answer(self._param, cands, pose, angle)
        summary['supports'] = scene['supports']
        summary['goal'] = scene['goal']
        summary['evaluated_ahead'] = ahead
        if scene['why_not'] is not None:
            summary['uncertainty'] = scene['why_not']
        frame = self._param('frame_id')
        stamp = self.get_clock().now().to_msg()
        best = summary.get('index')
        if best is not None:
            self._publish(cands, best, stamp)
            extra = {k: summary[k] for k in ('supports', 'goal', 'uncertainty') if k in summary}
            self._last = {'cands': cands, 'gripper': gripper, 'angle': angle,
                          'scene': (polygon, points, weights), 'extra': extra, 'tried': [best]}
        self._markers_pub.publish(candidates_to_markers(
            cands, polygon, points, weights, angle, frame, stamp, selected=best))
        png = self._param('png_path')
        if png:
            from tecpush_ros.core.plotting import plot_candidates
            try:
                png = str(output_path(self, png, make_parent=True))
                plot_candidates(png, cands, polygon, points, weights, angle, best,
                                title=f'mu_p = {cands.mu_p:.2f}')
                summary['png'] = png
            except (ValueError, OSError) as e:
                summary['png_error'] = str(e)
                self.get_logger().error(f'no PNG written: {e}')
        self.get_logger().info(
            f'{summary["achievable"]}/{summary["candidates"]} achievable'
            + (f', best margin {summary["margin"]:.4f}' if best is not None else ''))
        return summary

    def _publish(self, cands, i, stamp):
        frame = self._param('frame_id')
        self._selected_pub.publish(tec_to_pose_array(cands.config(i), frame, stamp))
        self._stroke_pub.publish(Float64(data=float(cands.stroke[i])))

    def select_next(self):
        """
        Publish the next-ranked configuration of the last selection; its JSON summary dict.

        Skips the ones published since ``~/select`` and those with a contact within
        ``next.min_separation`` of one of theirs (:func:`~tecpush_ros.core.tec.next_ranked`).
        The answer is ``~/select``'s for that configuration (its ``rank``) with ``tried``, the
        number published for this selection.
        """
        last = self._last
        if last is None:
            return {'success': False, 'reason': 'no selection to go on from: call ~/select '
                    'first (or it found no achievable configuration)'}
        cands, tried = last['cands'], last['tried']
        i = next_ranked(cands, tried, self._param('next.min_separation'))
        if i is None:
            return {'success': False, 'tried': len(tried), 'achievable': int(
                len(cands.ranked())), 'reason': f'no achievable configuration unlike the '
                f'{len(tried)} published for this selection (next.min_separation '
                f'{self._param("next.min_separation"):.3f} m)'}
        tried.append(i)
        summary = selection_summary(cands, last['gripper'], last['angle'], index=i)
        summary.update(last['extra'], tried=len(tried))
        stamp = self.get_clock().now().to_msg()
        self._publish(cands, i, stamp)
        polygon, points, weights = last['scene']
        self._markers_pub.publish(candidates_to_markers(
            cands, polygon, points, weights, last['angle'], self._param('frame_id'), stamp,
            selected=i))
        self.get_logger().info(f'next configuration: rank {summary["rank"]}, margin '
                               f'{summary["margin"]:.4f} ({len(tried)} published)')
        return summary


def main(args=None):
    """Run the node until Ctrl-C or SIGTERM; return the exit code (1: it could not start)."""
    return run(TecSelector, 'tec_selector', args)


if __name__ == '__main__':
    raise SystemExit(main())
