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

import numpy as np
import pytest
from tecpush_ros.core.geometry import (fixed_point, grown_polygon, line_intersection,
                                       path_around, Polygon, positive_span_2d, SE2, se2_apply,
                                       se2_compose, se2_inverse, segment_point_distance)

BOX = [[0.08, -0.06], [0.08, 0.06], [-0.08, 0.06], [-0.08, -0.06]]


def test_polygon_edges_normals_and_arc_length():
    poly = Polygon(BOX)
    assert poly.n == 4
    np.testing.assert_allclose(poly.edge_lengths, [0.12, 0.16, 0.12, 0.16])
    # edge 0 runs up the +x side: the inward normal points to -x
    np.testing.assert_allclose(poly.inward_normals[0], [-1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(poly.point_on_edge(0, 0.03), [0.08, -0.03])
    np.testing.assert_allclose(poly.centroid, [0.0, 0.0], atol=1e-12)
    assert poly.area == pytest.approx(0.16 * 0.12)
    assert poly.circumradius == pytest.approx(0.1)


def test_clockwise_polygon_is_reordered():
    poly = Polygon(BOX[::-1])
    assert poly.area > 0
    # every inward normal points towards the centroid
    mids = poly.vertices + 0.5 * poly.edge_vectors
    assert np.all(np.sum((poly.centroid - mids) * poly.inward_normals, axis=1) > 0)


@pytest.mark.parametrize('verts, text', [
    ([[0, 0], [1, 0]], 'at least 3'),
    ([[0, 0], [1, 0], [2, 0]], 'degenerate'),
    ([[0, 0], [2, 0], [1, 0.2], [1, 1], [0, 1]], 'not convex'),
    ([[0, 0], [1, 0], [np.nan, 1]], 'non-finite'),
    ([[0, 0], [0.5, 0], [1, 0], [0, 1]], 'collinear'),
])
def test_bad_polygons_are_rejected(verts, text):
    with pytest.raises(ValueError, match=text):
        Polygon(verts)


def test_signed_distance():
    poly = Polygon(BOX)
    d = poly.signed_distance([[0.0, 0.0], [0.1, 0.0], [0.11, 0.1]])
    np.testing.assert_allclose(d, [-0.06, 0.02, np.hypot(0.03, 0.04)])


def test_outward_normal_at_edges_vertices_and_inside():
    sq = Polygon([[0, 0], [1, 0], [1, 1], [0, 1]])          # the docstring's example
    np.testing.assert_allclose(sq.outward_normal_at([1.5, 0.5]), [1.0, 0.0])
    np.testing.assert_allclose(sq.outward_normal_at([2.0, 2.0]), [0.5 ** 0.5] * 2)
    poly = Polygon(BOX)       # 0.16 x 0.12 about the origin, and turned by 150 deg
    np.testing.assert_allclose(poly.outward_normal_at([0.0, -0.07]), [0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(poly.outward_normal_at([-0.02, 0.05]), [0.0, 1.0],
                               atol=1e-12)                                     # inside
    turned = poly.transformed((0.3, 0.1, np.radians(150.0)))
    c, s = np.cos(np.radians(150.0)), np.sin(np.radians(150.0))
    q = se2_apply((0.3, 0.1, np.radians(150.0)), [[0.09, 0.01]])[0]    # right of the +x edge
    np.testing.assert_allclose(turned.outward_normal_at(q), [c, s], atol=1e-12)
    with pytest.raises(ValueError, match='boundary'):
        sq.outward_normal_at([1.0, 0.5])


def test_fixed_point_docstring_example_and_round_trip():
    c = fixed_point((1.0, 1.0, np.pi / 2))
    np.testing.assert_allclose(c, [0.0, 1.0], atol=1e-12)
    disp = (0.3, -0.2, 0.7)
    c = fixed_point(disp)
    np.testing.assert_allclose(se2_apply(disp, c), c, atol=1e-12)
    assert fixed_point((0.1, 0.0, 0.0)) is None


def test_se2_compose_inverse():
    a = (0.2, -0.1, 0.5)
    b = (-0.3, 0.4, -1.2)
    ab = se2_compose(a, b)
    np.testing.assert_allclose(se2_compose(se2_inverse(a), ab), b, atol=1e-12)
    p = np.array([0.05, 0.02])
    np.testing.assert_allclose((SE2(*a) * SE2(*b)) * p, se2_apply(a, se2_apply(b, p)))
    np.testing.assert_allclose((SE2(*a).inv() * SE2(*a)).as_tuple(), (0, 0, 0), atol=1e-12)


def test_line_intersection_hand_case_and_parallel():
    x, par = line_intersection([0, 0], [1, 0], [1, -1], [0, 1])
    np.testing.assert_allclose(x, [1, 0])
    assert not par
    x, par = line_intersection([0, 0], [1, 0], [0, 1], [-1, 0])
    assert par and np.all(np.isinf(x))


def test_positive_span_hand_cases():
    c, ok = positive_span_2d([1, 0], [0, 1], [2, 3])
    np.testing.assert_allclose(c, [2, 3])
    assert ok
    _, ok = positive_span_2d([1, 0], [0, 1], [-1, 3])
    assert not ok
    c, ok = positive_span_2d([1, 0], [2, 0], [1, 0])
    assert not ok and np.all(np.isnan(c))


def test_segment_distance():
    assert segment_point_distance([0, 0], [1, 0], [0.5, 0.3]) == pytest.approx(0.3)
    assert segment_point_distance([0, 0], [1, 0], [2, 0]) == pytest.approx(1.0)


def test_a_path_around_a_polygon_keeps_its_offset_and_is_no_longer_than_either_side():
    """
    Paths around random convex polygons, checked on samples and against the two sides.

    By hand (the docstring's case): from (0.5, -0.2) below the unit square to (1.2, 0.5) on its
    right, kept 0.1 away, the path turns the corner (1, 0) through the two corners of the arc's
    circumscribed polyline, 0.1 / cos(22.5 deg) from the vertex at -67.5 and -22.5 deg.
    On random hexagons: every sample of the path is at least the offset from the polygon, the
    path is no longer than the way round either side through the grown polygon's vertices
    (walked here edge by edge), and a clear segment gives no waypoint.
    """
    sq = Polygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    r = 0.1 / np.cos(np.pi / 8)
    want = [[1 + r * np.cos(a), r * np.sin(a)] for a in np.radians([-67.5, -22.5])]
    assert np.allclose(path_around(sq, [0.5, -0.2], [1.2, 0.5], 0.1), want, atol=1e-12)
    assert path_around(sq, [0.5, 0.05], [1.2, 0.5], 0.1) is None      # start too close
    rng = np.random.default_rng(3)
    for _ in range(40):
        ang = np.sort(rng.uniform(0, 2 * np.pi, 6))
        poly = Polygon(np.stack([np.cos(ang), np.sin(ang)], axis=1) * rng.uniform(0.05, 0.1))
        off = rng.uniform(0.01, 0.04)
        a, b = (2.5 * 0.1 * np.array([np.cos(t), np.sin(t)]) for t in rng.uniform(0, 6.3, 2))
        via = path_around(poly, a, b, off)
        pts = np.vstack([a, *via, b])
        s = np.linspace(0, 1, 200)[:, None]
        samples = np.vstack([p + s * (q - p) for p, q in zip(pts[:-1], pts[1:])])
        assert poly.signed_distance(samples).min() >= off - 1e-9
        length = np.sum(np.hypot(*np.diff(pts, axis=0).T))
        g = grown_polygon(poly, off)
        ia = int(np.argmin(np.hypot(*(g - a).T)))
        ib = int(np.argmin(np.hypot(*(g - b).T)))
        for step in (1, -1):        # a to its nearest vertex, round one side, to b
            k, way = ia, float(np.hypot(*(g[ia] - a)))
            while k != ib:
                way += float(np.hypot(*(g[(k + step) % len(g)] - g[k])))
                k = (k + step) % len(g)
            assert length <= way + float(np.hypot(*(g[ib] - b))) + 1e-9
        if not len(via):
            assert np.hypot(*(b - a)) == pytest.approx(length)
