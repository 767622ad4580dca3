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


LOCATE_MIN_INLIERS = 0.6   # fewest of the outline's points within LOCATE_INLIER_M of the fit
LOCATE_INLIER_M = 1e-3     # [m] an outline point that far from the polygon's edge is an outlier
LOCATE_MIN_IOU = 0.85      # least overlap of the fitted footprint with the top seen


def _boundary_residuals(q, vertices):
    """Signed distance [m] of object-frame points ``(m, 2)`` to the nearest edge, its index."""
    a, b = vertices, np.roll(vertices, -1, axis=0)
    e = b - a
    s = np.clip(np.einsum('mnk,nk->mn', q[:, None, :] - a[None], e) / np.sum(e * e, 1), 0, 1)
    near = a[None] + s[..., None] * e[None]
    dist = np.linalg.norm(q[:, None, :] - near, axis=2)
    k = np.argmin(dist, axis=1)
    normal = np.c_[e[:, 1], -e[:, 0]] / np.linalg.norm(e, axis=1)[:, None]   # outward (ccw)
    return np.einsum('mk,mk->m', q - a[k], normal[k]), k, normal


# [m] the outline's points farther from the fit than this are left out, iteration by
# iteration: wide first (a start centred on a blob cut by the image's edge is centimetres
# off along a sliver), then down to LOCATE_INLIER_M
LOCATE_TRIMS = (0.03,) * 4 + (0.01,) * 4 + (0.004,) * 4 + (0.002,) * 4


def _fit_outline(points, vertices, pose, interior=None, iterations=24):
    """
    Gauss-Newton fit of a ccw polygon's edges to table-frame outline points; ``(pose, in, rms)``.

    Outliers trimmed (:data:`LOCATE_TRIMS`); the ``interior`` points (of the top seen), where
    given, only pull when they fall outside the polygon.  ``in``: the fraction of the outline
    within :data:`LOCATE_INLIER_M` of an edge, ``rms`` theirs [m].
    """
    x, y, th = (float(v) for v in pose)
    both = points if interior is None else np.vstack([points, interior])
    n_out = len(points)
    J90 = np.array([[0, -1], [1, 0]]).T
    for it in range(iterations):
        c, s = np.cos(th), np.sin(th)
        R = np.array([[c, -s], [s, c]])
        d = both - [x, y]
        r, k, normal = _boundary_residuals(d @ R, vertices)
        trim = LOCATE_TRIMS[it] if it < len(LOCATE_TRIMS) else LOCATE_INLIER_M
        w = np.abs(r) < trim
        w[n_out:] = (r[n_out:] > 0) & (r[n_out:] < trim)   # inside the polygon: no pull
        if w[:n_out].sum() < 6:
            break
        n_w = normal[k[w]] @ R.T                       # the edges' normals, table frame
        J = np.c_[-n_w, np.einsum('mk,mk->m', n_w @ J90, d[w])]
        step = np.linalg.lstsq(J, -r[w], rcond=None)[0]
        x, y, th = x + step[0], y + step[1], th + step[2]
        if it >= len(LOCATE_TRIMS) and np.abs(step[:2]).max() < 1e-7 and abs(step[2]) < 1e-6:
            break
    c, s = np.cos(th), np.sin(th)
    r = _boundary_residuals((points - [x, y]) @ np.array([[c, -s], [s, c]]), vertices)[0]
    inl = np.abs(r) < LOCATE_INLIER_M
    rms = float(np.sqrt(np.mean(r[inl] ** 2))) if inl.any() else float('inf')
    return np.array([x, y, th]), float(inl.mean()), rms


