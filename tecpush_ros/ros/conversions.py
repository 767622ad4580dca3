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
Conversions between ROS messages and the core's numpy arrays: the only place that does it.

Messages are from common_interfaces only.  Nothing here imports rclpy.
"""

import json

from builtin_interfaces.msg import Time
import cv2
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, Pose, PoseArray, PoseStamped, Quaternion
from nav_msgs.msg import Path
import numpy as np
from sensor_msgs.msg import CameraInfo, Image, PointCloud2, PointField
from std_msgs.msg import ColorRGBA, Header
from tecpush_ros.core.frames import (matrix_quaternion, NotTopDown, planar_yaw,
                                     quaternion_matrix, top_down_rotation, top_down_yaw,
                                     yaw_rotation)
from tecpush_ros.core.geometry import circular_arc
from tecpush_ros.core.mechanics import rotation_centre
from tecpush_ros.core.tec import ACHIEVABLE
from visualization_msgs.msg import Marker, MarkerArray

SUPPORT_FIELDS = ('x', 'y', 'z', 'weight')


class ConversionError(ValueError):
    """A message could not be converted; the text says why."""


def _quaternion_msg(q):
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def _quaternion_values(q):
    """Rotation matrix of a quaternion message; ConversionError if not finite or zero."""
    try:
        return quaternion_matrix([q.x, q.y, q.z, q.w])
    except ValueError as e:
        raise ConversionError(f'orientation {e}') from None


def yaw_to_quaternion(yaw):
    """Quaternion message of a rotation by ``yaw`` [rad] about z."""
    return _quaternion_msg(matrix_quaternion(yaw_rotation(yaw)))


def quaternion_to_yaw(q, tilt_tolerance=2e-3):
    """Yaw [rad] of a quaternion message; raise ConversionError if not a planar rotation."""
    try:
        return planar_yaw(_quaternion_values(q), tilt_tolerance)
    except ValueError as e:
        raise ConversionError(str(e)) from None


def pose2d_to_pose(x, y, yaw, z=0.0):
    """Pose message of the planar pose ``(x, y, yaw)`` at height ``z``."""
    return Pose(position=Point(x=float(x), y=float(y), z=float(z)),
                orientation=yaw_to_quaternion(yaw))


def _position(pose):
    p = pose.position
    if not np.isfinite([p.x, p.y, p.z]).all():
        raise ConversionError('pose position is not finite')
    return float(p.x), float(p.y), float(p.z)


def pose_to_pose2d(pose):
    """Planar pose ``(x, y, yaw)`` of a Pose message; raise ConversionError on bad values."""
    x, y, _ = _position(pose)
    return x, y, quaternion_to_yaw(pose.orientation)


def tcp_to_pose(x, y, z, yaw):
    """Pose message of a top-down TCP at ``(x, y, z)`` with heading ``yaw`` (core.frames)."""
    return Pose(position=Point(x=float(x), y=float(y), z=float(z)),
                orientation=_quaternion_msg(matrix_quaternion(top_down_rotation(yaw))))


def pose_to_tcp(pose, tolerance):
    """
    ``(x, y, z, yaw)`` of a top-down TCP pose message.

    Raises ConversionError for non-finite values and when the TCP z axis is more than
    ``tolerance`` [rad] from straight down (the message says by how much).
    """
    x, y, z = _position(pose)
    try:
        return x, y, z, top_down_yaw(_quaternion_values(pose.orientation), tolerance)
    except NotTopDown as e:
        raise ConversionError(str(e)) from None


def matrix_to_pose(T):
    """Pose message of a 4x4 homogeneous matrix (rotation part orthonormal)."""
    T = np.asarray(T, dtype=float)
    return Pose(position=Point(x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
                orientation=_quaternion_msg(matrix_quaternion(T[:3, :3])))


def pose_to_matrix(pose):
    """4x4 homogeneous matrix of a Pose message; raise ConversionError on bad values."""
    T = np.eye(4)
    T[:3, 3] = _position(pose)
    T[:3, :3] = _quaternion_values(pose.orientation)
    return T


def pose_from_values(values):
    """Pose message of ``[x, y, z, qx, qy, qz, qw]`` (the quaternion is normalised)."""
    x, y, z, qx, qy, qz, qw = (float(v) for v in values)
    n = float(np.linalg.norm([qx, qy, qz, qw]))
    if not np.isfinite([x, y, z, n]).all() or n < 1e-9:
        raise ConversionError('pose values must be finite with a non-zero quaternion')
    return Pose(position=Point(x=x, y=y, z=z),
                orientation=Quaternion(x=qx / n, y=qy / n, z=qz / n, w=qw / n))


def pose_stamped(pose, frame_id, stamp):
    """Wrap a Pose message in a PoseStamped."""
    msg = PoseStamped(pose=pose)
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


# encoding: (numpy dtype, channels)
IMAGE_ENCODINGS = {'rgb8': (np.uint8, 3), 'bgr8': (np.uint8, 3), 'mono8': (np.uint8, 1),
                   '16UC1': (np.uint16, 1), 'mono16': (np.uint16, 1), '32FC1': (np.float32, 1)}


def image_to_msg(array, encoding, frame_id='', stamp=None):
    """Image message of an ``(h, w)`` or ``(h, w, 3)`` array in one of IMAGE_ENCODINGS."""
    if encoding not in IMAGE_ENCODINGS:
        raise ConversionError(f'unsupported image encoding {encoding!r}')
    dtype, ch = IMAGE_ENCODINGS[encoding]
    a = np.ascontiguousarray(array, dtype=dtype)
    if a.ndim != (2 if ch == 1 else 3) or (ch == 3 and a.shape[2] != 3):
        raise ConversionError(f'{encoding} needs shape (h, w{", 3" if ch == 3 else ""}), '
                              f'got {a.shape}')
    msg = Image(height=a.shape[0], width=a.shape[1], encoding=encoding, is_bigendian=0,
                step=a.shape[1] * ch * a.itemsize)
    msg.data = a.tobytes()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def msg_to_image(msg):
    """
    Array of an Image message: ``(h, w, 3)`` for colour (as sent), ``(h, w)`` otherwise.

    Honours ``step`` (row padding) and ``is_bigendian``; raises ConversionError for unknown
    encodings and for data of the wrong size.
    """
    if msg.encoding not in IMAGE_ENCODINGS:
        raise ConversionError(f'unsupported image encoding {msg.encoding!r} (supported: '
                              f'{", ".join(IMAGE_ENCODINGS)})')
    dtype, ch = IMAGE_ENCODINGS[msg.encoding]
    dt = np.dtype(dtype).newbyteorder('>' if msg.is_bigendian else '<')
    h, w = int(msg.height), int(msg.width)
    row = w * ch * dt.itemsize
    if h == 0 or w == 0:
        raise ConversionError('image is empty')
    if msg.step < row or len(msg.data) < msg.step * (h - 1) + row:
        raise ConversionError(f'image data of {len(msg.data)} bytes does not hold {h} rows '
                              f'of {row} bytes at step {msg.step}')
    buf = np.frombuffer(msg.data, np.uint8)[:msg.step * h]
    if len(buf) < msg.step * h:   # the last row's padding may be left out
        buf = np.concatenate([buf, np.zeros(msg.step * h - len(buf), np.uint8)])
    rows = buf.reshape(h, msg.step)[:, :row]
    a = np.ascontiguousarray(rows).view(dt).reshape((h, w, ch) if ch == 3 else (h, w))
    return a.astype(dt.newbyteorder('='), copy=False)


def camera_info_msg(K, width, height, frame_id='', stamp=None):
    """Build the CameraInfo of an ideal pinhole camera (plumb_bob, zero distortion)."""
    K = np.asarray(K, dtype=float)
    msg = CameraInfo(width=int(width), height=int(height), distortion_model='plumb_bob')
    msg.d = [0.0] * 5
    msg.k = K.ravel().tolist()
    msg.r = np.eye(3).ravel().tolist()
    msg.p = np.column_stack([K, np.zeros(3)]).ravel().tolist()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def camera_info_to_K(msg):
    """3x3 camera matrix of a CameraInfo; raise ConversionError if unusable."""
    K = np.asarray(msg.k, dtype=float).reshape(3, 3)
    if not (np.isfinite(K).all() and K[0, 0] > 0 and K[1, 1] > 0 and K[2, 2] == 1.0):
        raise ConversionError('camera_info has no valid intrinsics (k)')
    if any(abs(float(d)) > 1e-9 for d in msg.d):
        raise ConversionError('camera_info has distortion: rectify the image first')
    return K


def stamp_to_seconds(stamp):
    """Seconds of a builtin_interfaces Time."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def seconds_to_stamp(t):
    """builtin_interfaces Time of seconds ``t`` >= 0."""
    sec = int(np.floor(t))
    return Time(sec=sec, nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))


