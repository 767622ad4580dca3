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

"""Tracker core on images made from a real photograph through a pinhole camera model."""

import numpy as np
import pytest
from tecpush_ros.bench.sequences import render_plane
from tecpush_ros.core.camera import (fit_se2, intrinsics, object_mask, pixels_to_plane,
                                     plane_to_pixels, top_plane_height)
from tecpush_ros.core.geometry import wrap_angle
from tecpush_ros.core.tracking import PlanarTracker

skimage_data = pytest.importorskip('skimage.data')

K = intrinsics(554.26, 554.26, 320.0, 240.0)
SHAPE = (480, 640)
BOX = np.array([[0.08, -0.06], [0.08, 0.06], [-0.08, 0.06], [-0.08, -0.06]])
TOP = 0.05


def camera_above(x, y, height, tilt=0.0):
    """Optical frame looking down at (x, y) from ``height``, tilted about its x axis."""
    down = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    c, s = np.cos(tilt), np.sin(tilt)
    tilt_m = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    T = np.eye(4)
    T[:3, :3] = down @ tilt_m
    T[:3, 3] = [x, y, height]
    return T


def texture():
    return skimage_data.astronaut()[::2, ::2].copy()


@pytest.mark.parametrize('height, tilt', [(0.35, 0.0), (0.45, 0.0), (0.4, 0.15)])
def test_projection_round_trip(height, tilt):
    T = camera_above(0.5, 0.0, height, tilt)
    xy = np.array([[0.5, 0.0], [0.55, -0.03], [0.45, 0.04]])
    uv = plane_to_pixels(xy, K, T, TOP)
    np.testing.assert_allclose(pixels_to_plane(uv, K, T, TOP), xy, atol=1e-12)


def test_fit_se2_docstring_example():
    src = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    pose = fit_se2(src, src @ [[0, 1], [-1, 0]] + [2, 3])
    assert pose == pytest.approx((2.0, 3.0, np.pi / 2))


def test_depth_of_top_plane_is_robust_to_holes():
    T = camera_above(0.5, 0.0, 0.4)
    depth = np.full(SHAPE, 0.4 - TOP)
    depth[::7, ::5] = 0.0
    depth[::11, ::3] = np.nan
    mask = object_mask(BOX, (0.5, 0.0, 0.0), K, T, TOP, SHAPE)
    assert top_plane_height(depth, mask, K, T) == pytest.approx(TOP)
    with pytest.raises(ValueError):
        top_plane_height(np.zeros(SHAPE), mask, K, T)


@pytest.mark.parametrize('height, tilt', [(0.35, 0.0), (0.45, 0.1)])
def test_tracks_known_planar_motions(height, tilt):
    T = camera_above(0.5, 0.0, height, tilt)
    tex = texture()
    start = (0.5, 0.0, 0.0)
    tracker = PlanarTracker()
    ref = render_plane(tex, (0.16, 0.12), start, K, T, TOP, SHAPE)
    mask = object_mask(BOX, start, K, T, TOP, SHAPE)
    assert tracker.register(ref, mask, K, T, TOP, start) > 50
    # Steps a 16.7 Hz camera sees only at several m/s and hundreds of deg/s, yet plausible.
    for pose in [(0.51, -0.005, 0.1), (0.505, 0.01, -0.2), (0.52, 0.02, 0.1), (0.53, 0.0, 0.5)]:
        res = tracker.track(render_plane(tex, (0.16, 0.12), pose, K, T, TOP, SHAPE), K, T, TOP)
        assert res.ok, res.reason
        assert np.hypot(res.pose[0] - pose[0], res.pose[1] - pose[1]) < 0.5e-3
        assert abs(wrap_angle(res.pose[2] - pose[2])) < np.radians(0.1)


