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
Planar geometry: SE(2) poses, convex polygons, lines and the positive-span test.

Conventions: SI units (metres, radians, REP 103), counter-clockwise positive angles, points as
``(..., 2)`` arrays.  Pure functions operate on numpy arrays; :class:`SE2` and :class:`Polygon`
are thin layers over them, in the manner of spatialmath-python.
"""

from dataclasses import dataclass
import math

import numpy as np

EPS = 1e-12


def cross3(a, b):
    """
    Return the cross product of 3-vectors ``(..., 3)``, broadcast.

    ``numpy.cross`` without its axis handling, whose cost dominated the selector's many small
    products.

    >>> cross3([1.0, 0.0, 0.0], [[0.0, 1.0, 0.0], [0.0, 0.0, 2.0]]).tolist()
    [[0.0, 0.0, 1.0], [0.0, -2.0, 0.0]]
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def cross2(a, b):
    """
    Return the z component of the cross product of planar vectors.

    :param a: ``(..., 2)`` array.
    :param b: ``(..., 2)`` array, broadcastable with ``a``.
    :returns: ``(...)`` array ``a_x b_y - a_y b_x``.

    >>> float(cross2([1.0, 0.0], [0.0, 2.0]))
    2.0
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def perp(v):
    """Rotate planar vectors by +90 degrees: ``(x, y) -> (-y, x)``; ``(..., 2) -> (..., 2)``."""
    v = np.asarray(v, dtype=float)
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def unit(v):
    """Normalise vectors along the last axis; zero vectors raise ``ValueError``."""
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(n < EPS):
        raise ValueError('cannot normalise a zero-length vector')
    return v / n


def rot2(theta):
    """Return the ``(..., 2, 2)`` rotation matrix of angle(s) ``theta`` [rad]."""
    theta = np.asarray(theta, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def wrap_angle(theta):
    """Wrap angles [rad] into ``[-pi, pi)``."""
    return (np.asarray(theta, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


# --------------------------------------------------------------------------------------------
# SE(2)
# --------------------------------------------------------------------------------------------

def se2_matrix(x, y, theta):
    """Return the 3x3 homogeneous matrix of the planar pose ``(x, y, theta)``."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def se2_params(matrix):
    """Return ``(x, y, theta)`` of a 3x3 homogeneous SE(2) matrix."""
    m = np.asarray(matrix, dtype=float)
    return float(m[0, 2]), float(m[1, 2]), float(np.arctan2(m[1, 0], m[0, 0]))


def se2_apply(pose, points):
    """Map ``(..., 2)`` points by the pose ``(x, y, theta)``: ``R(theta) p + t``."""
    x, y, theta = pose
    p = np.asarray(points, dtype=float)
    return p @ rot2(theta).T + np.array([x, y])


def se2_compose(a, b):
    """Compose poses ``a * b`` given as ``(x, y, theta)`` tuples."""
    return se2_params(se2_matrix(*a) @ se2_matrix(*b))


def se2_inverse(a):
    """Invert the pose ``(x, y, theta)``."""
    return se2_params(np.linalg.inv(se2_matrix(*a)))


def fixed_point(displacement, angle_eps=1e-9):
    """
    Return the rotation centre of a planar displacement, or ``None`` for a translation.

    The fixed point ``c`` of ``T = (x, y, theta)`` solves ``R(theta) c + t = c``.

    :param displacement: ``(x, y, theta)`` [m, m, rad], ``theta`` not a multiple of ``2 pi``.
    :returns: ``(2,)`` array [m], or ``None`` when ``|theta| < angle_eps`` (pure translation:
        the centre is at infinity).

    Example: a quarter turn that carries the origin to ``(1, 1)`` turns about ``(0, 1)``.

    >>> (fixed_point((1.0, 1.0, np.pi / 2)).round(6) + 0.0).tolist()
    [0.0, 1.0]
    """
    x, y, theta = (float(v) for v in displacement)
    theta = float(wrap_angle(theta))
    if abs(theta) < angle_eps:
        return None
    a = np.eye(2) - rot2(theta)
    return np.linalg.solve(a, np.array([x, y]))