_FLOAT32 = PointField.FLOAT32


def _structured_cloud(data, frame_id, stamp):
    """PointCloud2 of a numpy structured array ``data`` (one point a row, its fields)."""
    header = Header(frame_id=frame_id)
    if stamp is not None:
        header.stamp = stamp
    step = data.dtype.itemsize
    msg = PointCloud2(header=header, height=1, width=len(data), is_bigendian=False,
                      point_step=step, row_step=step * len(data), is_dense=True)
    kinds = {np.dtype(np.float32): _FLOAT32, np.dtype(np.uint32): PointField.UINT32}
    msg.fields = [PointField(name=name, offset=off, datatype=kinds[dt], count=1)
                  for name, (dt, off) in data.dtype.fields.items()]
    msg.data = data.tobytes()
    return msg


def supports_to_cloud(points, weights, frame_id='object', stamp=None):
    """PointCloud2 (fields x, y, z, weight; float32) of support points and weights."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    data = np.zeros(len(pts), dtype=[(f, np.float32) for f in SUPPORT_FIELDS])
    data['x'], data['y'] = pts[:, 0], pts[:, 1]
    data['weight'] = np.asarray(weights, dtype=float).reshape(-1)
    return _structured_cloud(data, frame_id, stamp)


_NP_TYPES = {PointField.INT8: 'i1', PointField.UINT8: 'u1', PointField.INT16: 'i2',
             PointField.UINT16: 'u2', PointField.INT32: 'i4', PointField.UINT32: 'u4',
             PointField.FLOAT32: 'f4', PointField.FLOAT64: 'f8'}


def _cloud_array(msg, fields, what):
    """Return a numpy structured array of ``fields`` of a PointCloud2, or raise."""
    names = {f.name: f for f in msg.fields}
    missing = [f for f in fields if f not in names]
    if missing:
        raise ConversionError(f'{what} lacks field(s) {missing}')
    n = int(msg.width) * int(msg.height)
    if n == 0:
        raise ConversionError(f'{what} is empty')
    step = int(msg.row_step) if msg.height > 1 else int(msg.point_step) * int(msg.width)
    needed = step * (int(msg.height) - 1) + int(msg.point_step) * int(msg.width)
    if msg.point_step <= 0 or needed > len(msg.data):
        raise ConversionError(f'{what} data is shorter than its rows and point_step say')
    order = '>' if msg.is_bigendian else '<'
    dtype = {'names': [], 'formats': [], 'offsets': [], 'itemsize': int(msg.point_step)}
    for name in fields:
        f = names[name]
        if f.datatype not in _NP_TYPES:
            raise ConversionError(f'field {name} has unknown datatype {f.datatype}')
        dtype['names'].append(name)
        dtype['formats'].append(order + _NP_TYPES[f.datatype])
        dtype['offsets'].append(int(f.offset))
    rows = []
    raw = bytes(msg.data)
    for r in range(int(msg.height)):
        chunk = raw[r * step:r * step + int(msg.point_step) * int(msg.width)]
        rows.append(np.frombuffer(chunk, dtype=np.dtype(dtype), count=int(msg.width)))
    return np.concatenate(rows)


def _points_weights(arr, what):
    points = np.stack([arr['x'], arr['y']], axis=1).astype(float)
    weights = arr['weight'].astype(float)
    if not (np.isfinite(points).all() and np.isfinite(weights).all()):
        raise ConversionError(f'{what} has non-finite values')
    if np.any(weights < 0) or weights.sum() <= 0:
        raise ConversionError(f'{what}: weights must be non-negative and not all zero')
    return points, weights


def cloud_to_supports(msg):
    """
    Return ``(points (n, 2), weights (n,))`` of a support PointCloud2.

    Accepts any field order, float32 or float64 fields and either endianness; raises
    ConversionError on a missing field, inconsistent sizes, non-finite or negative weights,
    or an empty cloud.
    """
    return _points_weights(_cloud_array(msg, ('x', 'y', 'weight'), 'support cloud'),
                           'support cloud')


def samples_to_cloud(distributions, frame_id='object', stamp=None):
    """
    PointCloud2 of an uncertainty set: fields x, y, z, weight (float32), sample (uint32).

    ``distributions``: ``[(points (n, 2), weights (n,)) ...]`` [m, N]; the rows of
    distribution ``k`` carry ``sample`` ``k`` (``friction/support_samples``: the estimator's
    bootstrap, read by :func:`cloud_to_samples`).
    """
    pts = [np.asarray(p, dtype=float).reshape(-1, 2) for p, _ in distributions]
    xy = np.concatenate(pts) if pts else np.zeros((0, 2))
    data = np.zeros(len(xy),
                    dtype=[(f, np.float32) for f in SUPPORT_FIELDS] + [('sample', np.uint32)])
    data['x'], data['y'] = xy[:, 0], xy[:, 1]
    data['weight'] = np.concatenate([np.asarray(w, float).reshape(-1)
                                     for _, w in distributions]) if pts else []
    data['sample'] = np.repeat(np.arange(len(pts)), [len(p) for p in pts])
    return _structured_cloud(data, frame_id, stamp)


def cloud_to_samples(msg):
    """
    Return ``[(points (n_k, 2), weights (n_k,)) ...]`` of a samples PointCloud2, by ``sample``.

    The parsing and checks of :func:`cloud_to_supports`, each sample's weights on their own;
    ``sample`` may be any integer or float field (rounded), in any order.
    """
    arr = _cloud_array(msg, ('x', 'y', 'weight', 'sample'), 'samples cloud')
    index = arr['sample'].astype(float)
    if not np.isfinite(index).all() or np.any(index < 0):
        raise ConversionError('samples cloud: sample indices must be finite and >= 0')
    index = np.round(index).astype(np.int64)
    return [_points_weights(arr[index == k], f'samples cloud, sample {k}')
            for k in np.unique(index)]


def tec_to_pose_array(config, frame_id='object', stamp=None):
    """Return the PoseArray of a TecConfig's two contacts, x axes along the inward normals."""
    msg = PoseArray()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    for cp, n in ((config.cp1, config.n1), (config.cp2, config.n2)):
        msg.poses.append(pose2d_to_pose(cp[0], cp[1], float(np.arctan2(n[1], n[0]))))
    return msg