def locate_footprint(depth, K, T_table_cam, polygon, plane_z, prior, search=0.15, tol=None):
    """
    Find a known footprint on the plane ``plane_z`` [m] in a depth image [m]: its pose.

    For a tracker that lost the object: the top is what depth puts within ``tol`` [m] of the
    plane (None: ``max(1.5 mm, 4 sigma)`` of the sensor's noise) and within ``search`` [m]
    (plus the footprint's size) of the ``prior`` pose's position ``(3,)`` (table frame).  The
    outline of its largest blob, mapped onto the plane, is fitted by the ccw ``polygon``'s
    ``(n, 2)`` (object frame) edges (Gauss-Newton, outliers trimmed from 30 mm down to 1 mm,
    the blob's inside kept inside) from the blob's principal axes and from every 30 deg of
    yaw; the outline along something above the top (a finger) or the image's edge is not the
    footprint's and is left out.  Of the fits that explain the outline and overlap the top as
    well as the best, the one nearest the prior's yaw is the answer (a symmetric footprint's
    turns look alike).  Returns ``(pose (3,), info)``: ``info`` has ``inlier_fraction`` (of the
    outline within 1 mm), ``rms_mm``, ``iou`` (of the fitted footprint, less what hides it, with
    the top seen, 2 px off its outline) and ``outline_points``.  Raises ``ValueError`` when no
    top is there or nothing fits it.
    """
    depth = np.asarray(depth, dtype=float)
    verts = np.asarray(polygon, float).reshape(-1, 2)
    a, b = verts[1] - verts[0], verts[2] - verts[1]
    if a[0] * b[1] - a[1] * b[0] < 0:           # clockwise: made ccw
        verts = verts[::-1]
    prior = np.asarray(prior, float)
    if tol is None:
        # the noise from heights near the plane only: a wider band takes in the walls
        everywhere = np.ones(depth.shape, bool)
        tol = max(0.0015, 4.0 * depth_noise(depth, everywhere, K, T_table_cam, plane_z,
                                            band=0.004))
    valid = np.isfinite(depth) & (depth > 0)
    v, u = np.mgrid[0:depth.shape[0], 0:depth.shape[1]]
    h = pixel_heights(np.where(valid, depth, 0.0), K, T_table_cam, u.ravel(), v.ravel())
    xy = pixels_to_plane(np.c_[u.ravel(), v.ravel()], K, T_table_cam, plane_z)
    reach = search + float(np.linalg.norm(verts, axis=1).max())
    near = np.linalg.norm(xy - prior[:2], axis=1) < reach
    top = (valid.ravel() & (np.abs(h - plane_z) < tol) & near).reshape(depth.shape)
    # what is above the top (a finger, the arm) hides part of it: not its outline
    hidden = cv2.dilate((valid.ravel() & (h > plane_z + tol)).reshape(depth.shape).astype(
        np.uint8), np.ones((5, 5), np.uint8)) > 0
    top = cv2.morphologyEx(top.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(top, connectivity=8)
    if n < 2:
        raised = (valid.ravel() & (h > tol) & near).reshape(depth.shape)
        raise ValueError(f'no top at {plane_z * 1e3:.1f} mm in depth within {reach:.2f} m of '
                         f'{np.round(prior[:2], 3).tolist()}' + (
                             f', though something stands {np.median(h[raised.ravel()]) * 1e3:.0f}'
                             ' mm high there (the object fallen over?)' if raised.sum() > 200
                             else ': out of view?'))
    blob = (labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))).astype(np.uint8)
    contours, _ = cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    outline = max(contours, key=len).reshape(-1, 2)
    rows, cols = depth.shape
    border = (outline[:, 0] <= 0) | (outline[:, 1] <= 0) | (outline[:, 0] >= cols - 1) | \
        (outline[:, 1] >= rows - 1)            # where the image cuts the top off
    outline = outline[~hidden[outline[:, 1], outline[:, 0]] & ~border]
    pts = pixels_to_plane(outline, K, T_table_cam, plane_z)
    cells = np.argwhere(blob)
    inside = pixels_to_plane(cells[::max(1, len(cells) // 400), ::-1], K, T_table_cam, plane_z)
    if len(pts) < 12 or len(inside) < 12:
        raise ValueError(f'the top seen is {int(blob.sum())} px: too small to fit')
    # moments of the blob and of the polygon (by a 1 mm grid), for the starting poses
    lo, hi = verts.min(0), verts.max(0)
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0], 1e-3), np.arange(lo[1], hi[1], 1e-3))
    grid = np.c_[gx.ravel(), gy.ravel()]
    grid = grid[_boundary_residuals(grid, verts)[0] <= 0] if len(grid) < 200000 else verts
    c0, m = grid.mean(0), inside.mean(0)

    def axis(p):
        w, vec = np.linalg.eigh(np.cov((p - p.mean(0)).T))
        return np.arctan2(vec[1, 1], vec[0, 1])
    base = axis(inside) - axis(grid)
    starts = [base, base + np.pi, prior[2]] + list(np.arange(0.0, 2 * np.pi, np.pi / 6))
    fits = []
    for th in starts:
        c, s = np.cos(th), np.sin(th)
        t = m - np.array([[c, -s], [s, c]]) @ c0
        fits.append(_fit_outline(pts, verts, (t[0], t[1], th), inside))
    best = max(f[1] for f in fits)
    if best < LOCATE_MIN_INLIERS:
        raise ValueError(f'the footprint does not fit the top seen: at best {best:.2f} of its '
                         f'outline within {LOCATE_INLIER_M * 1e3:.0f} mm of an edge')
    seen = top > 0              # every part of the top seen, on either side of what hides it
    k5 = np.ones((5, 5), np.uint8)

    def overlap(pose):
        # of the fitted footprint (less what hides it) with the top seen, 2 px off the
        # fitted outline (a thin footprint's overlap would be all pixel rounding there)
        fitted = object_mask(verts, pose, K, T_table_cam, plane_z, depth.shape) & ~hidden
        f8 = fitted.astype(np.uint8)
        off = cv2.dilate(f8, k5) == cv2.erode(f8, k5)
        return float((fitted & seen & off).sum() / max(1, ((fitted | seen) & off).sum()))
    # an outline partly hidden fits more than one pose: the overlap with the whole top decides
    good = [(*f, overlap(f[0])) for f in fits if f[1] >= best - 0.05]
    most = max(f[3] for f in good)
    good = [f for f in good if f[3] >= most - 0.02]
    pose, frac, rms, iou = min(good, key=lambda f: abs(np.remainder(
        f[0][2] - prior[2] + np.pi, 2 * np.pi) - np.pi))
    pose[2] = np.remainder(pose[2] + np.pi, 2 * np.pi) - np.pi
    if iou < LOCATE_MIN_IOU:
        raise ValueError(f'the fitted footprint covers {iou:.2f} of the top seen (at least '
                         f'{LOCATE_MIN_IOU} needed): something else is at its height')
    return pose, {'inlier_fraction': round(frac, 3), 'rms_mm': round(rms * 1e3, 3),
                  'iou': round(iou, 3), 'outline_points': int(len(pts))}


def debug_image(gray, roi=None, outline=None, matches=None, text=''):
    """
    Draw a tracked frame in RGB: the search region, the footprint, the matches, a line.

    ``gray`` (h, w) uint8; ``roi`` ``(u0, v0, u1, v1)`` [px] (cyan box), ``outline`` ``(n, 2)``
    [px] of the tracked footprint (green), ``matches`` ``(m, 2)`` [px] (blue dots), ``text``
    the tracker's state (its first 60 characters).  Returns ``(h, w, 3)`` uint8.
    """
    img = cv2.cvtColor(gray, cv2.COLOR_GRAY2RGB)
    if roi is not None:
        cv2.rectangle(img, tuple(roi[:2]), (roi[2] - 1, roi[3] - 1), (255, 200, 0), 1)
    if outline is not None:
        cv2.polylines(img, [np.round(outline).astype(np.int32)], True, (0, 255, 0), 2)
    if matches is not None:
        for u, v in np.round(matches).astype(int):
            cv2.circle(img, (int(u), int(v)), 2, (255, 0, 0), -1)
    cv2.putText(img, text[:60], (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 0), 1)
    return img