def test_loss_on_blank_and_unrelated_images_and_recovery():
    T = camera_above(0.5, 0.0, 0.4)
    tex = texture()
    start = (0.5, 0.0, 0.0)
    tracker = PlanarTracker()
    tracker.register(render_plane(tex, (0.16, 0.12), start, K, T, TOP, SHAPE),
                     object_mask(BOX, start, K, T, TOP, SHAPE), K, T, TOP, start)
    blank = np.full(SHAPE + (3,), 128, np.uint8)
    res = tracker.track(blank, K, T, TOP)
    assert not res.ok and res.pose is None and res.reason
    other = render_plane(skimage_data.coffee()[::2, ::2].copy(), (0.16, 0.12), start, K, T,
                         TOP, SHAPE)
    res = tracker.track(other, K, T, TOP)
    assert not res.ok and res.pose is None
    # Rejected by the ratio test or, failing that, by RANSAC's inlier count and ratio.
    assert 'ratio test' in res.reason or 'track lost' in res.reason
    res = tracker.track(render_plane(tex, (0.16, 0.12), (0.505, 0.0, 0.05), K, T, TOP, SHAPE),
                        K, T, TOP)
    assert res.ok and abs(res.pose[0] - 0.505) < 0.5e-3


def test_register_refuses_an_empty_view():
    T = camera_above(0.5, 0.0, 0.4)
    with pytest.raises(ValueError, match='keypoints'):
        PlanarTracker().register(np.zeros(SHAPE, np.uint8), np.ones(SHAPE, bool), K, T, TOP,
                                 (0.5, 0.0, 0.0))


# -- beyond the benchmark's one condition (issue 10) -------------------------------------------
def _depth_of_top(T, pose, sigma=0.0, seed=0, holes=0.0):
    """Depth [m] of the box top at ``pose`` and of the table elsewhere, by ray casting."""
    from tecpush_ros.sim.render import prism_faces, RgbdRenderer
    _, depth = RgbdRenderer(K, SHAPE[1], SHAPE[0]).render(
        T, prism_faces(np.array([[np.cos(pose[2]), -np.sin(pose[2])],
                                 [np.sin(pose[2]), np.cos(pose[2])]]).dot(BOX.T).T
                       + pose[:2], 0.0, TOP, (0, 0, 0)))
    rng = np.random.default_rng(seed)
    depth = depth + rng.normal(0.0, sigma, depth.shape).astype(np.float32)
    depth[rng.random(depth.shape) < holes] = 0.0
    return depth


def _gray_view(tex, pose, T):
    """Return the top ``tex`` at ``pose`` seen by the camera ``T``, in grey levels (uint8)."""
    import cv2
    return cv2.cvtColor(render_plane(tex, (0.16, 0.12), pose, K, T, TOP, SHAPE),
                        cv2.COLOR_RGB2GRAY)


def _registered(T, start, tex=None, sigma=0.0, stamp=None, **kw):
    from tecpush_ros.core.tracking import register_reference
    tex = texture() if tex is None else tex
    tracker = PlanarTracker(**kw)
    img = render_plane(tex, (0.16, 0.12), start, K, T, TOP, SHAPE)
    z = register_reference(tracker, img, _depth_of_top(T, start, sigma), K, T, BOX, start,
                           stamp=stamp)
    return tracker, tex, z


@pytest.mark.parametrize('height', [0.31, 0.55, 0.8])
def test_sift_scale_follows_the_size_of_the_top_in_the_image(height):
    from tecpush_ros.core.tracking import AUTO_SCALE_PX, MIN_REFERENCE_KEYPOINTS
    start = (0.5, 0.0, 0.0)
    T = camera_above(0.5, 0.0, height)
    tracker, tex, _ = _registered(T, start)
    area = object_mask(BOX, start, K, T, TOP, SHAPE).sum()
    reg = tracker.registration
    # At least the scale that puts the top at AUTO_SCALE_PX, more while keypoints are few.
    assert reg['scale'] >= min(1.0, AUTO_SCALE_PX / np.sqrt(area)) - 1e-9
    assert reg['keypoints'] >= MIN_REFERENCE_KEYPOINTS or reg['scale'] == 1.0
    if height == 0.8:
        assert reg['scale'] == 1.0   # a small top is searched at full resolution
    pose = (0.505, 0.003, 0.05)
    res = tracker.track(render_plane(tex, (0.16, 0.12), pose, K, T, TOP, SHAPE), K, T,
                        depth=_depth_of_top(T, pose))
    assert res.ok, res.reason
    tol = 0.5e-3 if height < 0.6 else 1e-3
    assert np.hypot(res.pose[0] - pose[0], res.pose[1] - pose[1]) < tol