def pose_array_to_tec(msg):
    """Return ``(cp1, n1, cp2, n2)`` arrays of a two-pose TEC PoseArray."""
    if len(msg.poses) != 2:
        raise ConversionError(f'a TEC PoseArray has 2 poses, got {len(msg.poses)}')
    out = []
    for p in msg.poses:
        x, y, yaw = pose_to_pose2d(p)
        out += [np.array([x, y]), np.array([np.cos(yaw), np.sin(yaw)])]
    return tuple(out)


def plan_to_path(plan, frame_id, stamp=None, period=0.1):
    """
    Return the nav_msgs/Path of a :class:`~tecpush_ros.core.pusher.MotionPlan`'s TCP.

    One top-down TCP pose every ``period`` [s] of the plan and at every segment end; each
    pose's stamp is ``stamp`` plus its time in the plan.
    """
    msg = Path()
    msg.header.frame_id = frame_id
    t0 = 0.0 if stamp is None else stamp_to_seconds(stamp)
    if stamp is not None:
        msg.header.stamp = stamp
    ts, tcp, _ = plan.samples(period)
    for t, (x, y, z, yaw) in zip(ts, tcp):
        msg.poses.append(pose_stamped(tcp_to_pose(x, y, z, yaw), frame_id,
                                      seconds_to_stamp(t0 + float(t))))
    return msg