@dataclass(frozen=True)
class SE2:
    """A planar pose ``(x, y, theta)``: a thin class over the ``se2_*`` functions."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def __mul__(self, other):
        """Compose with another pose, or map ``(..., 2)`` points."""
        if isinstance(other, SE2):
            return SE2(*se2_compose(self.as_tuple(), other.as_tuple()))
        return se2_apply(self.as_tuple(), other)

    def inv(self):
        """Return the inverse pose."""
        return SE2(*se2_inverse(self.as_tuple()))

    def as_tuple(self):
        """Return ``(x, y, theta)``."""
        return (self.x, self.y, self.theta)

    def matrix(self):
        """Return the 3x3 homogeneous matrix."""
        return se2_matrix(self.x, self.y, self.theta)


# --------------------------------------------------------------------------------------------
# Lines
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Line:
    """A directed line through ``point`` along the unit vector ``direction`` (both ``(2,)``)."""

    point: np.ndarray
    direction: np.ndarray

    def distance(self, points):
        """Return the unsigned distance [m] of ``(..., 2)`` points from the line."""
        return np.abs(line_point_distance(self.point, self.direction, points))


def line_point_distance(point, direction, q):
    """
    Signed distance of ``q`` from the line ``(point, direction)``, positive on the left.

    All arguments broadcast over leading axes; ``direction`` must be unit length.
    """
    return cross2(direction, np.asarray(q, dtype=float) - np.asarray(point, dtype=float))


def line_intersection(p1, d1, p2, d2, parallel_eps=1e-12):
    """
    Intersect the lines ``p1 + s d1`` and ``p2 + t d2`` (all ``(..., 2)``, broadcast).

    :returns: ``(points, parallel)``: ``(..., 2)`` intersection points (``inf`` where the
        lines are parallel) and the ``(...)`` boolean mask of parallel pairs.

    >>> x, par = line_intersection([0, 0], [1, 0], [1, -1], [0, 1])
    >>> x.tolist(), bool(par)
    ([1.0, 0.0], False)
    """
    p1, d1, p2, d2 = (np.asarray(v, dtype=float) for v in (p1, d1, p2, d2))
    den = cross2(d1, d2)
    parallel = np.abs(den) < parallel_eps
    safe = np.where(parallel, 1.0, den)
    s = cross2(p2 - p1, d2) / safe
    x = p1 + s[..., None] * d1
    x = np.where(parallel[..., None], np.inf, x)
    return x, parallel


def positive_span_2d(a, b, f, eps=1e-12):
    """
    Solve ``f = la * a + lb * b`` and tell whether both coefficients are non-negative.

    :param a: ``(..., 2)`` first spanning vector.
    :param b: ``(..., 2)`` second spanning vector.
    :param f: ``(..., 2)`` vector to span.
    :returns: ``(coeffs, spans)``: ``(..., 2)`` coefficients (``nan`` for parallel ``a``,
        ``b``) and the ``(...)`` mask of ``coeffs >= -eps`` with ``a``, ``b`` independent.

    >>> c, ok = positive_span_2d([1, 0], [0, 1], [2, 3])
    >>> c.tolist(), bool(ok)
    ([2.0, 3.0], True)
    """
    a, b, f = (np.asarray(v, dtype=float) for v in (a, b, f))
    den = cross2(a, b)
    degenerate = np.abs(den) < eps
    safe = np.where(degenerate, 1.0, den)
    la = cross2(f, b) / safe
    lb = cross2(a, f) / safe
    coeffs = np.stack([la, lb], axis=-1)
    coeffs = np.where(degenerate[..., None], np.nan, coeffs)
    scale = np.maximum(np.linalg.norm(f, axis=-1), 1.0)
    spans = ~degenerate & (la >= -eps * scale) & (lb >= -eps * scale)
    return coeffs, spans


def segment_closest_point(a, b, q):
    """Points of the segments ``a``-``b`` nearest points ``q`` (all ``(..., 2)``, broadcast)."""
    a, b, q = (np.asarray(v, dtype=float) for v in (a, b, q))
    ab = b - a
    t = np.sum((q - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), EPS)
    return a + np.clip(t, 0.0, 1.0)[..., None] * ab


def segment_point_distance(a, b, q):
    """Distance [m] of points ``q`` from the segments ``a``-``b`` (all ``(..., 2)``, broadcast)."""
    return np.linalg.norm(np.asarray(q, dtype=float) - segment_closest_point(a, b, q), axis=-1)


def circular_arc(centre, start, angle, n=50):
    """Return ``(n, 2)`` points of the arc of ``start`` turned about ``centre`` by ``angle``."""
    centre = np.asarray(centre, dtype=float)
    angles = np.linspace(0.0, float(angle), int(n))
    rel = np.asarray(start, dtype=float) - centre
    return centre + np.einsum('kij,j->ki', rot2(angles), rel)


# --------------------------------------------------------------------------------------------
# Convex polygon
# --------------------------------------------------------------------------------------------

def polygon_area(vertices):
    """Signed area [m^2] of a ``(n, 2)`` polygon; positive when counter-clockwise."""
    v = np.asarray(vertices, dtype=float)
    return 0.5 * float(np.sum(cross2(v, np.roll(v, -1, axis=0))))


def polygon_rms_radius(vertices):
    """
    RMS distance [m] of a polygon's area ``(n, 2)`` from its centroid: sqrt(J_c / A).

    A 0.16 x 0.12 m box: sqrt((0.16^2 + 0.12^2) / 12) = 57.7 mm.

    >>> round(polygon_rms_radius([[0.08, -0.06], [0.08, 0.06], [-0.08, 0.06], [-0.08, -0.06]]),
    ...       6)
    0.057735
    """
    p = np.asarray(vertices, dtype=float).reshape(-1, 2)
    q = np.roll(p, -1, axis=0)
    cr = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    area = 0.5 * cr.sum()
    c = ((p + q) * cr[:, None]).sum(axis=0) / (6.0 * area)
    j_o = (cr * (p[:, 0] ** 2 + p[:, 0] * q[:, 0] + q[:, 0] ** 2 + p[:, 1] ** 2
                 + p[:, 1] * q[:, 1] + q[:, 1] ** 2)).sum() / 12.0
    return float(np.sqrt(max(j_o - area * (c @ c), 0.0) / area))


def validate_convex_polygon(vertices, min_edge=1e-6):
    """
    Return the vertices as a counter-clockwise ``(n, 2)`` array, or raise ``ValueError``.

    Rejects fewer than three vertices, non-finite values, edges shorter than ``min_edge`` [m],
    zero area, collinear vertices and non-convex polygons, with a message that says which.
    """
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2:
        raise ValueError(f'polygon must be an (n, 2) array, got shape {v.shape}')
    if len(v) < 3:
        raise ValueError(f'polygon needs at least 3 vertices, got {len(v)}')
    if not np.all(np.isfinite(v)):
        raise ValueError('polygon has non-finite coordinates')
    area = polygon_area(v)
    scale = max(float(np.ptp(v, axis=0).max()), min_edge)
    if abs(area) < (min_edge * scale):
        raise ValueError('polygon is degenerate (zero area)')
    if area < 0:
        v = v[::-1].copy()
    edges = np.roll(v, -1, axis=0) - v
    lengths = np.linalg.norm(edges, axis=1)
    if np.any(lengths < min_edge):
        raise ValueError(f'polygon has an edge shorter than {min_edge} m')
    turns = cross2(edges, np.roll(edges, -1, axis=0)) / (lengths * np.roll(lengths, -1))
    if np.any(turns < -1e-9):
        raise ValueError('polygon is not convex')
    if np.any(turns < 1e-9):
        raise ValueError('polygon has collinear consecutive edges (merge them)')
    return v


class Polygon:
    """
    A convex polygon in its own frame, vertices counter-clockwise, metres.

    Edge ``i`` runs from vertex ``i`` to vertex ``i + 1``; its inward normal points into the
    polygon (to the left of the counter-clockwise edge direction).
    """

    def __init__(self, vertices):
        """Validate and store ``(n, 2)`` vertices (any orientation; stored CCW)."""
        self.vertices = validate_convex_polygon(vertices)
        self.n = len(self.vertices)
        self.edge_vectors = np.roll(self.vertices, -1, axis=0) - self.vertices
        self.edge_lengths = np.linalg.norm(self.edge_vectors, axis=1)
        self.edge_directions = self.edge_vectors / self.edge_lengths[:, None]
        self.inward_normals = perp(self.edge_directions)

    @property
    def area(self):
        """Area [m^2]."""
        return polygon_area(self.vertices)

    @property
    def centroid(self):
        """Area centroid ``(2,)`` [m]."""
        v = self.vertices
        w = np.roll(v, -1, axis=0)
        c = cross2(v, w)
        return np.sum((v + w) * c[:, None], axis=0) / (6.0 * self.area)

    @property
    def circumradius(self):
        """Largest distance [m] from the centroid to a vertex (the scene's length scale)."""
        return float(np.max(np.linalg.norm(self.vertices - self.centroid, axis=1)))

    def edge(self, i):
        """Return the ``(2, 2)`` end points of edge ``i``."""
        return np.stack([self.vertices[i % self.n], self.vertices[(i + 1) % self.n]])

    def point_on_edge(self, i, s):
        """Points at arc length(s) ``s`` [m] from the start of edge ``i``: ``(..., 2)``."""
        s = np.asarray(s, dtype=float)
        return self.vertices[i % self.n] + s[..., None] * self.edge_directions[i % self.n]

    def signed_distance(self, points):
        """Signed distance [m] of ``(..., 2)`` points: negative inside, exact outside."""
        q = np.asarray(points, dtype=float)[..., None, :]
        a = self.vertices
        b = a + self.edge_vectors
        d = segment_point_distance(a, b, q).min(axis=-1)
        inside = np.all(cross2(self.edge_directions, q - a) >= 0.0, axis=-1)
        return np.where(inside, -d, d)

    def outward_normal_at(self, point):
        """
        Outward unit normal ``(2,)`` of the boundary at the point nearest ``point``.

        Outside, that is the direction from the nearest boundary point to ``point``: at an edge
        the edge's outward normal, at a vertex between its two edges' normals (a finger's axis
        touching the polygon is one radius out).  Inside, the direction from ``point`` to the
        nearest boundary point.  ValueError on the boundary itself.

        Example: the unit square, a point right of its right edge and one beyond its corner.

        >>> sq = Polygon([[0, 0], [1, 0], [1, 1], [0, 1]])
        >>> sq.outward_normal_at([1.5, 0.5]).tolist()
        [1.0, 0.0]
        >>> np.round(sq.outward_normal_at([2.0, 2.0]), 4).tolist()
        [0.7071, 0.7071]
        """
        q = np.asarray(point, dtype=float)
        # one pass over the edges: the simulator calls this every step for each finger
        rel = q - self.vertices
        t = np.clip(np.sum(rel * self.edge_vectors, axis=1) / self.edge_lengths ** 2, 0.0, 1.0)
        diff = rel - t[:, None] * self.edge_vectors
        d = np.hypot(diff[:, 0], diff[:, 1])
        k = int(np.argmin(d))
        if d[k] <= EPS:
            raise ValueError(f'point {q.tolist()} is on the boundary: no normal')
        n = diff[k] / d[k]
        return -n if np.all(cross2(self.edge_directions, rel) >= 0.0) else n

    def contains(self, points):
        """Tell whether ``(..., 2)`` points are inside or on the boundary."""
        return self.signed_distance(points) <= 1e-12

    def transformed(self, pose):
        """Return the polygon mapped by the pose ``(x, y, theta)``."""
        return Polygon(se2_apply(pose, self.vertices))


def grown_polygon(polygon, offset, max_turn=math.pi / 4):
    """
    Vertices ``(k, 2)`` (CCW) of a convex polygon holding every point within ``offset`` [m].

    Each edge is moved out by ``offset``; at each vertex the arc between the moved edges is
    replaced by its circumscribed polyline, with tangents at most ``max_turn`` [rad] apart, so
    every point of the result's boundary is at least ``offset`` from ``polygon``.

    The unit square grown by 0.1: at each corner the quarter arc is circumscribed by two
    tangent lines 45 deg apart, whose corners are 0.1 / cos(22.5 deg) from the vertex.

    >>> g = grown_polygon(Polygon([[0, 0], [1, 0], [1, 1], [0, 1]]), 0.1)
    >>> len(g), round(float(np.linalg.norm(g[0])), 6), round(0.1 / math.cos(math.pi / 8), 6)
    (8, 0.108239, 0.108239)
    >>> bool(np.all(Polygon(g).signed_distance(np.array([[0.5, 0.0], [1.0, 1.0]])) < -0.0999))
    True
    """
    out = -polygon.inward_normals
    pts = []
    for i in range(polygon.n):
        a0 = np.arctan2(out[i - 1, 1], out[i - 1, 0])
        turn = wrap_angle(np.arctan2(out[i, 1], out[i, 0]) - a0)
        k = max(1, math.ceil(turn / max_turn - 1e-9))
        radius = offset / math.cos(0.5 * turn / k)
        ang = a0 + (np.arange(k) + 0.5) * turn / k
        pts.append(polygon.vertices[i] + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1))
    return np.vstack(pts)


