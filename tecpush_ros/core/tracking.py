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
Planar pose tracking of the object's textured top: SIFT, ratio test, RANSAC homography.

The paper's pipeline (IV-A): SIFT keypoints on a registered reference image, brute-force kNN
matching (k = 2) with Lowe's ratio test, a RANSAC homography from the reference to each frame,
decomposed into the object's planar pose.  The decomposition here uses what a wrist RGB-D camera
knows: the intrinsics ``K``, the camera pose in the table frame and the height of the object's
top plane.  Inlier reference pixels are mapped through the homography, both sets are
back-projected onto the top plane, and the SE(2) pose that carries the registered object-frame
points onto the current table-frame points is fitted in closed form.

Frames: ``T_table_cam`` is the 4x4 pose of the camera's optical frame (z forward, x right,
y down; REP 103 ``_optical_frame``) in the table frame (z up).
"""

from dataclasses import dataclass

import cv2
import numpy as np
from tecpush_ros.core.geometry import se2_apply


def intrinsics(fx, fy, cx, cy):
    """Return the 3x3 camera matrix."""
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def pixels_to_plane(uv, K, T_table_cam, plane_z):
    """
    Back-project pixels ``(n, 2)`` onto the table-frame plane ``z = plane_z``; ``(n, 2)`` xy.

    Rays parallel to the plane, or meeting it behind the camera, give ``nan``.
    """
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    rays = np.linalg.solve(K, np.vstack([uv.T, np.ones(len(uv))]))
    R, t = T_table_cam[:3, :3], T_table_cam[:3, 3]
    d = R @ rays
    with np.errstate(divide='ignore', invalid='ignore'):
        s = (plane_z - t[2]) / d[2]
    s = np.where(s > 0, s, np.nan)
    return (t[:, None] + s * d)[:2].T


def plane_to_pixels(xy, K, T_table_cam, plane_z):
    """Project table-frame points ``(n, 2)`` at height ``plane_z`` to pixels ``(n, 2)``."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    p = np.column_stack([xy, np.full(len(xy), plane_z)])
    T = np.linalg.inv(T_table_cam)
    cam = p @ T[:3, :3].T + T[:3, 3]
    uvw = cam @ K.T
    return uvw[:, :2] / uvw[:, 2:3]


def fit_se2(src, dst):
    """
    Least-squares planar pose ``(x, y, theta)`` with ``dst ~ R src + t`` (Kabsch, 2-D).

    >>> src = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> [round(v, 6) + 0.0 for v in fit_se2(src, src @ [[0, 1], [-1, 0]] + [2, 3])]
    [2.0, 3.0, 1.570796]
    """
    src, dst = np.asarray(src, float), np.asarray(dst, float)
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    h = (src - ms).T @ (dst - md)
    theta = float(np.arctan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1]))
    c, s = np.cos(theta), np.sin(theta)
    t = md - np.array([[c, -s], [s, c]]) @ ms
    return float(t[0]), float(t[1]), theta


def top_plane_height(depth, mask, K, T_table_cam):
    """
    Height [m] of the object's top plane in the table frame from a depth image (metres).

    A robust statistic: the median over the masked pixels with finite, positive depth.  Raises
    ``ValueError`` when no pixel is usable.
    """
    depth = np.asarray(depth, dtype=float)
    ok = np.asarray(mask, bool) & np.isfinite(depth) & (depth > 0)
    if not ok.any():
        raise ValueError('no valid depth inside the object region')
    v, u = np.nonzero(ok)
    z = depth[v, u]
    rays = np.linalg.solve(K, np.vstack([u, v, np.ones(len(u))]))
    pts = T_table_cam[:3, :3] @ (rays * z) + T_table_cam[:3, 3:4]
    return float(np.median(pts[2]))


@dataclass
class TrackResult:
    """One frame's outcome: ``ok``, object ``pose`` (x, y, yaw) in the table frame, quality."""

    ok: bool
    pose: tuple = None
    homography: np.ndarray = None
    inliers: int = 0
    inlier_ratio: float = 0.0
    rms_px: float = float('nan')
    reason: str = ''