def joint_stroke(msg, names):
    """
    Return the stroke [m]: the sum of the positions of the joints ``names`` in a JointState.

    Raises ConversionError when a joint is missing or a position is not finite.
    """
    pos = dict(zip(msg.name, msg.position))
    missing = [n for n in names if n not in pos]
    if missing or not names:
        raise ConversionError(f'joints {missing or names} are not in the message '
                              f'(it has {list(msg.name)})')
    stroke = float(sum(pos[n] for n in names))
    if not np.isfinite(stroke):
        raise ConversionError(f'joint positions of {list(names)} are not finite')
    return stroke


def wrench_planar_force(msg):
    """
    Return the planar force ``(f_x, f_y)`` [N] of a WrenchStamped, in its own frame.

    Raises :class:`ConversionError` for non-finite values.
    """
    f = np.array([msg.wrench.force.x, msg.wrench.force.y], dtype=float)
    if not np.all(np.isfinite(f)):
        raise ConversionError('the wrench has non-finite force values')
    return f


def wrench_force(msg):
    """
    Return the planar force magnitude ``|(f_x, f_y)|`` [N] of a WrenchStamped.

    Raises :class:`ConversionError` for non-finite values.
    """
    f = np.array([msg.wrench.force.x, msg.wrench.force.y], dtype=float)
    if not np.all(np.isfinite(f)):
        raise ConversionError('the wrench has non-finite force values')
    return float(np.hypot(*f))