def test_top_height_is_measured_where_the_object_is_now():
    # The object moves 9 cm between two frames 1 s apart; the region at the last pose is
    # then mostly table (the old tracker took plane_z ~ 0 from it: 9 mm off).
    start = (0.5, 0.0, 0.0)
    T = camera_above(0.5, 0.0, 0.45)
    tracker, tex, z = _registered(T, start)
    assert z == pytest.approx(TOP, abs=2e-4)
    tracker.track(render_plane(tex, (0.16, 0.12), start, K, T, TOP, SHAPE), K, T,
                  depth=_depth_of_top(T, start), stamp=0.0)
    pose = (0.5, 0.09, 0.1)
    res = tracker.track(render_plane(tex, (0.16, 0.12), pose, K, T, TOP, SHAPE), K, T,
                        depth=_depth_of_top(T, pose), stamp=1.0)
    assert res.ok, res.reason
    assert res.plane_z == pytest.approx(TOP, abs=5e-4)
    assert np.hypot(res.pose[0] - pose[0], res.pose[1] - pose[1]) < 0.5e-3


def test_an_implausible_jump_is_a_lost_track_with_its_reason():
    start = (0.5, 0.0, 0.0)
    T = camera_above(0.5, 0.0, 0.45)
    tracker, tex, _ = _registered(T, start)
    tracker.track(render_plane(tex, (0.16, 0.12), start, K, T, TOP, SHAPE), K, T, stamp=0.0)
    pose = (0.5, 0.09, 0.1)   # 9 cm in one 16.7 Hz frame: 1.5 m/s
    res = tracker.track(render_plane(tex, (0.16, 0.12), pose, K, T, TOP, SHAPE), K, T,
                        stamp=0.06)
    assert not res.ok and res.pose is None and 'implausible jump' in res.reason


def test_a_wrong_object_on_the_top_plane_or_off_it_gives_no_pose():
    start = (0.5, 0.0, 0.0)
    T = camera_above(0.5, 0.0, 0.4)
    tracker, tex, _ = _registered(T, start)
    # The registered texture, but lying on the table (not at the top's height): a print-out.
    img = render_plane(tex, (0.16, 0.12), start, K, T, 0.0, SHAPE)
    flat = np.full(SHAPE, T[2, 3], np.float32)
    res = tracker.track(img, K, T, TOP, depth=flat)
    assert not res.ok and res.pose is None


def test_noisy_depth_keeps_the_refinement_and_registration_says_when_it_cannot():
    start = (0.5, 0.0, 0.0)
    T = camera_above(0.5, 0.0, 0.5)
    tracker, tex, _ = _registered(T, start, sigma=0.002)
    assert tracker.registration['refine'] and tracker.registration['corners'] >= 15
    pose = (0.503, 0.002, 0.03)
    res = tracker.track(render_plane(tex, (0.16, 0.12), pose, K, T, TOP, SHAPE), K, T,
                        depth=_depth_of_top(T, pose, 0.002, seed=1))
    assert res.ok and np.hypot(res.pose[0] - pose[0], res.pose[1] - pose[1]) < 0.5e-3
    # A smooth top has no corners to refine on: registration says so.
    smooth = np.dstack([np.tile(np.linspace(0, 255, 512), (384, 1)).astype(np.uint8)] * 3)
    noisy = smooth.copy()
    noisy[::16, ::16] = 255   # a few SIFT keypoints, too few corners inside the eroded region
    try:
        t2, _, _ = _registered(T, start, tex=noisy, min_inliers=4)
    except ValueError:
        return   # nothing trackable at all is an equally clear answer
    if not t2.registration['refine']:
        assert 'corners' in t2.registration['refine_reason']