def _enters(vertices, a, b, eps=1e-9):
    """Whether the segment ``a``-``b`` passes through the interior of a CCW convex polygon."""
    d = np.asarray(b, float) - a
    t0, t1 = 0.0, 1.0
    for p, q in zip(vertices, np.roll(vertices, -1, axis=0)):
        e = q - p
        n = np.array([e[1], -e[0]]) / np.hypot(e[0], e[1])     # outward
        num, den = n @ p - n @ a - eps, n @ d                   # inside: n.(a + t d) < n.p - eps
        if abs(den) < 1e-15:
            if num <= 0.0:
                return False
            continue
        t = num / den
        if den > 0:
            t1 = min(t1, t)
        else:
            t0 = max(t0, t)
        if t0 >= t1:
            return False
    return t1 - t0 > 1e-12


def path_around(polygon, a, b, offset):
    """
    Waypoints ``(k, 2)`` of the shortest path from ``a`` to ``b`` kept ``offset`` from ``polygon``.

    The path runs outside :func:`grown_polygon` (through its vertices; ``k`` 0 when the straight
    segment is clear); ``None`` when ``a`` or ``b`` is itself closer than that.  ``a``, ``b``
    ``(2,)`` [m], in the polygon's frame.

    From below the unit square to its right, kept 0.1 away: around the corner (1, 0), through
    the two corners of the circumscribed arc there.

    >>> sq = Polygon([[0, 0], [1, 0], [1, 1], [0, 1]])
    >>> np.round(path_around(sq, [0.5, -0.2], [1.2, 0.5], 0.1), 4).tolist()
    [[1.0414, -0.1], [1.1, -0.0414]]
    >>> path_around(sq, [0.2, -0.2], [0.8, -0.2], 0.1).shape
    (0, 2)
    """
    q = grown_polygon(polygon, offset)
    a, b = np.asarray(a, float), np.asarray(b, float)
    if np.any(Polygon(q).signed_distance(np.stack([a, b])) < -1e-9):
        return None
    nodes = np.vstack([a, b, q])
    m = len(nodes)
    dist = np.full(m, np.inf)
    prev = np.full(m, -1)
    dist[0] = 0.0
    done = np.zeros(m, bool)
    while True:       # Dijkstra over the visibility graph (a handful of nodes)
        u = int(np.argmin(np.where(done, np.inf, dist)))
        if done[u] or not np.isfinite(dist[u]):
            return None
        if u == 1:
            break
        done[u] = True
        for v in range(m):
            if done[v] or _enters(q, nodes[u], nodes[v]):
                continue
            alt = dist[u] + float(np.hypot(*(nodes[v] - nodes[u])))
            if alt < dist[v] - 1e-15:
                dist[v], prev[v] = alt, u
    path = []
    v = int(prev[1])
    while v > 0:
        path.append(nodes[v])
        v = int(prev[v])
    return np.array(path[::-1]).reshape(-1, 2)