def _color(r, g, b, a=1.0):
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))


def _points(xy, z=0.0):
    return [Point(x=float(p[0]), y=float(p[1]), z=float(z)) for p in np.asarray(xy)]


class _Markers:
    """The markers of one MarkerArray, after a DELETEALL: ids in order of addition."""

    def __init__(self, frame_id, stamp):
        self.header = Header(frame_id=frame_id)
        if stamp is not None:
            self.header.stamp = stamp
        self.markers = [Marker(header=self.header, action=Marker.DELETEALL)]

    def add(self, ns, mtype, scale, color, pts=None, colors=None, position=None):
        m = Marker(header=self.header, ns=ns, id=len(self.markers), type=mtype,
                   action=Marker.ADD)
        m.pose.orientation.w = 1.0
        m.scale.x, m.scale.y, m.scale.z = scale
        m.color = color
        if pts is not None:
            m.points = pts
        if colors is not None:
            m.colors = colors
        if position is not None:
            m.pose.position = Point(x=float(position[0]), y=float(position[1]), z=0.0)
        self.markers.append(m)
        return m

    def outline(self, polygon):
        loop = np.vstack([polygon.vertices, polygon.vertices[:1]])
        self.add('object', Marker.LINE_STRIP, (0.002, 0, 0), _color(0.2, 0.2, 0.2),
                 _points(loop))

    def supports(self, supports, weights):
        """Add one sphere a support, 4 mm across, 16 mm for the heaviest."""
        w = np.asarray(weights, float)
        for p, wk in zip(np.asarray(supports), w):
            d = 0.004 + 0.012 * wk / max(w.max(), 1e-12)
            self.add('supports', Marker.SPHERE, (d, d, d), _color(1.0, 0.85, 0.0), position=p)

    def array(self):
        return MarkerArray(markers=self.markers)


def estimate_to_markers(polygon, supports, weights, com, l_g=None, frame_id='object',
                        stamp=None, half_length=0.3):
    """
    Return a MarkerArray of a friction estimate, the paper's Fig. 7 for RViz.

    Namespaces: ``object`` (outline), ``supports`` (spheres sized by weight), ``com`` (the
    estimated centre of mass, red), ``l_g`` (the ground resultant's line for the goal, gold,
    ``half_length`` [m] each side of its point nearest the object's origin) when given.
    """
    out = _Markers(frame_id, stamp)
    out.outline(polygon)
    out.supports(supports, weights)
    out.add('com', Marker.SPHERE, (0.01, 0.01, 0.01), _color(0.9, 0.1, 0.1), position=com)
    if l_g is not None:
        p = l_g.point - np.dot(l_g.point, l_g.direction) * l_g.direction
        ends = [p - half_length * l_g.direction, p + half_length * l_g.direction]
        out.add('l_g', Marker.LINE_STRIP, (0.002, 0, 0), _color(1.0, 0.75, 0.0), _points(ends))
    return out.array()