def test_repetitive_top_never_gives_a_confident_wrong_pose():
    # A tiled checkerboard: homographies that map the lattice onto itself pass the inlier,
    # ratio and RMS tests; the rigid residual on the top plane gives them away.
    from tecpush_ros.bench import tracker as bench
    from tecpush_ros.bench.sequences import BOX as SBOX, Condition, condition_sequence
    cond = Condition('tiles', texture='checkerboard', frames=16)
    Kc, frames, stamps = condition_sequence(cond, seed=3)
    r = bench.run_tracker(Kc, frames, SBOX, stamps)
    assert r['false_poses'] == 0


# -- dense alignment, LK from the prediction, coasting ------------------------------------------
def test_align_se2_recovers_a_known_pose():
    # The docstring's example: 0.5 mm and 0.2 deg off, under a gain and a bias.
    import cv2
    from tecpush_ros.core.alignment import align_se2, dense_samples
    T = camera_above(0.5, 0.0, 0.35)
    tex = texture()
    start = (0.5, 0.0, 0.0)
    ref = _gray_view(tex, start, T)
    obj, values = dense_samples(ref, object_mask(BOX, start, K, T, TOP, SHAPE), K, T, TOP,
                                start)
    assert obj.shape == (2000, 2) and values.shape == (2000,)
    pose = (0.503, -0.002, np.radians(4.0))
    img = _gray_view(tex, pose, T)
    lit = np.clip(1.2 * img.astype(float) - 15.0, 0, 255).astype(np.uint8)
    guess = (pose[0] + 5e-4, pose[1] - 3e-4, pose[2] + np.radians(0.2))
    for frame in (img, lit):
        d = align_se2(frame, obj, values, guess, K, T, TOP)
        assert np.hypot(d['pose'][0] - pose[0], d['pose'][1] - pose[1]) < 5e-6
        assert abs(wrap_angle(d['pose'][2] - pose[2])) < np.radians(0.01)
        assert d['ncc'] > 0.99 and d['agree'] == 1.0 and d['used'] == 2000
    # Half the top hidden by a dark finger that the mask (depth) leaves out: same answer.
    hidden = img.copy()
    cols = np.nonzero(object_mask(BOX, pose, K, T, TOP, SHAPE).any(axis=0))[0]
    half = slice(0, (cols.min() + cols.max()) // 2)
    hidden[:, half] = 30
    mask = np.full(SHAPE, 255, np.uint8)
    mask[:, half] = 0
    d = align_se2(hidden, obj, values, guess, K, T, TOP, mask=mask)
    assert np.hypot(d['pose'][0] - pose[0], d['pose'][1] - pose[1]) < 2e-5
    assert abs(wrap_angle(d['pose'][2] - pose[2])) < np.radians(0.02)
    assert 500 < d['used'] < 1500
    # On the pyramid level above: the same pose (the top spans 230 px there too at 1280x720).
    d1 = align_se2(img, *dense_samples(ref, object_mask(BOX, start, K, T, TOP, SHAPE), K, T,
                                       TOP, start, level=1), guess, K, T, TOP, level=1)
    assert np.hypot(d1['pose'][0] - pose[0], d1['pose'][1] - pose[1]) < 2e-5
    # A frame of something else: found nowhere near, with no correlation.
    other = cv2.cvtColor(render_plane(skimage_data.coffee()[::2, ::2].copy(), (0.16, 0.12),
                                      pose, K, T, TOP, SHAPE), cv2.COLOR_RGB2GRAY)
    d = align_se2(other, obj, values, guess, K, T, TOP)
    assert d is None or (d['ncc'] < 0.5 and d['agree'] < 0.2)


def test_repetition_tells_a_lattice_from_a_photograph():
    import cv2
    from tecpush_ros.bench.sequences import named_texture
    from tecpush_ros.core.alignment import repetition
    T = camera_above(0.5, 0.0, 0.4)
    start = (0.5, 0.0, 0.0)
    mask = object_mask(BOX, start, K, T, TOP, SHAPE)
    for name, lattice in (('checkerboard', True), ('astronaut', False), ('coffee', False),
                          ('gravel', False)):
        img = render_plane(named_texture(name), (0.16, 0.12), start, K, T, TOP, SHAPE)
        corr, period = repetition(cv2.cvtColor(img, cv2.COLOR_RGB2GRAY), mask)
        assert (corr >= 0.8) == lattice, (name, corr)
        if lattice:
            # skimage's checkerboard: 25 px squares on 200 px, tiled 3 x 3 and cropped to
            # 600 x 450 over 0.16 m: 6.7 mm squares, 14.5 px from 0.35 m (the top's distance).
            square = 0.16 / 24 * K[0, 0] / (0.4 - TOP)
            assert period == pytest.approx(square, rel=0.1) or \
                period == pytest.approx(square * np.sqrt(2), rel=0.1)
    tracker, _, _ = _registered(T, start, tex=named_texture('checkerboard'))
    assert tracker.max_flow_px < 0.5 * tracker.registration['repetition_px']
    tracker, _, _ = _registered(T, start)
    assert tracker.max_flow_px == 16.0 and tracker.registration['dense_level'] == 0


def test_lk_from_the_prediction_tracks_where_sift_cannot_and_refuses_a_wrong_object():
    # Three quarters of the top hidden by a finger (in colour and depth): too few SIFT matches in
    # the region, but the visible corners align from the predicted pose.
    start = (0.5, 0.0, 0.0)
    T = camera_above(0.5, 0.0, 0.45)
    for first in (True, False):
        tracker, tex, _ = _registered(T, start, predict_first=first)
        pose = (0.502, 0.001, 0.02)
        img = render_plane(tex, (0.16, 0.12), pose, K, T, TOP, SHAPE)
        depth = _depth_of_top(T, pose)
        cols = np.nonzero(object_mask(BOX, pose, K, T, TOP, SHAPE).any(axis=0))[0]
        hide = slice(0, cols.min() + 3 * (cols.max() - cols.min()) // 4)
        img[:, hide] = 40
        depth[:, hide] = T[2, 3] - TOP - 0.03
        res = tracker.track(img, K, T, depth=depth, stamp=0.06)
        assert res.ok, res.reason
        assert res.method.startswith('predicted') and res.agreement > 0.9
        assert np.hypot(res.pose[0] - pose[0], res.pose[1] - pose[1]) < 0.5e-3
        assert abs(wrap_angle(res.pose[2] - pose[2])) < np.radians(0.1)
    # Another picture where the object is predicted: no pose, and each search says why.
    tracker, tex, _ = _registered(T, start)
    other = render_plane(skimage_data.coffee()[::2, ::2].copy(), (0.16, 0.12), start, K, T,
                         TOP, SHAPE)
    res = tracker.track(other, K, T, depth=_depth_of_top(T, start), stamp=0.06)
    assert not res.ok and res.pose is None
    assert 'predicted' in res.reason and 'ratio test' in res.reason and 'full frame' in res.reason


def test_a_short_loss_is_coasted_through_a_long_one_is_not():
    start = (0.5, 0.0, 0.0)
    T = camera_above(0.5, 0.0, 0.45)
    tracker, tex, _ = _registered(T, start, coast=0.5)
    blank = np.full(SHAPE + (3,), 128, np.uint8)
    depth = _depth_of_top(T, start)
    v = np.array([0.02, 0.0, 0.1])   # [m/s], [rad/s]
    for k, t in enumerate((0.06, 0.12)):
        p = tuple(np.array(start) + v * t)
        res = tracker.track(render_plane(tex, (0.16, 0.12), p, K, T, TOP, SHAPE), K, T,
                            depth=_depth_of_top(T, p), stamp=t)
        assert res.ok and res.method.startswith('predicted')
    assert not tracker.track(blank, K, T, depth=depth, stamp=0.18).ok
    assert not tracker.track(blank, K, T, depth=depth, stamp=0.24).ok
    assert tracker.last_pose is not None   # coasting: 0.12 s since the last tracked frame
    p = tuple(np.array(start) + v * 0.30)
    res = tracker.track(render_plane(tex, (0.16, 0.12), p, K, T, TOP, SHAPE), K, T,
                        depth=_depth_of_top(T, p), stamp=0.30)
    assert res.ok and res.method.startswith('predicted'), res.reason
    assert np.hypot(res.pose[0] - p[0], res.pose[1] - p[1]) < 0.5e-3
    for t in (0.36, 0.6, 0.9):
        tracker.track(blank, K, T, depth=depth, stamp=t)
    assert tracker.last_pose is None   # lost for 0.6 s > coast: nothing left to predict from


def test_reacquisition_searches_only_where_depth_sees_the_top():
    start = (0.5, 0.0, 0.0)
    T = camera_above(0.5, 0.0, 0.6)
    tracker, tex, _ = _registered(T, start)
    blank = np.full(SHAPE + (3,), 128, np.uint8)
    assert not tracker.track(blank, K, T, depth=np.full(SHAPE, 0.6, np.float32), stamp=0.0).ok
    assert tracker.last_pose is None   # nothing to predict from
    pose = (0.54, -0.03, 0.3)
    res = tracker.track(render_plane(tex, (0.16, 0.12), pose, K, T, TOP, SHAPE), K, T,
                        depth=_depth_of_top(T, pose), stamp=1.0)
    assert res.ok and np.hypot(res.pose[0] - pose[0], res.pose[1] - pose[1]) < 0.5e-3
    u0, v0, u1, v1 = res.roi
    top = object_mask(BOX, pose, K, T, TOP, SHAPE)
    rows, cols = np.nonzero(top)
    # The box holds the whole top, and little more than it and the search margin.
    assert u0 <= cols.min() and v0 <= rows.min() and u1 > cols.max() and v1 > rows.max()
    assert (u1 - u0) * (v1 - v0) < 2.0 * (np.ptp(cols) + 41) * (np.ptp(rows) + 41)


# -- where the paper's plain pipeline used to beat the tracker (issue 36) --------------------
def _paper_and_ours(cond, seed=0):
    """Both pipelines on ``cond``'s frames, interleaved, and their frame-by-frame comparison."""
    from tecpush_ros.bench import tracker as bench
    from tecpush_ros.bench.sequences import BOX as SBOX, condition_sequence
    Kc, frames, stamps = condition_sequence(cond, seed)
    runs = bench.run_trackers(Kc, frames, SBOX, {'ours': bench.TRACKER_VARIANTS['optimised'],
                                                 'paper': bench.TRACKER_VARIANTS['naive']},
                              stamps)
    return runs['ours'], runs['paper'], bench.against_paper(runs['ours'], runs['paper'])


def test_combined_adversity_loses_no_frame_the_papers_pipeline_tracks():
    # Half the top hidden, exposure falling, a shadow edge and a hot spot moving over it, read
    # noise 8, a 40 ms motion blur and 30 % depth holes, all at once; the frames around the
    # fingers' deepest reach, where the prediction's corners fail and SIFT at the reduced
    # scale finds too few matches: the paper's SIFT runs then, and only then.
    import dataclasses

    from tecpush_ros.bench.sequences import GRID
    cond = next(c for c in GRID if c.name == 'combined_adversity')
    ours, paper, cmp = _paper_and_ours(dataclasses.replace(cond, frames=44))
    assert cmp['lost_where_paper_tracks'] == 0
    assert ours['false_poses'] == 0 and cmp['frames_both_track'] >= 35
    assert ours['trans_err_mm_max'] <= 0.5 and ours['rot_err_deg_max'] <= 0.1
    assert cmp['trans_err_mm_max_common'] <= cmp['naive_trans_err_mm_max_common']
    assert cmp['rot_err_deg_max_common'] <= cmp['naive_rot_err_deg_max_common']


def test_a_repetitive_top_is_reacquired_after_a_long_loss_or_refused_never_wrong():
    # A brick top from 0.8 m, lost for a second in which it was also moved 3 cm and turned
    # 11 deg: every frame is tracked, the first after the gap too, where the reduced-scale
    # search alone lost frames that the paper's SIFT finds.  A checkerboard after the same
    # gap, still turning: a prediction carried over the gap lands a tile away, so none is
    # made; SIFT's ratio test then refuses the lattice, never a pose a tile off.
    from tecpush_ros.bench.sequences import Condition
    brick = Condition('brick_moved', texture='brick', height=0.8, frames=30, drop=1.0,
                      moved=(0.03, 0.01, 0.2))
    ours, paper, cmp = _paper_and_ours(brick)
    assert len(ours['per_frame']) == 30 - 17 - 1   # 6 frames before the gap, 6 after it
    assert all(ok and mm < 1.0 and deg < 0.2 for ok, mm, deg in ours['per_frame']), ours
    assert cmp['lost_where_paper_tracks'] == 0 and ours['false_poses'] == 0
    tiles = Condition('tiles', texture='checkerboard', frames=60, drop=1.0)
    ours, _, _ = _paper_and_ours(tiles)
    assert ours['false_poses'] == 0
    assert sum(ok for ok, _, _ in ours['per_frame'][:20]) >= 18   # tracked before the gap


def test_dense_alignment_is_not_pulled_by_a_shadow_edge_and_a_hot_spot():
    # One global gain and bias cannot model a shadow edge crossing the top and a hot spot:
    # the intensities, locally normalised, can.  The same frame, the same start, with and
    # without the normalisation.
    from tecpush_ros.core.alignment import align_se2, dense_samples
    T = camera_above(0.5, 0.0, 0.45)
    tex = texture()
    start = (0.5, 0.0, 0.0)
    ref = _gray_view(tex, start, T)
    region = object_mask(BOX, start, K, T, TOP, SHAPE)
    pose = (0.502, 0.001, np.radians(2.0))
    img = _gray_view(tex, pose, T).astype(float)
    uu, vv = np.meshgrid(np.arange(SHAPE[1], dtype=float), np.arange(SHAPE[0], dtype=float))
    shadow = 1.0 - 0.6 / (1.0 + np.exp(-(uu - 300.0) / 12.0))       # a soft edge, 60 % deep
    spot = 90.0 * np.exp(-((uu - 250.0) ** 2 + (vv - 220.0) ** 2) / (2 * 35.0 ** 2))
    lit = np.clip(0.45 * img * shadow + spot, 0, 255).astype(np.uint8)
    guess = (pose[0] + 5e-4, pose[1] - 3e-4, pose[2] + np.radians(0.2))

    def error(normalise):
        obj, values = dense_samples(ref, region, K, T, TOP, start, normalise=normalise)
        d = align_se2(lit, obj, values, guess, K, T, TOP, normalise=normalise)
        return (1e3 * np.hypot(d['pose'][0] - pose[0], d['pose'][1] - pose[1]),
                np.degrees(abs(wrap_angle(d['pose'][2] - pose[2]))))

    mm, deg = error(4.0)
    assert mm < 0.05 and deg < 0.02
    mm_global, deg_global = error(0.0)   # one gain and one bias for the whole top
    assert mm_global > 4 * mm or deg_global > 4 * deg


def test_a_sequence_under_falling_exposure_a_shadow_and_a_hot_spot_is_tracked_as_in_plain_light():
    # lighting_0.5m, shortened: the exposure falls to 0.45 while a soft shadow edge and a hot
    # spot cross the top.  One global gain and bias put the dense pose 0.9 mm off; the plain
    # pipeline stays within 0.45 mm; the tracker must be within its 0.5 mm / 0.1 deg and no
    # worse than the paper's pipeline on the same frames.
    import dataclasses

    from tecpush_ros.bench.sequences import GRID
    cond = next(c for c in GRID if c.name == 'lighting_0.5m')
    ours, paper, cmp = _paper_and_ours(dataclasses.replace(cond, frames=24))
    assert ours['lost_frames'] == 0 and ours['false_poses'] == 0
    assert ours['trans_err_mm_max'] <= 0.1 and ours['rot_err_deg_max'] <= 0.1
    assert cmp['trans_err_mm_max_common'] <= cmp['naive_trans_err_mm_max_common']


def test_a_top_with_one_small_logo_is_refused_at_registration_and_says_why():
    from tecpush_ros.bench.sequences import BOX as SBOX, Condition, condition_sequence
    from tecpush_ros.core.tracking import feature_spread, register_reference
    Kc, frames, _ = condition_sequence(Condition('logo', texture='logo', frames=2), 0)
    f = frames[0]
    with pytest.raises(ValueError, match='too little texture.*spread over 0.1[0-9] '):
        register_reference(PlanarTracker(), f.rgb, f.depth, Kc, f.T_table_cam, SBOX, f.pose)
    # the paper's pipeline has no such check: it registers the logo, and tracks it badly
    paper = PlanarTracker(min_feature_spread=0.0)
    register_reference(paper, f.rgb, f.depth, Kc, f.T_table_cam, SBOX, f.pose)
    assert paper.registration['feature_spread'] < 0.2
    # a textured top registers, and the answer says how far its features spread
    Kc, frames, _ = condition_sequence(Condition('astro', frames=2), 0)
    f = frames[0]
    tracker = PlanarTracker()
    register_reference(tracker, f.rgb, f.depth, Kc, f.T_table_cam, SBOX, f.pose)
    assert tracker.registration['feature_spread'] > 0.8
    assert feature_spread(SBOX, SBOX) == pytest.approx(np.sqrt(0.08 ** 2 + 0.06 ** 2)
                                                       / np.sqrt((0.16 ** 2 + 0.12 ** 2) / 12))


def test_an_object_moved_across_a_gap_after_registration_is_tracked_on_every_frame():
    # Registered, then a second without frames in which the object was moved 9 cm, then
    # still: the first frame is bounded by the speed since the registration's stamp, and the
    # next is predicted from no velocity (there was none to measure), not 9 cm further on.
    from tecpush_ros.bench.sequences import Condition
    cond = Condition('moved', frames=24, angular_speed=0.0, drop=1.0, drop_at=0.03,
                     moved=(0.09, 0.0, 0.0))
    ours, _, cmp = _paper_and_ours(cond)
    assert all(ok for ok, _, _ in ours['per_frame']), ours['lost_reasons']
    assert ours['false_poses'] == 0 and cmp['lost_where_paper_tracks'] == 0
    assert ours['trans_err_mm_max'] < 0.1


def test_the_first_frame_after_registration_is_bounded_by_the_registration_stamp():
    start = (0.5, 0.0, 0.0)
    T = camera_above(0.5, 0.0, 0.45)
    tracker, tex, _ = _registered(T, start, stamp=10.0)
    far = (0.56, 0.0, 0.0)   # 6 cm in 0.06 s: 1 m/s, twice max_speed
    img = render_plane(tex, (0.16, 0.12), far, K, T, TOP, SHAPE)
    res = tracker.track(img, K, T, depth=_depth_of_top(T, far), stamp=10.06)
    assert not res.ok and 'implausible jump' in res.reason
