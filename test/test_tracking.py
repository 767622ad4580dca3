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
from tecpush_ros.core.geometry import wrap_angle
from tecpush_ros.core.tracking import (fit_se2, intrinsics, object_mask, pixels_to_plane,
                                       PlanarTracker, plane_to_pixels, render_plane,
                                       top_plane_height)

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
    for pose in [(0.51, -0.005, 0.1), (0.49, 0.01, -0.3), (0.52, 0.02, 0.6)]:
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