def candidates_to_markers(cands, polygon, supports, weights, angle, frame_id='object',
                          stamp=None, max_points=20000, selected=None):
    """
    Return a MarkerArray of a candidate set in the style of the paper's Fig. 6.

    Namespaces: ``object`` (outline), ``supports`` (spheres sized by weight), ``rotation_centre``,
    ``path`` (the centroid's arc), ``required_force`` (arrow on l_g), ``contacts`` (sampled
    contact points, blue), ``intersections`` (l_n1 ∩ l_n2, orange achievable, red not),
    ``selected`` (the chosen contacts).
    """
    out = _Markers(frame_id, stamp)
    add = out.add
    out.outline(polygon)
    out.supports(supports, weights)
    twist = cands.info['twist']
    centre = rotation_centre(twist)
    if centre is not None:
        add('rotation_centre', Marker.CUBE, (0.008, 0.008, 0.008), _color(1.0, 0.4, 0.7),
            position=centre)
        arc = circular_arc(centre, polygon.centroid, angle, 60)
        add('path', Marker.LINE_STRIP, (0.0015, 0, 0), _color(0.5, 1.0, 0.5), _points(arc))
    line = cands.info['l_g']
    if line is not None:
        wrench = cands.info['wrench']
        start = line.point + np.dot(polygon.centroid - line.point, line.direction) * line.direction
        tip = start + 0.08 * wrench[:2] / np.linalg.norm(wrench[:2])
        add('required_force', Marker.ARROW, (0.004, 0.008, 0.01), _color(1.0, 0.9, 0.0),
            _points([start, tip]))
    step = max(1, len(cands) // max_points)
    sampled = np.unique(np.vstack([cands.cp1, cands.cp2]), axis=0)
    add('contacts', Marker.POINTS, (0.002, 0.002, 0), _color(0.1, 0.3, 1.0), _points(sampled))
    idx = np.arange(0, len(cands), step)
    finite = np.all(np.isfinite(cands.intersection[idx]), axis=1)
    idx = idx[finite]
    ok = cands.code[idx] == ACHIEVABLE
    cols = [_color(1.0, 0.55, 0.0) if a else _color(0.9, 0.0, 0.0, 0.5) for a in ok]
    add('intersections', Marker.POINTS, (0.002, 0.002, 0), _color(1, 1, 1),
        _points(cands.intersection[idx]), cols)
    if selected is not None:
        add('selected', Marker.SPHERE_LIST, (0.008, 0.008, 0.008), _color(0.0, 0.8, 0.2),
            _points([cands.cp1[selected], cands.cp2[selected]]))
    return out.array()


def result_status(out, name='reorient'):
    """
    Return the DiagnosticStatus of a trial's answer ``out`` (a dict): one key-value a field.

    A string value is kept as it is, any other JSON-encoded; the level is OK for
    ``out['success']``, else ERROR with ``out['reason']`` as the message.
    """
    st = DiagnosticStatus(name=name, hardware_id='tecpush_ros')
    st.level = DiagnosticStatus.OK if out.get('success') else DiagnosticStatus.ERROR
    st.message = 'success' if out.get('success') else str(out.get('reason', 'failed'))
    st.values = [KeyValue(key=str(k), value=v if isinstance(v, str) else json.dumps(v))
                 for k, v in out.items()]
    return st


def colour_array(msg):
    """Return the pixels of an rgb8, bgr8 or mono8 Image (a view); ConversionError else."""
    if msg.encoding not in ('rgb8', 'bgr8', 'mono8'):
        raise ConversionError(f'colour image encoding {msg.encoding!r} is not rgb8, bgr8 or '
                              'mono8')
    return msg_to_image(msg)


def to_gray(msg):
    """Grayscale uint8 ``(h, w)`` of an rgb8, bgr8 or mono8 Image; ConversionError else."""
    img = colour_array(msg)
    if msg.encoding == 'mono8':
        return img
    return cv2.cvtColor(img, cv2.COLOR_RGB2GRAY if msg.encoding == 'rgb8'
                        else cv2.COLOR_BGR2GRAY)


def to_depth_m(msg):
    """Depth ``(h, w)`` float32 metres of a 32FC1 (m) or 16UC1 (mm) Image; 0 and nan invalid."""
    if msg.encoding not in ('32FC1', '16UC1', 'mono16'):
        raise ConversionError(f'depth image encoding {msg.encoding!r} is not 32FC1 or 16UC1')
    d = msg_to_image(msg)
    if d.dtype == np.uint16:
        return d.astype(np.float32) * np.float32(1e-3)
    return d.astype(np.float32, copy=False)
