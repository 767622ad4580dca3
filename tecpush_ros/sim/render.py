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
A small RGB-D rasteriser of planar convex faces, the simulator's camera.

The scene the tracker sees is a few planar faces (the table, the object's textured top and
sides, the fingers), which OpenCV draws in ~10 ms a 640x480 frame (``render_ms`` of
``bench sim``); pybullet's renderers are not used (its bodies here carry no visual shapes).
Each face is a convex polygon in the table frame, filled with a flat, Lambert-shaded colour or
with a texture mapped by the face's homography (``cv2.warpPerspective``); depth is exact per
pixel (the inverse depth of a plane is affine in the pixel coordinates) and a z-buffer resolves
occlusion.  Depth is the optical-axis distance in metres (``32FC1``, REP 118: ``nan`` where
nothing is within ``far``).

The camera frame is the optical frame of REP 103: z forward, x right, y down.
"""

from dataclasses import dataclass

import cv2
import numpy as np

LIGHT = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])


@dataclass
class Face:
    """
    A planar convex face of the scene.

    ``vertices`` ``(k, 3)`` are in the table frame, counter-clockwise seen from the side its
    ``normal`` points to (the outside; faces turned away from the camera are culled).

    Flat faces have ``colour`` (RGB, 0-255); textured ones ``texture`` ``(h, w, 3)`` uint8 and
    ``texture_to_plane`` ``(4, 3)``, which carries texture pixel ``(col, row, 1)`` to the
    homogeneous table-frame point ``(x, y, z, 1)`` it shows.
    """

    vertices: np.ndarray
    normal: np.ndarray
    colour: tuple = (128, 128, 128)
    texture: np.ndarray = None
    texture_to_plane: np.ndarray = None


def procedural_texture(size=(384, 512), seed=0):
    """
    Draw a feature-rich RGB texture ``(h, w, 3)`` uint8: seeded ellipses, polygons and text.

    Deterministic for a seed; corners and blobs at many scales, as SIFT wants.
    """
    rng = np.random.default_rng(seed)
    h, w = size
    img = np.full((h, w, 3), 235, np.uint8)
    scale = max(h, w)
    for _ in range(int(0.0006 * h * w)):
        colour = tuple(int(c) for c in rng.integers(0, 256, 3))
        kind = rng.integers(0, 3)
        centre = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        r = int(rng.integers(scale // 80 + 2, scale // 12 + 3))
        if kind == 0:
            axes = (r, int(rng.integers(2, r + 1)))
            cv2.ellipse(img, centre, axes, float(rng.uniform(0, 180)), 0, 360, colour, -1)
        elif kind == 1:
            pts = np.array(centre) + rng.integers(-r, r + 1, (int(rng.integers(3, 6)), 2))
            cv2.fillPoly(img, [pts.astype(np.int32)], colour)
        else:
            cv2.putText(img, str(int(rng.integers(0, 100))), centre, cv2.FONT_HERSHEY_SIMPLEX,
                        r / 25.0, colour, max(1, r // 12))
    return img


def prism_faces(polygon, z0, z1, colour, top_texture=None, texture_map=None):
    """
    Return the faces of a vertical prism: its sides and its top.

    The prism stands on a CCW ``polygon`` ``(k, 2)`` (table frame) from ``z0`` to ``z1``; the
    bottom is never seen from above the table.

    ``texture_map`` ``(3, 3)`` carries a ``top_texture`` pixel ``(col, row, 1)`` to the table
    point ``(x, y, 1)`` it shows.
    """
    poly = np.asarray(polygon, dtype=float)
    k = len(poly)
    faces = []
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        e = b - a
        n = np.array([e[1], -e[0], 0.0]) / max(np.hypot(*e), 1e-12)
        verts = np.array([[a[0], a[1], z0], [b[0], b[1], z0], [b[0], b[1], z1],
                          [a[0], a[1], z1]])
        faces.append(Face(verts, n, colour))
    top = np.column_stack([poly, np.full(k, z1)])
    face = Face(top, np.array([0.0, 0.0, 1.0]), colour)
    if top_texture is not None:
        m = np.asarray(texture_map, dtype=float)
        face.texture = top_texture
        face.texture_to_plane = np.vstack([m[0], m[1], z1 * m[2], m[2]])
    faces.append(face)
    return faces


def cylinder_polygon(centre, radius, sides=16):
    """CCW polygon ``(sides, 2)`` approximating a circle."""
    t = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    return np.asarray(centre, dtype=float) + radius * np.column_stack([np.cos(t), np.sin(t)])


class RgbdRenderer:
    """Render faces through a pinhole camera ``K`` of ``width`` x ``height`` pixels."""

    def __init__(self, K, width, height, far=5.0, table_colour=(150, 140, 125)):
        """Precompute the pixel rays; ``far`` [m] bounds the depth image."""
        self.K = np.asarray(K, dtype=float)
        self.width, self.height = int(width), int(height)
        fx, fy, cx, cy = self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]
        self.rx = ((np.arange(self.width) - cx) / fx).astype(np.float32)
        self.ry = ((np.arange(self.height) - cy) / fy).astype(np.float32)
        self.far = float(far)
        self.table_colour = np.array(table_colour, np.uint8)

    def _plane_depth(self, n, d, u0, v0, u1, v1):
        """Depth over pixels ``[v0:v1, u0:u1]`` of the camera-frame plane ``n . X = d``."""
        den = (n[0] * self.rx[u0:u1][None, :] + n[1] * self.ry[v0:v1][:, None]
               + np.float32(n[2]))
        with np.errstate(divide='ignore', invalid='ignore'):
            z = np.float32(d) / den
        return np.where((z > 0) & (z < self.far), z, np.inf).astype(np.float32)

    def render(self, T_table_cam, faces, table_z=0.0):
        """
        Return ``(rgb, depth)``: ``(h, w, 3)`` uint8 and ``(h, w)`` float32 metres.

        ``T_table_cam`` is the 4x4 pose of the optical frame in the table frame; the table is
        the plane ``z = table_z`` under everything.
        """
        T = np.linalg.inv(np.asarray(T_table_cam, dtype=float))
        R, t = T[:3, :3], T[:3, 3]
        h, w = self.height, self.width
        cam_pos = np.asarray(T_table_cam, dtype=float)[:3, 3]
        # The table: plane z = table_z, normal +z.
        n_c = R @ [0.0, 0.0, 1.0]
        zbuf = self._plane_depth(n_c, n_c @ (R @ [0.0, 0.0, table_z] + t), 0, 0, w, h)
        rgb = np.empty((h, w, 3), np.uint8)
        rgb[:] = self.table_colour
        rgb[~np.isfinite(zbuf)] = 0
        for face in faces:
            self._draw(face, R, t, cam_pos, rgb, zbuf)
        depth = np.where(np.isfinite(zbuf), zbuf, np.nan).astype(np.float32)
        return rgb, depth

    def _draw(self, face, R, t, cam_pos, rgb, zbuf):
        verts = np.asarray(face.vertices, dtype=float)
        if np.dot(face.normal, cam_pos - verts[0]) <= 0.0:
            return  # turned away from the camera
        pc = verts @ R.T + t
        if np.any(pc[:, 2] <= 1e-3):
            return  # crosses the camera plane: never the case for the scene's faces
        uvw = pc @ self.K.T
        uv = uvw[:, :2] / uvw[:, 2:3]
        u0, v0 = np.maximum(np.floor(uv.min(axis=0)).astype(int), 0)
        u1 = min(int(np.ceil(uv[:, 0].max())) + 1, self.width)
        v1 = min(int(np.ceil(uv[:, 1].max())) + 1, self.height)
        if u1 <= u0 or v1 <= v0:
            return
        mask = np.zeros((v1 - v0, u1 - u0), np.uint8)
        pts = np.round((uv - [u0, v0]) * 16).astype(np.int32)
        cv2.fillConvexPoly(mask, pts, 1, lineType=cv2.LINE_8, shift=4)
        n_c = R @ face.normal
        z = self._plane_depth(n_c, n_c @ pc[0], u0, v0, u1, v1)
        sel = (mask > 0) & (z < zbuf[v0:v1, u0:u1])
        if not sel.any():
            return
        zbuf[v0:v1, u0:u1][sel] = z[sel]
        if face.texture is None:
            shade = 0.45 + 0.55 * max(0.0, float(np.dot(face.normal, LIGHT)))
            rgb[v0:v1, u0:u1][sel] = np.clip(np.array(face.colour) * shade, 0, 255)
        else:
            P = self.K @ np.column_stack([R, t])
            H = np.array([[1.0, 0.0, -u0], [0.0, 1.0, -v0], [0.0, 0.0, 1.0]]) @ P \
                @ face.texture_to_plane
            warped = cv2.warpPerspective(face.texture, H, (u1 - u0, v1 - v0),
                                         flags=cv2.INTER_LINEAR)
            rgb[v0:v1, u0:u1][sel] = warped[sel]