class PlanarTracker:
    """SIFT homography tracker of a planar textured top (paper IV-A)."""

    def __init__(self, ratio=0.75, ransac_reproj_px=3.0, min_inliers=15,
                 min_inlier_ratio=0.25, max_rms_px=2.0, n_features=0):
        """Store the thresholds; ``n_features`` 0 keeps every SIFT keypoint."""
        if not 0.0 < ratio < 1.0:
            raise ValueError('ratio must be in (0, 1)')
        self.ratio = float(ratio)
        self.ransac_reproj_px = float(ransac_reproj_px)
        self.min_inliers = int(min_inliers)
        self.min_inlier_ratio = float(min_inlier_ratio)
        self.max_rms_px = float(max_rms_px)
        self.sift = cv2.SIFT_create(nfeatures=int(n_features))
        self.matcher = cv2.BFMatcher(cv2.NORM_L2)
        self.ref = None

    def register(self, gray, mask, K, T_table_cam, plane_z, object_pose):
        """
        Register the reference: keypoints inside ``mask`` at the known ``object_pose``.

        Raises ``ValueError`` when the region has too few keypoints to track.
        """
        kps, desc = self.sift.detectAndCompute(_gray(gray), np.asarray(mask, np.uint8) * 255)
        if desc is None or len(kps) < self.min_inliers:
            raise ValueError(f'only {0 if desc is None else len(kps)} keypoints in the '
                             'reference region: nothing trackable is visible')
        uv = np.array([k.pt for k in kps])
        table = pixels_to_plane(uv, K, T_table_cam, plane_z)
        x, y, th = object_pose
        c, s = np.cos(th), np.sin(th)
        obj = (table - [x, y]) @ np.array([[c, -s], [s, c]])
        self.ref = {'uv': uv, 'desc': desc, 'obj': obj}
        return len(kps)

    def track(self, gray, K, T_table_cam, plane_z):
        """Track one frame; a lost track says why and carries no pose."""
        if self.ref is None:
            return TrackResult(False, reason='no reference registered')
        kps, desc = self.sift.detectAndCompute(_gray(gray), None)
        if desc is None or len(kps) < 2:
            return TrackResult(False, reason='no features in the frame')
        pairs = self.matcher.knnMatch(self.ref['desc'], desc, k=2)
        good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < self.ratio * p[1].distance]
        if len(good) < self.min_inliers:
            return TrackResult(False, reason=f'{len(good)} matches pass the ratio test')
        src = self.ref['uv'][[m.queryIdx for m in good]]
        dst = np.array([kps[m.trainIdx].pt for m in good])
        H, inl = cv2.findHomography(src, dst, cv2.RANSAC, self.ransac_reproj_px)
        if H is None:
            return TrackResult(False, reason='no homography')
        inl = inl.ravel().astype(bool)
        proj = cv2.perspectiveTransform(src[inl][None], H)[0]
        rms = float(np.sqrt(np.mean(np.sum((proj - dst[inl]) ** 2, axis=1))))
        n_in, ratio = int(inl.sum()), float(inl.mean())
        res = TrackResult(False, None, H, n_in, ratio, rms)
        if n_in < self.min_inliers or ratio < self.min_inlier_ratio or rms > self.max_rms_px:
            res.reason = (f'track lost: {n_in} inliers, ratio {ratio:.2f}, '
                          f'rms {rms:.2f} px')
            return res
        idx = np.array([m.queryIdx for m in good])[inl]
        table = pixels_to_plane(proj, K, T_table_cam, plane_z)
        fin = np.all(np.isfinite(table), axis=1)
        res.pose = fit_se2(self.ref['obj'][idx][fin], table[fin])
        res.ok = True
        return res


def _gray(image):
    img = np.asarray(image)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    return img


def render_plane(texture, texture_size, object_pose, K, T_table_cam, plane_z, shape):
    """
    Image of a textured rectangle on the plane ``z = plane_z`` through a pinhole camera.

    ``texture`` covers ``texture_size`` (w, h) [m] centred on the object-frame origin, its
    columns along object x and its rows along object -y.  For tests and benchmarks.
    """
    th, tw = texture.shape[:2]
    w, h = texture_size
    a = np.array([[w / tw, 0.0, -w / 2], [0.0, -h / th, h / 2], [0.0, 0.0, 1.0]])
    x, y, yaw = object_pose
    c, s = np.cos(yaw), np.sin(yaw)
    obj_to_table = np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])
    T = np.linalg.inv(T_table_cam)
    plane = np.column_stack([T[:3, 0], T[:3, 1], T[:3, :3] @ [0, 0, plane_z] + T[:3, 3]])
    H = K @ plane @ obj_to_table @ a
    return cv2.warpPerspective(texture, H, (shape[1], shape[0]))


def object_mask(polygon_xy, object_pose, K, T_table_cam, plane_z, shape):
    """Boolean image mask of an object-frame polygon ``(n, 2)`` seen on the top plane."""
    uv = plane_to_pixels(se2_apply(object_pose, polygon_xy), K, T_table_cam, plane_z)
    mask = np.zeros(shape[:2], np.uint8)
    cv2.fillConvexPoly(mask, np.round(uv).astype(np.int32), 1)
    return mask.astype(bool)
