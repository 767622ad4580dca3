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

One module: :class:`PlanarTracker` holds the registration and the per-frame search (prediction,
SIFT in the predicted region, the full frame), whose steps share its state; the camera's
geometry (:mod:`tecpush_ros.core.camera`) and the dense alignment
(:mod:`tecpush_ros.core.alignment`) are their own modules.
"""

import dataclasses
from dataclasses import dataclass

import cv2
import numpy as np
from tecpush_ros.core.alignment import (align_se2, DENSE_EDGE_KERNEL, dense_level,
                                        DENSE_MAX_MOVE, dense_samples, repetition)
from tecpush_ros.core.camera import (box_heights, fit_se2, locate_footprint, LOCATE_INLIER_M,
                                     near_plane_mask, object_mask,
                                     pixels_to_plane, plane_to_pixels, rigid_residual,
                                     top_plane_height)
from tecpush_ros.core.geometry import polygon_rms_radius, se2_apply, wrap_angle


# RANSAC-family estimators of cv2.findHomography: classic RANSAC (the paper's) and RHO
# (PROSAC-based, Bazargani et al. 2015): in the whole optimised pipeline of bench tracker the
# frame took 7.4 ms with RHO against 8.0 ms with RANSAC (variant optimised_ransac).
ROBUST_METHODS = {'ransac': cv2.RANSAC, 'rho': cv2.RHO, 'usac': cv2.USAC_DEFAULT}
# scale 0 (auto): SIFT runs where the top's sqrt(area) is this many pixels (0.35 for the
# default box seen from 0.3 m, full resolution from 0.8 m).
AUTO_SCALE_PX = 105.0
MIN_AUTO_SCALE = 0.25
MIN_REFERENCE_KEYPOINTS = 50    # auto: contrast then scale until the reference has this many
# LK from the predicted pose (PlanarTracker._track_predicted): pyramid levels, the largest
# flow kept [px] (less on a repetitive top), the share of the corners tried that must hold.
PREDICTED_LEVELS = 2
PREDICTED_MAX_FLOW_PX = 16.0
PREDICTED_MIN_HELD = 0.3
REPETITIVE_NCC = 0.8    # a repeat this strong (alignment.repetition) makes a top repetitive
# Registration refuses a top whose SIFT keypoints spread over less than this share of the
# top's own RMS radius (feature_spread): a 20 mm logo on a 160 x 120 mm top spreads 0.15-0.16,
# and its yaw cannot be held within 0.1 deg; the grid's natural textures 0.57-0.88.
MIN_FEATURE_SPREAD = 0.35
SPREAD_BORDER_PX = 8.0   # keypoints nearer the region's edge than this do not count in it
# The full-resolution fallback, lost for longer than coast (nothing to predict from): after n
# failures in a row it waits 2**n - 1 frames, at most this many, before it runs again (a top
# it cannot find costs it once in a while, not always).  While coasting it runs every frame.
FULL_FALLBACK_MAX_WAIT = 15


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
    roi: tuple = None           # (u0, v0, u1, v1) searched, full frame when None
    matches: np.ndarray = None  # (k, 2) inlier pixels in the frame
    rigid_residual_m: float = float('nan')   # RMS of the rigid fit on the top plane [m]
    plane_z: float = float('nan')            # top height the pose was computed on [m]
    src_obj: np.ndarray = None               # (k, 2) object-frame points of the fit
    matches_proj: np.ndarray = None          # (k, 2) their pixels under the homography
    method: str = 'sift'                     # 'sift'/'predicted', '+dense'/'+lk' refinement
    ncc: float = float('nan')                # correlation with the reference (dense)
    agreement: float = float('nan')          # share of the top's cells that agree with it


class PlanarTracker:
    """
    SIFT homography tracker of a planar textured top (paper IV-A), with a predicted search.

    ``PlanarTracker(predict=False, scale=1.0, refine=False, n_features=0, robust='ransac',
    depth_box=False)`` is the paper's pipeline: SIFT on the full frame, brute-force kNN
    (k = 2), Lowe's ratio test, RANSAC homography.  By default each frame is searched, until
    one search passes every check: from the predicted pose by pyramidal Lucas-Kanade on the
    registered corners (``predict_first``); by SIFT only in the region where the registered
    keypoints fall at the predicted pose (plus ``margin_px``), at ``scale`` (0: chosen at
    registration from the top's size in the image); then by SIFT in the whole frame, where
    depth sees the top's height; last, on a frame all of these lost, by the paper's own SIFT
    (full resolution, every keypoint, classic RANSAC; ``full_fallback``).
    ``matcher`` is ``'bf'`` or ``'flann'`` (``bench tracker`` measures both).

    With ``refine`` (default) every pose is finished at full resolution: by dense photometric
    alignment of the top (:func:`align_se2`, 3 DOF, ``dense``), which must agree with the
    reference in ``min_agreement`` of the top's cells (:func:`cell_agreement`), or by LK on
    the corners carried by the coarse SIFT homography (``dense`` off, or the dense alignment
    did not hold).  SIFT then never has to run at full resolution.  A pose found from the
    prediction alone has no SIFT consensus and is lost unless that photometric check holds.
    """

    def __init__(self, ratio=0.75, ransac_reproj_px=3.0, min_inliers=15,
                 min_inlier_ratio=0.25, max_rms_px=2.0, n_features=80, predict=True, scale=0.0,
                 margin_px=20, matcher='bf', ransac_confidence=0.995, ransac_max_iters=2000,
                 refine=True, refine_points=150, refine_window=11, refine_levels=0,
                 refine_passes=1, min_agreement=0.3, coast=0.5, dense=True, dense_points=1000,
                 predict_first=True, depth_box=True,
                 robust='rho', max_rigid_residual=0.002, max_speed=0.5, max_angular_speed=4.0,
                 height_band=0.01, min_top_fraction=0.25, full_fallback=True,
                 min_feature_spread=MIN_FEATURE_SPREAD):
        """
        Store the thresholds and build SIFT and the matcher.

        ``n_features`` caps the frame's SIFT keypoints to the strongest (0 keeps every one;
        the reference keeps every one regardless; a reference with fewer keypoints than the cap
        lifts it).  ``scale`` 0 chooses it at registration from the top's size in the image
        (:data:`AUTO_SCALE_PX`).  A pose is declared lost when its rigid fit on the top plane
        leaves an RMS residual over ``max_rigid_residual`` [m] (a homography that maps a
        repetitive texture onto itself), when (frames with stamps) it is further from the
        predicted pose than ``max_speed`` [m/s] and ``max_angular_speed`` [rad/s] allow since
        the last tracked frame (plus 1 cm and 0.1 rad), or (with depth) when less than
        ``min_top_fraction`` of its region is within ``height_band`` [m] of the top.
        ``refine_passes`` LK passes refine a SIFT homography on the corners; ``dense`` finishes
        each pose by :func:`align_se2` on ``dense_points`` reference pixels; ``predict_first``
        tries LK from the predicted pose before SIFT; ``min_agreement`` is the share of the
        top's cells that must look like the reference for a pose without SIFT consensus (and
        for a dense pose to replace the sparse one); after a lost frame the last motion is
        carried on for ``coast`` [s] of stamps.  With ``depth_box`` the search of the whole
        frame looks only where depth sees the top's height (the paper's pipeline: everywhere).
        With ``full_fallback``, a frame every other search lost is searched once more by the
        paper's own SIFT (full resolution, every keypoint, classic RANSAC): dear, but run only
        on such frames.  Registration refuses a top whose features spread over less than
        ``min_feature_spread`` of its RMS radius (:func:`feature_spread`; 0: never).
        """
        if not 0.0 < ratio < 1.0:
            raise ValueError('ratio must be in (0, 1)')
        if not (scale == 0.0 or 0.1 <= scale <= 1.0):
            raise ValueError('scale must be 0 (auto) or in [0.1, 1]')
        if matcher not in ('bf', 'flann'):
            raise ValueError("matcher must be 'bf' or 'flann'")
        if robust not in ROBUST_METHODS:
            raise ValueError(f'robust must be one of {sorted(ROBUST_METHODS)}')
        self._method = ROBUST_METHODS[robust]
        self.ratio = float(ratio)
        self.ransac_reproj_px = float(ransac_reproj_px)
        self.ransac_confidence = float(ransac_confidence)
        self.ransac_max_iters = int(ransac_max_iters)
        self.min_inliers = int(min_inliers)
        self.min_inlier_ratio = float(min_inlier_ratio)
        self.max_rms_px = float(max_rms_px)
        self.predict = bool(predict)
        self.auto_scale = float(scale) == 0.0
        self.scale = 1.0 if self.auto_scale else float(scale)
        self.n_features = int(n_features)
        self.max_rigid_residual = float(max_rigid_residual)
        self.max_speed = float(max_speed)
        self.max_angular_speed = float(max_angular_speed)
        self._last_stamp = None
        self._prev_dt = None
        self.height_band = float(height_band)
        self.min_top_fraction = float(min_top_fraction)
        self.polygon = None
        self.registration = {}
        self.margin_px = int(margin_px)
        self.refine = bool(refine)
        self.refine_points = int(refine_points)
        self.refine_window = int(refine_window)
        self.refine_levels = int(refine_levels)
        self.refine_passes = int(refine_passes)
        self.min_agreement = float(min_agreement)
        self.coast = float(coast)
        self.dense = bool(dense)
        self.dense_points = int(dense_points)
        self.dense_level = 0
        self.predict_first = bool(predict_first)
        self.depth_box = bool(depth_box)
        self.max_flow_px = PREDICTED_MAX_FLOW_PX
        self._mask_cache = (None, None)
        self.contrast = 0.04   # SIFT's contrast threshold (OpenCV's default)
        self.sift = cv2.SIFT_create(nfeatures=int(n_features))
        self.sift_ref = cv2.SIFT_create()
        self.full_fallback = bool(full_fallback)
        self.min_feature_spread = float(min_feature_spread)
        self.sift_full = cv2.SIFT_create()
        self.ref_full = None
        self._full_fails = self._full_wait = 0
        if matcher == 'bf':
            self.matcher = cv2.BFMatcher(cv2.NORM_L2)
        else:
            self.matcher = cv2.FlannBasedMatcher({'algorithm': 1, 'trees': 4}, {'checks': 32})
        self.ref = None
        self.last_pose = None
        self._prev_pose = None

    def _detect(self, gray, roi=None, mask=None, sift=None, scale=None):
        """SIFT in ``roi`` (u0, v0, u1, v1) at ``scale`` (default ``self.scale``); ``(n, 2)``."""
        h, w = gray.shape[:2]
        scale = self.scale if scale is None else scale
        u0, v0, u1, v1 = roi if roi is not None else (0, 0, w, h)
        img = gray[v0:v1, u0:u1]
        m = None if mask is None else mask[v0:v1, u0:u1]
        if scale != 1.0:
            size = (max(1, round(img.shape[1] * scale)),
                    max(1, round(img.shape[0] * scale)))
            img = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
            if m is not None:
                m = cv2.resize(m, size, interpolation=cv2.INTER_NEAREST)
        kps, desc = (sift or self.sift).detectAndCompute(img, m)
        if desc is None or not kps:
            return np.zeros((0, 2)), None
        uv = np.array([k.pt for k in kps])
        # Pixel centres: (i + 0.5) / scale - 0.5 maps a resized pixel back to the frame.
        uv = (uv + 0.5) / scale - 0.5 + [u0, v0]
        return uv, desc

    def register(self, gray, mask, K, T_table_cam, plane_z, object_pose, polygon=None,
                 stamp=None):
        """
        Register the reference: keypoints inside ``mask`` at the known ``object_pose``.

        ``polygon`` ``(n, 2)`` (object frame) lets :meth:`track` check the top's height in
        depth where the object is now; ``stamp`` [s] of the image bounds how far the object
        can have moved by the first frame tracked.  Returns the number of reference
        keypoints; what was chosen (scale, feature cap, refinement and why not, the
        features' spread) is in :attr:`registration`.  Raises ``ValueError`` when the region
        has too few keypoints to track, or they spread over too little of the top.
        """
        gray = _gray(gray)
        m = np.asarray(mask, np.uint8) * 255
        rows, cols = np.nonzero(m)
        if len(rows) == 0:
            raise ValueError('the reference region is empty: the object is not in view')
        roi = (int(cols.min()), int(rows.min()), int(cols.max()) + 1, int(rows.max()) + 1)
        if self.auto_scale:
            # From the top's size in the image, then up until the reference has keypoints
            # enough (a sparse texture needs more resolution than a busy one).
            self.scale = float(np.clip(AUTO_SCALE_PX / np.sqrt(len(rows)), MIN_AUTO_SCALE,
                                       1.0))
            # A sparse texture first gets a lower SIFT contrast threshold (cheap), then more
            # resolution (dear).
            self.contrast = 0.04
            while True:
                self.sift_ref = cv2.SIFT_create(contrastThreshold=self.contrast)
                uv, desc = self._detect(gray, roi, m, self.sift_ref)
                if len(uv) >= MIN_REFERENCE_KEYPOINTS or self.scale >= 1.0:
                    break
                if self.contrast > 0.011:
                    self.contrast /= 2.0
                else:
                    self.scale = min(1.0, self.scale * 1.4)
        else:
            uv, desc = self._detect(gray, roi, m, self.sift_ref)
        if desc is None or len(uv) < self.min_inliers:
            raise ValueError(f'only {len(uv)} keypoints in the reference region at scale '
                             f'{self.scale:.2f}: nothing trackable is visible')
        cap = self.n_features if len(uv) >= self.n_features else 0
        self.sift = cv2.SIFT_create(nfeatures=cap, contrastThreshold=self.contrast)
        x, y, th = object_pose
        c, s = np.cos(th), np.sin(th)

        def obj_of(pix):
            table = pixels_to_plane(pix, K, T_table_cam, plane_z)
            return (table - [x, y]) @ np.array([[c, -s], [s, c]])

        obj = obj_of(uv)
        self.ref = {'uv': uv, 'desc': desc, 'obj': obj}
        # The last search (_track_in with full): the paper's SIFT at full resolution, every
        # keypoint, classic RANSAC, against a reference made the same way.  Not needed when
        # the main search is already that.
        self.ref_full = None
        if self.full_fallback and (self.scale != 1.0 or cap or self._method != cv2.RANSAC):
            uv_f, desc_f = self._detect(gray, roi, m, self.sift_full, scale=1.0)
            if desc_f is not None and len(uv_f) >= self.min_inliers:
                self.ref_full = {'uv': uv_f, 'desc': desc_f, 'obj': obj_of(uv_f)}
        self.registration = {'keypoints': int(len(uv)), 'scale': self.scale,
                             'contrast_threshold': self.contrast, 'n_features': cap,
                             'refine': False, 'corners': 0,
                             'full_resolution_keypoints': 0 if self.ref_full is None
                             else int(len(self.ref_full['uv']))}
        if self.refine:
            inner = cv2.erode(m, np.ones((self.refine_window + 2,) * 2, np.uint8))
            corners = cv2.goodFeaturesToTrack(gray, self.refine_points, 0.01, 5, mask=inner)
            corners = np.zeros((0, 2)) if corners is None else corners.reshape(-1, 2)
            self.ref.update(gray=gray.copy(), corners=corners.astype(np.float32),
                            corners_obj=obj_of(corners))
            ok = len(corners) >= self.min_inliers
            self.registration.update(corners=int(len(corners)), refine=bool(ok))
            if not ok:
                self.registration['refine_reason'] = (
                    f'only {len(corners)} corners inside the eroded region (fewer than '
                    f'{self.min_inliers}): poses come from SIFT alone')
        # A top that repeats itself (tiles, a checkerboard) limits how far LK from the
        # prediction may move it: less than half its period, or it snaps to the next tile.
        corr, period = repetition(gray, m > 0)
        self.max_flow_px = PREDICTED_MAX_FLOW_PX
        if corr >= REPETITIVE_NCC:
            self.max_flow_px = min(PREDICTED_MAX_FLOW_PX, 0.4 * period)
        self.registration.update(repetition_ncc=round(corr, 3),
                                 repetition_px=round(period, 1) if corr > 0 else None,
                                 predicted_max_flow_px=round(self.max_flow_px, 1))
        if polygon is not None:
            # The keypoints whose descriptors see the top, not its outline against the table
            # (which moves once the object does): 8 px or more inside the region.
            inside = cv2.distanceTransform((m > 0).astype(np.uint8), cv2.DIST_L2, 3)
            feats = []
            for r in (self.ref, self.ref_full):
                if r is not None:
                    px = np.round(r['uv']).astype(int)
                    px = np.clip(px, 0, [inside.shape[1] - 1, inside.shape[0] - 1])
                    feats.append(r['obj'][inside[px[:, 1], px[:, 0]] >= SPREAD_BORDER_PX])
            spread = feature_spread(np.vstack(feats), polygon)
            self.registration['feature_spread'] = round(spread, 3)
            if spread < self.min_feature_spread:
                self.ref = None
                raise ValueError(
                    f'too little texture: the trackable features spread over {spread:.2f} of '
                    f"the top's RMS radius (at least {self.min_feature_spread:.2f} needed to hold "
                    'its yaw within 0.1 deg); refused rather than tracked badly')
        # Dense samples: for the dense alignment and for the photometric check.
        self.dense_level = dense_level(len(rows))
        self.ref['dense'] = dense_samples(gray, m, K, T_table_cam, plane_z, object_pose,
                                          self.dense_points, level=self.dense_level)
        self.registration.update(dense_points=int(len(self.ref['dense'][1])),
                                 dense_level=self.dense_level)
        self.plane_z = float(plane_z)
        self.polygon = None if polygon is None else np.asarray(polygon, float).reshape(-1, 2)
        self.last_pose = tuple(float(v) for v in object_pose)
        self._prev_pose = None
        self._prev_dt = None
        self._last_stamp = None if stamp is None else float(stamp)
        return len(uv)

    def predicted_roi(self, pose, K, T_table_cam, plane_z, shape):
        """Pixel box ``(u0, v0, u1, v1)`` of the registered keypoints at ``pose``, or None."""
        uv = plane_to_pixels(se2_apply(pose, self.ref['obj']), K, T_table_cam, plane_z)
        if not np.all(np.isfinite(uv)):
            return None
        h, w = shape[:2]
        lo = np.floor(uv.min(axis=0)) - self.margin_px
        hi = np.ceil(uv.max(axis=0)) + self.margin_px + 1
        u0, v0 = int(max(lo[0], 0)), int(max(lo[1], 0))
        u1, v1 = int(min(hi[0], w)), int(min(hi[1], h))
        if u1 - u0 < 16 or v1 - v0 < 16:
            return None
        return u0, v0, u1, v1

    def track(self, image, K, T_table_cam, plane_z=None, depth=None, stamp=None):
        """
        Track one frame (grayscale or RGB); a lost track says why and carries no pose.

        ``plane_z`` [m] is the top's height (default: the registered one).  With ``depth``
        (metres, same size), SIFT looks only where depth is near the top plane (not at the
        fingers or the table), and the top's height is measured where the object is now.
        ``stamp`` [s] of the frame bounds how far the object can have moved.
        """
        if self.ref is None:
            return TrackResult(False, reason='no reference registered')
        plane_z = self.plane_z if plane_z is None else float(plane_z)
        image = np.asarray(image)
        roi = None
        predicted = None
        dt = None
        if stamp is not None and self._last_stamp is not None and self.last_pose is not None:
            dt = max(float(stamp) - self._last_stamp, 0.0)
            if dt > self.coast:
                # Too long since the last pose for a prediction to be trusted (on a repetitive
                # top a wrong one snaps to the next tile): re-acquire, as after a loss.
                self._prev_pose = self.last_pose = self._last_stamp = None
                dt = None
        if self.last_pose is not None:
            predicted = self.predicted_pose(dt)
        if self.predict and predicted is not None:
            roi = self.predicted_roi(predicted, K, T_table_cam, plane_z, image.shape)
        if roi is not None and image.ndim == 3:
            gray = np.zeros(image.shape[:2], np.uint8)   # converted where it is searched
            u0, v0, u1, v1 = roi
            gray[v0:v1, u0:u1] = _gray(image[v0:v1, u0:u1])
        else:
            gray = _gray(image)
        # The searches in order, each checked (_check) before it counts: SIFT in the predicted
        # region and LK from the prediction (which first: ``predict_first``), then SIFT in the
        # whole frame.
        searches = []
        if roi is not None:
            searches.append(('', lambda: self._track_in(gray, K, T_table_cam, plane_z, roi,
                                                        depth)))
            if self.refine and predicted is not None:
                searches.insert(0 if self.predict_first else 1, ('', lambda: (
                    self._track_predicted(gray, K, T_table_cam, plane_z, roi, depth,
                                          predicted))))
        # The full frame, or where in it depth sees the top's height.
        frame = {}

        def whole():
            if 'gray' not in frame:
                frame['gray'] = _gray(image) if roi is not None else gray
                frame['box'] = self._top_box(depth, K, T_table_cam, plane_z, image.shape) \
                    if self.depth_box else None
            return frame['gray'], frame['box']

        searches.append(('full frame: ', lambda: self._track_in(
            whole()[0], K, T_table_cam, plane_z, whole()[1], depth)))
        coasting = self.last_pose is not None
        if self.ref_full is not None and (self._full_wait == 0 or coasting):
            # Last, only when every search above lost the frame: the paper's SIFT.
            searches.append(('full resolution: ', lambda: self._track_in(
                whole()[0], K, T_table_cam, plane_z, whole()[1], depth, full=True)))
        elif self.ref_full is not None:
            self._full_wait -= 1     # lost longer than coast: the fallback backs off
        reasons = []
        self._mask_cache = (None, None)
        for label, search in searches:
            res = search()
            if res.ok:
                self._check(res, K, T_table_cam, plane_z, depth, predicted, dt)
            if res.ok and self.refine and self.scale < 1.0 and (
                    res.method == 'sift' or (self.dense and res.method == 'sift+lk'
                                             and not res.agreement > 0.0)):
                # SIFT at the reduced scale that no refinement confirmed (LK's corners moved it
                # where no cell of the top looks like the reference): coarser than the paper's
                # own SIFT, which the searches after it may still give.
                res.ok, res.pose = False, None
                res.reason = (f'SIFT at scale {self.scale:.2f} found it, but neither dense '
                              'alignment nor LK on the corners confirmed it at full resolution')
            if res.ok:
                break
            reasons.append((label if reasons else '') + res.reason)
        if not res.ok:
            res.reason = '; '.join(reasons)
        if res.ok:
            self._full_fails = self._full_wait = 0
        elif searches[-1][0] == 'full resolution: ' and not coasting:
            self._full_fails += 1
            self._full_wait = min(2 ** self._full_fails - 1, FULL_FALLBACK_MAX_WAIT)
        if res.ok:
            self._prev_pose, self._prev_dt = self.last_pose, dt
            self.last_pose = res.pose
            self._last_stamp = None if stamp is None else float(stamp)
        elif dt is None or dt > self.coast:
            # Lost for longer than ``coast``: nothing left to predict from.
            self._prev_pose = self.last_pose = self._last_stamp = None
        # else: coast, and search the next frame where the last tracked motion leads.
        return res

    def _check(self, res, K, T_table_cam, plane_z, depth, predicted, dt):
        """Declare ``res`` lost when it is implausible; measure the top's height with depth."""
        jump = turn = 0.0
        if predicted is not None and dt is not None:
            jump = float(np.hypot(res.pose[0] - predicted[0], res.pose[1] - predicted[1]))
            turn = abs(wrap_angle(res.pose[2] - predicted[2]))
        if res.rigid_residual_m > self.max_rigid_residual:
            res.ok, res.reason = False, (
                f'rigid residual {1e3 * res.rigid_residual_m:.2f} mm over '
                f'{1e3 * self.max_rigid_residual:.2f} mm (a repetitive texture mapped onto '
                'itself?)')
        elif dt is not None and (jump > 0.01 + self.max_speed * dt
                                 or turn > 0.1 + self.max_angular_speed * dt):
            res.ok, res.reason = False, (
                f'implausible jump from the predicted pose: {1e3 * jump:.1f} mm, '
                f'{np.degrees(turn):.1f} deg in {dt:.3f} s')
        elif depth is not None and self.polygon is not None:
            z = self._region_heights(depth, K, T_table_cam, plane_z, res.pose)
            near = np.abs(z - plane_z) < self.height_band
            frac = float(near.mean()) if len(z) else 0.0
            if len(z) < 50:   # (almost) no depth there: keep the registered height
                res.reason = f'no valid depth on the object ({len(z)} pixels)'
            elif frac < self.min_top_fraction:
                res.ok, res.reason = False, (
                    f'only {100 * frac:.0f} % of the region is at the top height '
                    f'{plane_z:.3f} m (wrong object, or hidden)')
            else:
                z_now = float(np.median(z[near]))
                res.plane_z = z_now
                if abs(z_now - plane_z) > 5e-4:   # refit on the plane where the top is now
                    table = pixels_to_plane(res.matches_proj, K, T_table_cam, z_now)
                    fin = np.all(np.isfinite(table), axis=1)
                    res.pose = fit_se2(res.src_obj[fin], table[fin])
        if not res.ok:
            res.pose = None

    def predicted_pose(self, dt=None):
        """
        Pose expected in the next frame: the last one moved on at constant velocity.

        With stamps, the velocity of the last two tracked frames is carried over ``dt`` [s];
        without, over one frame step.  The first frame after registration (or after a
        re-acquisition) has no velocity: the last pose is the prediction.
        """
        last, prev = self.last_pose, self._prev_pose
        if prev is None or (dt is not None and not self._prev_dt):
            return last    # no motion known yet (or over an unknown interval)
        f = 1.0
        if dt is not None and self._prev_dt:
            f = min(dt / self._prev_dt, 10.0)
        d = wrap_angle(last[2] - prev[2])
        return (last[0] + f * (last[0] - prev[0]), last[1] + f * (last[1] - prev[1]),
                wrap_angle(last[2] + f * d))

    def _region_heights(self, depth, K, T_table_cam, plane_z, pose, stride=3):
        """Heights [m] of the valid depth pixels of the top's region at ``pose`` (subsampled)."""
        d = np.asarray(depth, dtype=np.float32)
        h, w = d.shape
        uv = plane_to_pixels(se2_apply(pose, self.polygon), K, T_table_cam, plane_z)
        if not np.all(np.isfinite(uv)):
            return np.zeros(0)
        u0, v0 = (int(max(np.floor(c), 0)) for c in uv.min(axis=0))
        u1 = int(min(np.ceil(uv[:, 0].max()) + 1, w))
        v1 = int(min(np.ceil(uv[:, 1].max()) + 1, h))
        if u1 <= u0 or v1 <= v0:
            return np.zeros(0)
        inside = np.zeros((v1 - v0, u1 - u0), np.uint8)
        cv2.fillConvexPoly(inside, np.round(uv - [u0, v0]).astype(np.int32), 1)
        sub = d[v0:v1:stride, u0:u1:stride]
        ok = inside[::stride, ::stride].astype(bool) & (sub > 0) & np.isfinite(sub)
        vv, uu = np.nonzero(ok)
        ray_z = T_table_cam[2, :3] @ np.linalg.inv(K)
        coef = ray_z[0] * (uu * stride + u0) + ray_z[1] * (vv * stride + v0) + ray_z[2]
        return coef * sub[vv, uu] + T_table_cam[2, 3]

    def _top_box(self, depth, K, T_table_cam, plane_z, shape, stride=2):
        """
        Pixel box ``(u0, v0, u1, v1)`` of what depth sees at the top's height, or None.

        The search of the whole frame looks only there (plus ``margin_px``): the object can
        be nowhere else.  None without depth, or with too little of it at that height.
        """
        if depth is None or np.shape(depth) != tuple(shape[:2]):
            return None
        h, w = shape[:2]
        d, z = box_heights(depth, K, T_table_cam, (0, 0, w, h), stride)
        on = ((d > 0) & (np.abs(z - np.float32(plane_z)) < self.height_band)).astype(np.uint8)
        on = cv2.morphologyEx(on, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        rows, cols = np.nonzero(on)
        if len(rows) < 50:
            return None
        m = self.margin_px
        box = (int(max(cols.min() * stride - m, 0)), int(max(rows.min() * stride - m, 0)),
               int(min(cols.max() * stride + stride + m, w)),
               int(min(rows.max() * stride + stride + m, h)))
        return box if (box[2] - box[0]) >= 16 and (box[3] - box[1]) >= 16 else None

    def _detection_mask(self, depth, K, T_table_cam, plane_z, shape, roi=None):
        """Pixels whose depth is near the top plane, or has none (uint8 mask, full frame)."""
        h, w = shape[:2]
        u0, v0, u1, v1 = roi if roi is not None else (0, 0, w, h)
        d, z = box_heights(depth, K, T_table_cam, (u0, v0, u1, v1))
        ok = ~(d > 0) | (np.abs(z - np.float32(plane_z)) < self.height_band)
        out = np.zeros((h, w), np.uint8)
        out[v0:v1, u0:u1] = ok.astype(np.uint8) * 255
        return out

    def _frame_mask(self, depth, K, T_table_cam, plane_z, shape, roi):
        """:meth:`_detection_mask` of this frame's ``roi``, computed once for its searches."""
        if depth is None or np.shape(depth) != tuple(shape[:2]):
            return None
        key = (roi, plane_z)   # the cache is emptied at the start of each frame
        if self._mask_cache[0] != key:
            self._mask_cache = (key, self._detection_mask(depth, K, T_table_cam, plane_z,
                                                          shape, roi))
        return self._mask_cache[1]

    def _track_in(self, gray, K, T_table_cam, plane_z, roi, depth=None, full=False):
        """
        SIFT in ``roi``, matched to the reference, a robust homography, then the finish.

        ``full``: the paper's SIFT at full resolution with every keypoint and classic RANSAC,
        against the reference made the same way (``ref_full``).
        """
        mask = self._frame_mask(depth, K, T_table_cam, plane_z, gray.shape, roi)
        if full:
            ref, method = self.ref_full, cv2.RANSAC
            uv, desc = self._detect(gray, roi, mask, self.sift_full, scale=1.0)
        else:
            ref, method = self.ref, self._method
            uv, desc = self._detect(gray, roi, mask)
        if desc is None or len(uv) < 2:
            return TrackResult(False, reason='no features in the frame', roi=roi)
        pairs = self.matcher.knnMatch(ref['desc'], desc, k=2)
        good = [p[0] for p in pairs if len(p) == 2 and p[0].distance < self.ratio * p[1].distance]
        good.sort(key=lambda m: m.distance)   # best first, as PROSAC-style samplers want
        if len(good) < self.min_inliers:
            return TrackResult(False, reason=f'{len(good)} matches pass the ratio test', roi=roi)
        src = ref['uv'][[m.queryIdx for m in good]]
        dst = uv[[m.trainIdx for m in good]]
        H, inl = cv2.findHomography(src, dst, method, self.ransac_reproj_px,
                                    maxIters=self.ransac_max_iters,
                                    confidence=self.ransac_confidence)
        if H is None:
            return TrackResult(False, reason='no homography', roi=roi)
        inl = inl.ravel().astype(bool)
        proj = cv2.perspectiveTransform(src[inl][None], H)[0]
        rms = float(np.sqrt(np.mean(np.sum((proj - dst[inl]) ** 2, axis=1))))
        n_in, ratio = int(inl.sum()), float(inl.mean())
        res = TrackResult(False, None, H, n_in, ratio, rms, roi=roi, matches=dst[inl])
        if n_in < self.min_inliers or ratio < self.min_inlier_ratio or rms > self.max_rms_px:
            res.reason = (f'track lost: {n_in} inliers, ratio {ratio:.2f}, '
                          f'rms {rms:.2f} px')
            return res
        src_obj = ref['obj'][np.array([m.queryIdx for m in good])[inl]]
        if full:
            res.method = 'sift_full'
        self._posed(res, src_obj, proj, K, T_table_cam, plane_z)
        if not self.refine or self._densify(res, gray, K, T_table_cam, plane_z, roi, mask,
                                            consensus=True):
            return res
        # Dense alignment off, or SIFT's pose outside its reach: LK on corners first.
        fine = self._refine(gray, H, roi, mask)
        if fine is not None:
            # The pose from the corners where LK put them (3 DOF fitted to the measurements),
            # not from the 8-DOF homography's smoothing of them.
            sparse = dataclasses.replace(res)
            H, src_obj, _, res.inliers, res.rms_px, res.matches, _ = fine
            res.homography = H
            res.method += '+lk'
            rigid = res.rigid_residual_m
            self._posed(res, src_obj, res.matches, K, T_table_cam, plane_z)
            res.rigid_residual_m = max(rigid, res.rigid_residual_m)
            self._densify(res, gray, K, T_table_cam, plane_z, roi, mask, consensus=True)
            if full and self.dense and not res.agreement > 0.0:
                return sparse   # LK unconfirmed: the paper's own SIFT pose stands
        return res

    @staticmethod
    def _posed(res, src_obj, proj, K, T_table_cam, plane_z):
        """Fill ``res`` with the pose that carries ``src_obj`` onto ``proj`` on the top plane."""
        table = pixels_to_plane(proj, K, T_table_cam, plane_z)
        fin = np.all(np.isfinite(table), axis=1)
        res.pose = fit_se2(src_obj[fin], table[fin])
        res.rigid_residual_m = rigid_residual(src_obj[fin], table[fin], res.pose)
        res.plane_z = plane_z
        res.src_obj, res.matches_proj = src_obj, proj
        res.ok = True
        return res

    def _track_predicted(self, gray, K, T_table_cam, plane_z, roi, depth, predicted):
        """
        Align the reference at the predicted pose by LK alone, without SIFT.

        Cheaper than SIFT, and under heavy occlusion, when the frame's few SIFT matches fail
        the ratio test, the visible corners still align: the homography of ``predicted``
        starts a pyramidal LK
        (``PREDICTED_LEVELS`` levels, flows up to ``max_flow_px``), then dense alignment.
        Without SIFT's consensus the result must also hold a share of the corners it tried
        (``PREDICTED_MIN_HELD``) and look like the reference where it is put
        (:meth:`_densify`, or without dense alignment :meth:`_agreement`, at least
        ``min_agreement``).  A wrong object or a bad prediction fails one of them.
        """
        ref = self.ref
        mask = self._frame_mask(depth, K, T_table_cam, plane_z, gray.shape, roi)
        px = plane_to_pixels(se2_apply(predicted, ref['corners_obj']), K, T_table_cam, plane_z)
        lost = TrackResult(False, roi=roi, method='predicted')
        if len(px) < 4 or not np.all(np.isfinite(px)):
            lost.reason = 'the predicted pose is not in view'
            return lost
        H0, _ = cv2.findHomography(ref['corners'], px, 0)
        fine = None if H0 is None else self._refine(gray, H0, roi, mask,
                                                    levels=PREDICTED_LEVELS,
                                                    max_flow=self.max_flow_px)
        if fine is None:
            lost.reason = 'too few corners align at the predicted pose'
            return lost
        H, src_obj, _, n_in, rms, matches, used = fine
        held = n_in / max(used, 1)
        lost.homography, lost.inliers, lost.rms_px, lost.matches = H, n_in, rms, matches
        lost.inlier_ratio = held
        if held < PREDICTED_MIN_HELD or rms > self.max_rms_px:
            lost.reason = (f'predicted alignment rejected: {n_in} of {used} corners held, '
                           f'rms {rms:.2f} px')
            return lost
        self._posed(lost, src_obj, matches, K, T_table_cam, plane_z)
        if self.dense:
            held_dense = self._densify(lost, gray, K, T_table_cam, plane_z, roi, mask)
        else:
            lost.agreement = self._agreement(lost.pose, gray, K, T_table_cam, plane_z, roi,
                                             mask)
            held_dense = lost.agreement >= self.min_agreement
        if not held_dense:
            agree = lost.agreement if lost.agreement == lost.agreement else 0.0
            lost.ok, lost.pose = False, None
            lost.reason = (f'predicted alignment rejected: {n_in} of {used} corners held, but '
                           f'the top agrees with the reference in {100 * agree:.0f} % of its '
                           f'cells (at least {100 * self.min_agreement:.0f} %), or the dense '
                           'alignment moved it too far')
        return lost

    def _edge_mask(self, mask, box):
        """``mask`` eroded in ``box`` (zero elsewhere): off a finger's blurred edge too."""
        if mask is None or box is None:
            return mask
        u0, v0, u1, v1 = box
        near = np.zeros_like(mask)
        near[v0:v1, u0:u1] = cv2.erode(mask[v0:v1, u0:u1], DENSE_EDGE_KERNEL)
        return near

    def _align(self, pose, gray, K, T_table_cam, plane_z, roi, mask, iterations=15):
        """:func:`align_se2` of the dense samples from ``pose``, off the fingers' edges."""
        box = self.predicted_roi(pose, K, T_table_cam, plane_z, gray.shape) or roi
        return align_se2(gray, *self.ref['dense'], pose, K, T_table_cam, plane_z, box,
                         self._edge_mask(mask, box), iterations=iterations,
                         level=self.dense_level)

    def _agreement(self, pose, gray, K, T_table_cam, plane_z, roi, mask):
        """Share of the top's cells that look like the reference at ``pose`` (no alignment)."""
        d = self._align(pose, gray, K, T_table_cam, plane_z, roi, mask, iterations=0)
        return 0.0 if d is None else d['agree']

    def _densify(self, res, gray, K, T_table_cam, plane_z, roi, mask, consensus=False):
        """
        Finish ``res`` by dense alignment (:func:`align_se2`) from its pose; True if it held.

        The dense pose replaces the sparse one when it stays within ``DENSE_MAX_MOVE`` of it
        and at least ``min_agreement`` of the top's cells agree with the reference there
        (:func:`cell_agreement`); a pose with SIFT's ``consensus`` (its inliers already say
        the object is there) needs only to agree and correlate with the reference no worse
        than the sparse pose does, so heavy noise or blur, which lowers every cell's
        correlation, does not leave it at the coarse SIFT pose.  Otherwise the sparse pose
        stands.  The rigid residual stays the sparse fit's (the repetitive-texture check).
        """
        if not self.dense:
            return False
        d = self._align(res.pose, gray, K, T_table_cam, plane_z, roi, mask)
        if d is None:
            return False
        res.agreement = d['agree']
        moved = float(np.hypot(d['pose'][0] - res.pose[0], d['pose'][1] - res.pose[1]))
        turn = abs(wrap_angle(d['pose'][2] - res.pose[2]))
        if moved > DENSE_MAX_MOVE[0] or turn > DENSE_MAX_MOVE[1]:
            return False
        if d['agree'] < self.min_agreement:
            if not consensus:
                return False
            d0 = self._align(res.pose, gray, K, T_table_cam, plane_z, roi, mask, iterations=0)
            if d0 is None or not 0.0 < d['agree'] >= d0['agree'] or d['ncc'] < d0['ncc']:
                return False
        res.pose, res.ncc = d['pose'], d['ncc']
        step = max(1, len(d['obj']) // 300)
        res.src_obj, res.matches_proj = d['obj'][::step], d['uv'][::step]
        res.method += '+dense'
        return True

    def _refine(self, gray, H, roi, mask=None, levels=None, max_flow=4.0):
        """
        Refine ``H`` by Lucas-Kanade at full resolution; ``None`` when too few corners hold.

        ``refine_passes`` times: the reference is warped by the current homography and the
        corners are aligned by LK (``levels`` pyramid levels, default ``refine_levels``; a
        corner that moves more than ``max_flow`` px is dropped), the homography refitted to
        them.  A second pass starts sub-pixel close and converges where the first one, from
        SIFT's pixel or so, stops short.  ``mask`` (uint8, full frame) marks the pixels depth
        puts on the top plane: a corner whose window reaches a finger (or anything else off
        the plane) is not used, neither for the gain and bias nor for the flow.  Returns
        ``(H, obj (k, 2), frame pixels (k, 2), inliers, rms_px, frame pixels, used)``,
        ``used`` the corners in view and on the top.
        """
        fine = None
        for k in range(max(self.refine_passes, 1)):
            step = self._lk_pass(gray, H if fine is None else fine[0], roi, mask,
                                 self.refine_levels if (levels is None or k) else levels,
                                 max_flow if k == 0 else 4.0)
            if step is None:
                break
            fine = step
        return fine

    def _lk_pass(self, gray, H, roi, mask, levels, max_flow):
        ref = self.ref
        if len(ref['corners']) < self.min_inliers:
            return None
        h, w = gray.shape[:2]
        u0, v0, u1, v1 = roi if roi is not None else (0, 0, w, h)
        shift = np.array([[1.0, 0.0, -u0], [0.0, 1.0, -v0], [0.0, 0.0, 1.0]])
        pred = cv2.perspectiveTransform(ref['corners'][None], shift @ H)[0]
        inside = ((pred[:, 0] >= 0) & (pred[:, 1] >= 0) & (pred[:, 0] < u1 - u0)
                  & (pred[:, 1] < v1 - v0))
        p = np.round(pred).astype(int)
        p[:, 0] = np.clip(p[:, 0], 0, u1 - u0 - 1)
        p[:, 1] = np.clip(p[:, 1], 0, v1 - v0 - 1)
        if mask is not None:
            k = 2 * (self.refine_window // 2) + 1
            on_top = cv2.erode(mask[v0:v1, u0:u1], np.ones((k, k), np.uint8))
            inside &= on_top[p[:, 1], p[:, 0]] > 0
        used = int(inside.sum())
        if used < self.min_inliers:
            return None
        frame = gray[v0:v1, u0:u1]
        warped = cv2.warpPerspective(ref['gray'], shift @ H, (u1 - u0, v1 - v0),
                                     flags=cv2.INTER_LINEAR)
        # Match gain and bias: robust line through the intensities at the predicted corners.
        p = p[inside]
        a = np.sort(warped[p[:, 1], p[:, 0]].astype(float))
        b = np.sort(frame[p[:, 1], p[:, 0]].astype(float))
        lo, hi = len(a) // 10, len(a) - 1 - len(a) // 10
        qa, qb = (a[lo], a[hi]), (b[lo], b[hi])
        gain = (qb[1] - qb[0]) / max(qa[1] - qa[0], 1.0)
        warped = cv2.convertScaleAbs(warped, alpha=gain, beta=qb[0] - gain * qa[0])
        pts = pred[inside].astype(np.float32).reshape(-1, 1, 2)
        win = (self.refine_window, self.refine_window)
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 0.01)
        nxt, status, err = cv2.calcOpticalFlowPyrLK(warped, frame, pts, pts.copy(), winSize=win,
                                                    maxLevel=levels, criteria=crit,
                                                    flags=cv2.OPTFLOW_USE_INITIAL_FLOW)
        ok = status.ravel() == 1
        ok &= np.linalg.norm(nxt.reshape(-1, 2) - pts.reshape(-1, 2), axis=1) < max_flow
        if ok.sum() < self.min_inliers:
            return None
        src = ref['corners'][inside][ok]
        dst = nxt.reshape(-1, 2)[ok] + [u0, v0]
        Hf, inl = cv2.findHomography(src, dst, self._method, 1.0,
                                     maxIters=self.ransac_max_iters,
                                     confidence=self.ransac_confidence)
        if Hf is None:
            return None
        inl = inl.ravel().astype(bool)
        if inl.sum() < self.min_inliers:
            return None
        proj = cv2.perspectiveTransform(src[inl][None], Hf)[0]
        rms = float(np.sqrt(np.mean(np.sum((proj - dst[inl]) ** 2, axis=1))))
        obj = ref['corners_obj'][inside][ok][inl]
        return Hf, obj, proj, int(inl.sum()), rms, dst[inl], used


def feature_spread(points, polygon):
    """
    RMS distance of ``points`` ``(n, 2)`` from their centroid over the ``polygon``'s own.

    The polygon's RMS radius is that of its area about its centroid (a 160 x 120 mm box:
    57.7 mm); 1 for features spread evenly over it, 0 for features in one spot.

    >>> box = np.array([[0.08, -0.06], [0.08, 0.06], [-0.08, 0.06], [-0.08, -0.06]])
    >>> g = np.stack(np.meshgrid(np.linspace(-0.075, 0.075, 16),
    ...                          np.linspace(-0.055, 0.055, 12)), -1).reshape(-1, 2)
    >>> round(feature_spread(g, box), 2), round(feature_spread(0.125 * g + 0.03, box), 2)
    (1.0, 0.12)
    """
    pts = np.asarray(points, float).reshape(-1, 2)
    if len(pts) < 2:
        return 0.0
    r_poly = polygon_rms_radius(polygon)
    r_pts = np.sqrt(np.mean(np.sum((pts - pts.mean(axis=0)) ** 2, axis=1)))
    return float(r_pts / r_poly)


def _gray(image):
    img = np.asarray(image)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    return img


def register_reference(tracker, image, depth, K, T_table_cam, polygon, pose, stamp=None):
    """
    Register ``tracker`` on the object's top as the ``pose_tracker`` node does; return its height.

    The top's height [m] is the median depth height of the footprint seen at table level, then
    at that height; the region is the footprint less what depth puts off that plane (fingers,
    with a noise-scaled tolerance).  Raises ``ValueError`` when nothing trackable is there.
    """
    shape = np.shape(depth)
    poly = np.asarray(polygon, dtype=float).reshape(-1, 2)
    z = top_plane_height(depth, object_mask(poly, pose, K, T_table_cam, 0.0, shape), K,
                         T_table_cam)
    mask = object_mask(poly, pose, K, T_table_cam, z, shape)
    z = top_plane_height(depth, mask, K, T_table_cam)
    near = near_plane_mask(depth, K, T_table_cam, z, region=mask)
    tracker.register(image, mask & near, K, T_table_cam, z, pose, polygon=poly, stamp=stamp)
    return z


def reacquire_reference(tracker, image, depth, K, T_table_cam, polygon, prior, plane_z,
                        stamp=None, search=0.15):
    """
    Register ``tracker`` from this view where depth finds the footprint; ``(pose, info)``.

    For an object lost between pushes, when a reference made from another height or wrist
    turn no longer matches (a sliver's top seen from the push height): the top is at
    ``plane_z`` [m] (the height registered first); its pose is the footprint's fit to what
    depth sees at that height within ``search`` [m] of the ``prior`` pose ``(3,)`` (the last
    tracked one), by :func:`~tecpush_ros.core.camera.locate_footprint` (of a symmetric
    footprint's turns, the one nearest the prior's); the reference is made there as
    :func:`register_reference` makes it, on ``tracker`` (a new one: on failure the caller
    keeps the old).  ``info`` has the fit's figures and the registration's.  The poses after
    it are in the fit's frame, a few tenths of a millimetre and degree from the first.
    Raises ``ValueError`` when the footprint is not found or its top cannot be tracked.
    """
    poly = np.asarray(polygon, dtype=float).reshape(-1, 2)
    pose, info = locate_footprint(depth, K, T_table_cam, poly, plane_z, prior, search=search)
    shape = np.shape(depth)
    mask = object_mask(poly, pose, K, T_table_cam, plane_z, shape)
    near = near_plane_mask(depth, K, T_table_cam, plane_z, region=mask)
    tracker.register(image, mask & near, K, T_table_cam, plane_z, tuple(pose), polygon=poly,
                     stamp=stamp)
    return pose, {**info, **tracker.registration,
                  'pose': [round(float(v), 5) for v in pose]}


def reacquired_summary(info):
    """
    One line of what :func:`reacquire_reference` found (its ``info``, or the node's answer).

    >>> reacquired_summary({'pose': [0.5, 0.01, 0.2], 'inlier_fraction': 0.97, 'rms_mm': 0.2,
    ...                     'keypoints': 61})
    'at [0.5, 0.01, 0.2] by depth (0.97 of the outline within 1 mm, 0.2 mm rms), 61 keypoints'
    """
    return (f'at {info.get("pose")} by depth ({info.get("inlier_fraction")} of the outline '
            f'within {LOCATE_INLIER_M * 1e3:.0f} mm, {info.get("rms_mm")} mm rms), '
            f'{info.get("keypoints")} keypoints')
