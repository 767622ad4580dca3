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
Dense photometric alignment of the object's top: its planar pose, a gain and a bias.

The reference's strongest-gradient pixels (:func:`dense_samples`) are carried into a frame by
the object's planar pose through the camera (3 degrees of freedom, the camera's pose and the
top's height known), and :func:`align_se2` minimises their Huber-weighted intensity
differences by Gauss-Newton; :func:`cell_agreement` and :func:`repetition` judge the result
and the texture.
"""

import cv2
import numpy as np
from tecpush_ros.core.camera import pixels_to_plane
from tecpush_ros.core.geometry import wrap_angle


# Dense alignment (align_se2): it may move the sparse pose by at most this much ([m], [rad]);
# its samples stay 4 px from anything depth puts off the top; it runs on the pyramid level
# where the top spans DENSE_SPAN_PX to twice that; a cell of the top agrees with the
# reference at this correlation (cell_agreement).
DENSE_MAX_MOVE = (0.003, 0.02)
DENSE_EDGE_KERNEL = np.ones((9, 9), np.uint8)
DENSE_SPAN_PX = 140.0
CELL_NCC = 0.8
# Both images are locally normalised before they are compared (local_normalise): a Gaussian
# window of this sigma [pyramid-level px], and a floor of this many grey levels on the local
# contrast, so that a shadow edge, a hot spot or an exposure change, smooth on that scale,
# does not pull the pose (one global gain and bias cannot model them).
NORMALISE_SIGMA_PX = 4.0
NORMALISE_FLOOR = 3.0


def dense_samples(gray, region, K, T_table_cam, plane_z, object_pose, n=2000, margin=3,
                  sigma=1.0, level=0, normalise=NORMALISE_SIGMA_PX):
    """
    Pick the reference's best pixels for :func:`align_se2`: ``(obj (n, 2), values (n,))``.

    The ``n`` pixels of ``region`` (bool or uint8, at least ``margin`` px inside it) with the
    strongest intensity gradient, on every second row and column of the image ``level``
    times halved (``cv2.pyrDown``), blurred by ``sigma`` px and locally normalised
    (:func:`local_normalise`, ``normalise`` px); ``obj`` their object-frame points [m]
    (back-projected onto the top plane at ``object_pose``), ``values`` their intensities there.
    """
    g = _pyramid(gray, level)
    g = local_normalise(cv2.GaussianBlur(g, (0, 0), sigma), normalise)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
    f = 2 ** level
    reg = np.asarray(region, np.uint8)[::f, ::f][:g.shape[0], :g.shape[1]]
    inner = cv2.erode(reg, np.ones((2 * margin + 1,) * 2, np.uint8))
    grid = np.zeros_like(inner)
    grid[::2, ::2] = 1
    v, u = np.nonzero(inner & grid)
    mag = np.hypot(gx[v, u], gy[v, u])
    keep = np.argsort(-mag)[:n]
    v, u = v[keep], u[keep]
    # Pixel i of a pyrDown level is centred on pixel 2 i of the one below.
    table = pixels_to_plane(f * np.column_stack([u, v]).astype(float), K, T_table_cam, plane_z)
    x, y, th = object_pose
    c, s = np.cos(th), np.sin(th)
    obj = (table - [x, y]) @ np.array([[c, -s], [s, c]])
    return obj, g[v, u].astype(float)


def local_normalise(img, sigma=NORMALISE_SIGMA_PX, floor=NORMALISE_FLOOR):
    """
    ``img`` (float32) less its local mean, over its local contrast: ``(I - G*I) / s``.

    ``G`` is a Gaussian of ``sigma`` px and ``s = sqrt(G*(I - G*I)^2 + floor^2)``: invariant to
    a gain and a bias that vary smoothly over ``sigma``, a weak signal where the image is
    flat.  ``sigma`` 0 returns ``img`` unchanged.

    >>> ramp = np.tile(np.sin(np.arange(64) / 2.0), (64, 1)).astype(np.float32) * 40 + 100
    >>> lit = ramp * np.linspace(0.5, 1.5, 64, dtype=np.float32)[:, None] + 30
    >>> a, b = local_normalise(ramp), local_normalise(lit)
    >>> corr = lambda x, y: float(np.corrcoef(x[8:-8, 8:-8].ravel(), y[8:-8, 8:-8].ravel())[0, 1])
    >>> round(corr(a, b), 3) >= 0.999, round(corr(ramp, lit), 2)
    (True, 0.78)
    """
    if sigma <= 0:
        return img
    d = img - cv2.GaussianBlur(img, (0, 0), sigma)
    v = cv2.GaussianBlur(d * d, (0, 0), sigma)
    return d / np.sqrt(v + np.float32(floor * floor))


def _pyramid(gray, level):
    """Return ``gray`` as float32, ``level`` times halved by ``cv2.pyrDown``."""
    g = np.asarray(gray, np.float32)
    for _ in range(level):
        g = cv2.pyrDown(g)
    return g


def dense_level(region_pixels):
    """
    Pyramid level for :func:`align_se2`: halve while the top spans over 2 x 140 px.

    A coarser level costs less and smooths noise and motion blur; 140 px keeps the box seen
    from 0.3 m (about 295 px) on level 1 and from 0.5 m (about 170 px) on level 0.

    >>> dense_level(300 * 225), dense_level(600 * 450)
    (0, 1)
    """
    return int(max(0, np.floor(np.log2(np.sqrt(max(region_pixels, 1)) / DENSE_SPAN_PX))))


def align_se2(gray, obj, values, pose, K, T_table_cam, plane_z, roi=None, mask=None,
              iterations=15, sigma=1.0, tol=2e-6, level=0, normalise=NORMALISE_SIGMA_PX):
    """
    Refine a planar pose by dense photometric alignment (Gauss-Newton, 3 DOF plus gain, bias).

    The reference pixels ``obj`` ``(n, 2)`` (object frame [m], on the top plane ``plane_z``)
    with intensities ``values`` ``(n,)`` (:func:`dense_samples`) are carried by the pose
    ``(x, y, theta)`` into the frame ``gray`` (uint8, searched in ``roi`` (u0, v0, u1, v1),
    blurred by ``sigma`` px and locally normalised as the samples were, ``normalise``) through
    the camera ``K``, ``T_table_cam``; the pose, a gain and a bias minimise the
    Huber-weighted squared intensity differences (forward-additive Lucas-Kanade, Baker and
    Matthews 2004).  Only the object's three degrees of freedom are fitted, where a homography
    has eight: with the camera's pose and the top's height known the rest is fixed.  Samples
    outside ``roi``, or where ``mask`` (uint8, full frame) is 0 (a finger in depth), are left
    out.  Returns a dict: ``pose``, ``gain``, ``bias``,
    ``ncc`` (correlation of frame and reference at the pose), ``used`` (samples),
    ``rms`` (intensity residual), ``iterations``, ``uv`` ``(used, 2)`` frame pixels and
    ``obj`` ``(used, 2)``; None when fewer than 50 samples are usable.

    Example: the astronaut top seen from 0.3 m, turned 4 deg and moved (3, -2) mm; started
    0.5 mm and 0.2 deg off, the pose is found again within 5 um and 0.01 deg, under a gain of
    1.2 and a bias of -15 grey levels too (``test_align_se2_recovers_a_known_pose``).
    """
    h, w = gray.shape[:2]
    u0, v0, u1, v1 = roi if roi is not None else (0, 0, w, h)
    lf = 2 ** level
    u0, v0 = u0 - u0 % lf, v0 - v0 % lf   # level pixel i is frame pixel u0 + lf i
    img = local_normalise(cv2.GaussianBlur(_pyramid(gray[v0:v1, u0:u1], level), (0, 0), sigma),
                          normalise)
    # Intensity and its gradient in one 3-channel image: one bilinear lookup per iteration.
    stack = cv2.merge([img, cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3, scale=0.125),
                       cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)])
    T = np.linalg.inv(T_table_cam)
    R, t = T[:3, :3], T[:3, 3]
    obj = np.asarray(obj, float)
    values = np.asarray(values, float)
    x, y, th = (float(v) for v in pose)
    gain, bias = 1.0, 0.0
    converged = False
    for it in range(iterations + 1):
        c, s = np.cos(th), np.sin(th)
        xt = c * obj[:, 0] - s * obj[:, 1] + x
        yt = s * obj[:, 0] + c * obj[:, 1] + y
        P = np.column_stack([xt, yt, np.full(len(obj), plane_z)]) @ R.T + t
        Z = P[:, 2]
        uvw = P @ K.T
        with np.errstate(divide='ignore', invalid='ignore'):
            u, v = uvw[:, 0] / uvw[:, 2], uvw[:, 1] / uvw[:, 2]
        ok = ((Z > 0) & (u >= u0 + lf) & (u < u0 + lf * (img.shape[1] - 2))
              & (v >= v0 + lf) & (v < v0 + lf * (img.shape[0] - 2)))
        if mask is not None:
            ui = np.clip(np.round(u), 0, w - 1).astype(int)
            vi = np.clip(np.round(v), 0, h - 1).astype(int)
            ok &= np.where(ok, mask[vi, ui] > 0, False)
        if ok.sum() < 50:
            return None
        mu = ((u[ok] - u0) / lf).astype(np.float32)[None]
        mv = ((v[ok] - v0) / lf).astype(np.float32)[None]
        f, fx, fy = cv2.remap(stack, mu, mv, cv2.INTER_LINEAR)[0].astype(float).T
        ref = values[ok]
        if it == 0:   # gain and bias from a straight line through the intensities
            a = np.column_stack([ref, np.ones(len(ref))])
            gain, bias = np.linalg.lstsq(a, f, rcond=None)[0]
        r = f - gain * ref - bias
        if converged or it == iterations:
            break   # evaluated at the final pose
        # d(u, v)/d(pose): per unit of x and y the table point moves along the table's x and
        # y axes (the columns of R in the camera frame), per unit of theta by
        # (-(yt - y), xt - x); the pinhole's Jacobian carries each to pixels.
        iz = 1.0 / Z[ok]
        a, b = P[ok, 0] * iz, P[ok, 1] * iz
        du_x, dv_x = K[0, 0] * iz * (R[0, 0] - a * R[2, 0]), K[1, 1] * iz * (R[1, 0] - b * R[2, 0])
        du_y, dv_y = K[0, 0] * iz * (R[0, 1] - a * R[2, 1]), K[1, 1] * iz * (R[1, 1] - b * R[2, 1])
        j_x, j_y = (fx * du_x + fy * dv_x) / lf, (fx * du_y + fy * dv_y) / lf
        j_th = -(yt[ok] - y) * j_x + (xt[ok] - x) * j_y
        J = np.column_stack([j_x, j_y, j_th, -ref, -np.ones(len(ref))])
        scale = 1.4826 * np.median(np.abs(r - np.median(r))) + 1e-6
        k = 1.345 * scale
        wgt = np.where(np.abs(r) <= k, 1.0, k / np.maximum(np.abs(r), 1e-12))
        JW = J * wgt[:, None]
        try:
            step = np.linalg.solve(JW.T @ J, -JW.T @ r)
        except np.linalg.LinAlgError:
            return None
        x, y, th = x + step[0], y + step[1], th + step[2]
        gain, bias = gain + step[3], bias + step[4]
        # Converged: evaluate once more where it ended, then stop.
        converged = abs(step[0]) + abs(step[1]) < tol and abs(step[2]) < 10.0 * tol
    ncc = float(np.corrcoef(f, ref)[0, 1]) if np.std(f) > 0 and np.std(ref) > 0 else 0.0
    return {'pose': (float(x), float(y), float(wrap_angle(th))), 'gain': float(gain),
            'bias': float(bias), 'ncc': ncc, 'agree': cell_agreement(obj[ok], f, ref),
            'used': int(ok.sum()), 'rms': float(np.sqrt(np.mean(r ** 2))), 'iterations': it,
            'uv': np.column_stack([u[ok], v[ok]]), 'obj': obj[ok]}


def cell_agreement(obj, a, b, cells=4, min_samples=20, threshold=CELL_NCC):
    """
    Fraction of the top's cells where the intensities ``a`` and ``b`` ``(n,)`` correlate.

    The samples' object-frame points ``obj`` ``(n, 2)`` are binned into ``cells`` x
    ``cells`` over their bounding box; a cell with ``min_samples`` samples and some texture
    agrees when the normalised cross-correlation of ``a`` and ``b`` there is at least
    ``threshold``.  1.0 for the reference where it is, about half with half the top hidden
    by something depth did not see, about 0 for another picture; 0.0 with fewer than three
    cells to judge.

    >>> rng = np.random.default_rng(0)
    >>> obj, a = rng.uniform(-1, 1, (400, 2)), rng.normal(size=400)
    >>> cell_agreement(obj, a, 2 * a + 1), cell_agreement(obj, a, rng.normal(size=400))
    (1.0, 0.0)
    """
    obj = np.asarray(obj, float)
    if len(obj) < min_samples:
        return 0.0
    lo, hi = obj.min(axis=0), obj.max(axis=0)
    idx = np.clip(((obj - lo) / np.maximum(hi - lo, 1e-12) * cells).astype(int), 0, cells - 1)
    cell = idx[:, 0] * cells + idx[:, 1]
    a, b = np.asarray(a, float), np.asarray(b, float)
    # Per-cell sums, all cells at once: n, the means, and the centred (co)variances.
    k = cells * cells
    n = np.bincount(cell, minlength=k).astype(float)
    sa, sb = np.bincount(cell, a, k), np.bincount(cell, b, k)
    with np.errstate(invalid='ignore', divide='ignore'):
        ma, mb = sa / n, sb / n
        da, db = a - ma[cell], b - mb[cell]
        xx, yy = np.bincount(cell, da * da, k), np.bincount(cell, db * db, k)
        xy = np.bincount(cell, da * db, k)
        den = np.sqrt(xx * yy)
        judged = (n >= min_samples) & (den > 1e-9)
        agreed = judged & (xy >= threshold * den)
    return float(agreed.sum() / judged.sum()) if judged.sum() >= 3 else 0.0


def repetition(gray, region, radius=24, patch=48):
    """
    Strongest repeat of the reference within ``radius`` px: ``(correlation, shift_px)``.

    The normalised cross-correlation of a ``patch``-px square at the centre of ``region``
    (bool or uint8) with the image around it, at its best local maximum other than the
    centre: near 1 at the period of a tiled or checkered top, well below for a photograph
    (whose one broad peak has no second).  ``(0.0, inf)`` when the region is too small.

    >>> tile = np.kron((np.indices((12, 12)).sum(axis=0) % 2) * 255, np.ones((10, 10)))
    >>> c, d = repetition(tile.astype(np.uint8), np.ones((120, 120), bool))
    >>> round(c, 2), round(d, 1)
    (1.0, 14.1)
    """
    g = cv2.GaussianBlur(np.asarray(gray, np.float32), (0, 0), 1.0)
    rows, cols = np.nonzero(np.asarray(region, bool))
    if len(rows) == 0:
        return 0.0, float('inf')
    vc, uc = int(np.median(rows)), int(np.median(cols))
    half = patch // 2
    v0, u0 = vc - half - radius, uc - half - radius
    v1, u1 = vc + half + radius, uc + half + radius
    if v0 < 0 or u0 < 0 or v1 > g.shape[0] or u1 > g.shape[1]:
        return 0.0, float('inf')
    tpl = g[vc - half:vc + half, uc - half:uc + half]
    if float(tpl.std()) < 1.0:
        return 0.0, float('inf')
    ncc = cv2.matchTemplate(g[v0:v1, u0:u1], tpl, cv2.TM_CCOEFF_NORMED)
    peaks = (ncc >= cv2.dilate(ncc, np.ones((5, 5), np.uint8))) & (ncc > 0)
    dv, du = np.nonzero(peaks)
    shift = np.hypot(dv - radius, du - radius)
    other = shift > 2.5
    if not other.any():
        return 0.0, float('inf')
    val = np.where(other, ncc[dv, du], -1.0)
    # The nearest of the strongest repeats: a lattice repeats at its period and multiples.
    strong = val >= 0.95 * val.max()
    k = np.argmin(np.where(strong, shift, np.inf))
    return float(val[k]), float(shift[k])
