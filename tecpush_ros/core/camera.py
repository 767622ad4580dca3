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
The wrist camera's geometry: pixels to the table plane and back, depth heights, masks, SE(2) fits.

Frames: ``T_table_cam`` is the 4x4 pose of the camera's optical frame (z forward, x right,
y down; REP 103 ``_optical_frame``) in the table frame (z up); ``K`` the 3x3 intrinsics.
"""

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


def rigid_residual(src, dst, pose):
    """
    RMS distance [m] between ``dst`` ``(n, 2)`` and ``src`` ``(n, 2)`` moved by ``pose``.

    >>> round(rigid_residual([[0, 0], [1, 0]], [[0, 0.1], [1, -0.1]], (0, 0, 0)), 6)
    0.1
    """
    src, dst = np.asarray(src, float), np.asarray(dst, float)
    if not len(src):
        return float('inf')
    return float(np.sqrt(np.mean(np.sum((se2_apply(pose, src) - dst) ** 2, axis=1))))


def top_plane_height(depth, mask, K, T_table_cam, stride=3):
    """
    Height [m] of the object's top plane in the table frame from a depth image (metres).

    A robust statistic: the median over the masked pixels (every ``stride``-th row and column)
    with finite, positive depth.  Raises ``ValueError`` when no pixel is usable.
    """
    depth = np.asarray(depth, dtype=np.float32)
    sub = depth[::stride, ::stride]
    ok = np.asarray(mask, bool)[::stride, ::stride] & np.isfinite(sub) & (sub > 0)
    if not ok.any():
        raise ValueError('no valid depth inside the object region')
    v, u = np.nonzero(ok)
    return float(np.median(pixel_heights(depth, K, T_table_cam, u * stride, v * stride)))


def pixel_heights(depth, K, T_table_cam, u, v):
    """Table-frame heights [m] of the pixels ``(u, v)`` (index arrays) at their depths [m]."""
    z = np.asarray(depth)[v, u].astype(float)
    rays = np.linalg.solve(K, np.vstack([u, v, np.ones(len(u))]))
    return T_table_cam[2, :3] @ (rays * z) + T_table_cam[2, 3]


def depth_noise(depth, mask, K, T_table_cam, plane_z, band=0.02):
    """
    Robust standard deviation [m] of the heights in ``mask`` within ``band`` of ``plane_z``.

    1.4826 times the median absolute deviation; 0 when no pixel is usable.
    """
    depth = np.asarray(depth, dtype=float)
    ok = np.asarray(mask, bool) & np.isfinite(depth) & (depth > 0)
    v, u = np.nonzero(ok)
    if not len(u):
        return 0.0
    z = pixel_heights(depth, K, T_table_cam, u, v)
    z = z[np.abs(z - plane_z) < band]
    return float(1.4826 * np.median(np.abs(z - np.median(z)))) if len(z) else 0.0


def near_plane_mask(depth, K, T_table_cam, plane_z, tol=None, region=None):
    """
    Pixels not seen off the plane ``plane_z``: depth within ``tol`` [m] of it, or no depth.

    ``tol`` None scales with the sensor's noise: ``max(4 mm, 4 sigma)``, ``sigma`` the robust
    spread of the heights in ``region`` (the whole image if None) near the plane, so that a
    noisy sensor does not pepper the mask; isolated off-plane pixels are then dropped by a 3x3
    opening.
    """
    depth = np.asarray(depth, dtype=float)
    if tol is None:
        reg = np.ones(depth.shape, bool) if region is None else region
        tol = max(0.004, 4.0 * depth_noise(depth, reg, K, T_table_cam, plane_z))
    valid = np.isfinite(depth) & (depth > 0)
    v, u = np.mgrid[0:depth.shape[0], 0:depth.shape[1]]
    height = pixel_heights(np.where(valid, depth, 0.0), K, T_table_cam, u.ravel(), v.ravel())
    off = valid & (np.abs(height - plane_z) >= tol).reshape(depth.shape)
    # Opening drops isolated off-plane pixels (noise) and keeps anything 3 px or larger.
    off = cv2.morphologyEx(off.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    return ~off.astype(bool)


def box_heights(depth, K, T_table_cam, box, stride=1):
    """
    Return depth and table-frame height [m] of every ``stride``-th pixel of ``box``.

    ``box`` is (u0, v0, u1, v1); both arrays are float32 ``(m, n)``.  Heights are affine in
    depth along each ray: ``z = (r . K^-1 [u v 1]) d + t_z``.
    """
    u0, v0, u1, v1 = box
    d = np.asarray(depth, dtype=np.float32)[v0:v1:stride, u0:u1:stride]
    ray_z = (T_table_cam[2, :3] @ np.linalg.inv(K)).astype(np.float32)
    u = np.arange(u0, u1, stride, dtype=np.float32)[:d.shape[1]]
    v = np.arange(v0, v1, stride, dtype=np.float32)[:d.shape[0]]
    coef = ray_z[0] * u[None, :] + ray_z[1] * v[:, None] + ray_z[2]
    return d, coef * d + np.float32(T_table_cam[2, 3])


def object_mask(polygon_xy, object_pose, K, T_table_cam, plane_z, shape):
    """Boolean image mask of an object-frame polygon ``(n, 2)`` seen on the top plane."""
    uv = plane_to_pixels(se2_apply(object_pose, polygon_xy), K, T_table_cam, plane_z)
    mask = np.zeros(shape[:2], np.uint8)
    cv2.fillConvexPoly(mask, np.round(uv).astype(np.int32), 1)
    return mask.astype(bool)
