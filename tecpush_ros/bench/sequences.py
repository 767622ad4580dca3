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
A tracking benchmark sequence from a real photograph, with its ground truth.

The photograph (scikit-image's ``astronaut``, a test dependency) is the object's top texture.
The object turns 60 degrees about a rotation centre outside its footprint, as in a TEC push;
the wrist camera follows it with a relative wobble (+-2 cm, +-20 degrees, 0.28-0.34 m high,
tilts up to 3 degrees), so the object moves in the image.  Each frame gets a lighting gain and
bias, a horizontal shading gradient, Gaussian blur and noise, and two dark fingers that
close in over the middle of the sequence until they hide half the texture.  Depth is exact
per pixel with 1 mm noise and 5 % missing (zero) pixels.
"""

from dataclasses import dataclass
import math

import cv2
import numpy as np
from tecpush_ros.core.camera import intrinsics, object_mask, pixels_to_plane
from tecpush_ros.core.geometry import se2_apply, se2_compose
from tecpush_ros.sim.render import prism_faces, RgbdRenderer

BOX = np.array([[0.08, -0.06], [0.08, 0.06], [-0.08, 0.06], [-0.08, -0.06]])
TOP = 0.05
SHAPE = (480, 640)


@dataclass
class Frame:
    """One frame: ``rgb`` (h, w, 3) uint8, ``depth`` (h, w) float32 m, and ground truth."""

    rgb: np.ndarray
    depth: np.ndarray
    T_table_cam: np.ndarray
    pose: tuple
    mask: np.ndarray
    occluded: float


def render_plane(texture, texture_size, object_pose, K, T_table_cam, plane_z, shape):
    """
    Image of a textured rectangle on the plane ``z = plane_z`` through a pinhole camera.

    ``texture`` covers ``texture_size`` (w, h) [m] centred on the object-frame origin, its
    columns along object x and its rows along object -y.  For tests and benchmarks: an
    independent renderer beside the simulator's (:mod:`tecpush_ros.sim.render`).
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


def camera_pose(x, y, yaw, z, tilt_x=0.0, tilt_y=0.0):
    """4x4 optical frame above ``(x, y)`` at height ``z``, looking down, turned by ``yaw``."""
    cz, sz = math.cos(yaw), math.sin(yaw)
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    cx, sx = math.cos(tilt_x), math.sin(tilt_x)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    cy, sy = math.cos(tilt_y), math.sin(tilt_y)
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    T = np.eye(4)
    T[:3, :3] = rz @ np.diag([1.0, -1.0, -1.0]) @ rx @ ry
    T[:3, 3] = [x, y, z]
    return T


def _turn_and_wobble(start, centre, angle, s, height):
    """
    Return the object pose turned by ``angle`` about ``centre`` (table frame) and the camera.

    The camera follows the object with a wobble that depends on the sequence fraction ``s``:
    +-2 cm, +-1.5 cm, +-20 deg about it, ``height`` +-3 cm above the table, tilts to 3 deg.
    """
    d = np.asarray(start[:2]) - centre
    pose = (centre[0] + math.cos(angle) * d[0] - math.sin(angle) * d[1],
            centre[1] + math.sin(angle) * d[0] + math.cos(angle) * d[1], start[2] + angle)
    rel = (0.02 * math.sin(2 * math.pi * s), 0.015 * math.sin(4 * math.pi * s),
           math.radians(20.0) * math.sin(2 * math.pi * s))
    cp = se2_compose(pose, rel)
    T = camera_pose(cp[0], cp[1], cp[2], height + 0.03 * math.sin(3 * math.pi * s),
                    math.radians(3.0) * math.sin(5.0 * s), math.radians(3.0) * math.cos(4.0 * s))
    return pose, T


def texture():
    """Return the top texture: scikit-image's astronaut photograph cropped to 4:3 (384 x 512)."""
    from skimage import data
    return np.ascontiguousarray(data.astronaut()[64:448])


def tracker_sequence(n=90, seed=0, start=(0.5, 0.0, 0.0), centre=(0.0, -0.25),
                     angle=math.radians(60.0), max_occlusion=0.5):
    """Return ``(K, frames)``: the camera matrix and ``n`` :class:`Frame` objects."""
    rng = np.random.default_rng(seed)
    K = intrinsics(554.26, 554.26, 320.0, 240.0)
    tex = texture()
    renderer = RgbdRenderer(K, SHAPE[1], SHAPE[0])
    c = se2_apply(start, np.asarray(centre, float)[None])[0]
    frames = []
    for k in range(n):
        s = k / max(n - 1, 1)
        th = angle * s
        pose, T = _turn_and_wobble(start, c, th, s, 0.31)
        img = render_plane(tex, (0.16, 0.12), pose, K, T, TOP, SHAPE).astype(np.float32)
        mask = object_mask(BOX, pose, K, T, TOP, SHAPE)
        img[~mask] = 120.0
        # Two fingers close in from the left and the right of the object's image.
        occ_frac = max_occlusion * math.sin(math.pi * (s - 0.3) / 0.4) if 0.3 < s < 0.7 \
            else 0.04
        cols = np.nonzero(mask.any(axis=0))[0]
        rows = np.nonzero(mask.any(axis=1))[0]
        vc = 0.5 * (rows.min() + rows.max())
        reach = int(occ_frac * (cols.max() - cols.min()))
        band = np.abs(np.arange(SHAPE[0]) - vc) < 70
        occ = np.zeros(SHAPE, bool)
        occ[band, :cols.min() + reach] = True
        occ[band, cols.max() - reach:] = True
        img[occ] = 40.0
        gain, bias = rng.uniform(0.75, 1.25), rng.uniform(-20.0, 20.0)
        img = img * gain * np.linspace(0.9, 1.1, SHAPE[1])[None, :, None] + bias
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.5, 1.2))
        img = np.clip(img + rng.normal(0.0, 3.0, img.shape), 0, 255).astype(np.uint8)
        _, depth = renderer.render(T, prism_faces(se2_apply(pose, BOX), 0.0, TOP, (0, 0, 0)))
        depth = depth + rng.normal(0.0, 1e-3, depth.shape).astype(np.float32)
        depth[rng.random(depth.shape) < 0.05] = 0.0
        frames.append(Frame(img, depth, T, pose, mask, float((occ & mask).sum() / mask.sum())))
    return K, frames


TEXTURES = {
    # Natural photographs and textures of scikit-image (bundled with it, no download).
    'astronaut': lambda d: d.astronaut(), 'coffee': lambda d: d.coffee(),
    'rocket': lambda d: d.rocket(), 'ihc': lambda d: d.immunohistochemistry(),
    'camera': lambda d: d.camera(), 'gravel': lambda d: d.gravel(),
    # Repetitive tops: a checkerboard tiled 3 x 3 and a brick wall.
    'checkerboard': lambda d: np.tile(d.checkerboard(), (3, 3)), 'brick': lambda d: d.brick(),
    # The object that is not the registered one.
    'chelsea': lambda d: d.chelsea(),
    # Low texture: a flat grey top with one 20 mm logo (``logo_top``).
    'logo': lambda d: logo_top(d),
}


def logo_top(data, size=(480, 640), logo_m=0.02, at=(0.035, 0.02), top=(0.16, 0.12)):
    """
    Return a flat grey top ``size`` (h, w) with scikit-image's logo ``logo_m`` [m] wide.

    ``at`` [m] is the logo's centre in the object frame [m] on a top of ``top`` (w, h) [m]; the
    rest is uniform (170 grey levels), as a plain painted box with one label.
    """
    h, w = size
    img = np.full((h, w, 3), 170, np.uint8)
    logo = np.asarray(data.logo())
    alpha = logo[:, :, 3:4].astype(float) / 255.0
    rgb = (logo[:, :, :3] * alpha + 170 * (1 - alpha)).astype(np.uint8)
    px = int(round(logo_m / top[0] * w))
    rgb = cv2.resize(rgb, (px, px), interpolation=cv2.INTER_AREA)
    cu = int(round((at[0] / top[0] + 0.5) * w)) - px // 2
    cv = int(round((0.5 - at[1] / top[1]) * h)) - px // 2
    img[cv:cv + px, cu:cu + px] = rgb
    return img


def named_texture(name):
    """Return a 4:3 RGB texture ``(h, w, 3)`` uint8 by name (:data:`TEXTURES`)."""
    from skimage import data
    img = np.asarray(TEXTURES[name](data))
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    h, w = img.shape[:2]
    if w * 3 > h * 4:     # crop to 4:3
        c = (w - h * 4 // 3) // 2
        img = img[:, c:c + h * 4 // 3]
    else:
        c = (h - w * 3 // 4) // 2
        img = img[c:c + w * 3 // 4]
    return np.ascontiguousarray(img[:, :, :3])


@dataclass
class Condition:
    """One condition of the tracker grid (``bench tracker``)."""

    name: str
    texture: str = 'astronaut'
    height: float = 0.31          # [m] camera above the table (the top is 0.05 m high)
    size: tuple = (640, 480)
    frames: int = 40
    angular_speed: float = math.radians(11.0)   # [rad/s] about the rotation centre
    rate: float = 16.7            # [Hz]
    drop: float = 0.0             # [s] of frames dropped mid-sequence
    occlusion: float = 0.5        # largest fraction of the top the fingers hide
    depth_sigma: float = 0.001    # [m]
    holes: float = 0.05           # fraction of pixels without depth
    shown: str = None             # texture shown instead of the registered one (wrong object)
    drop_at: float = None         # fraction of the sequence where the drop starts (None: centred)
    moved: tuple = None           # (dx, dy, dyaw) [m, rad] the object is moved while dropped
    noise: float = 3.0            # read noise sigma [grey levels]
    blur_s: float = 0.0           # [s] exposure: motion blur over the motion in that time
    exposure: tuple = (1.0, 1.0)  # exposure gain from the first frame to the last
    shadow: float = 0.0           # depth of a soft shadow edge crossing the top (0: none)
    hotspot: float = 0.0          # peak grey levels of a specular hot spot moving over it
    may_refuse: bool = False      # too little texture: refusing at registration is right
    may_lose: bool = False        # a repetitive top after a long loss: losing it is right


GRID = (
    [Condition(f'{t}_{h:.1f}m', texture=t, height=h)
     for t in ('astronaut', 'coffee', 'rocket', 'ihc', 'gravel', 'checkerboard')
     for h in (0.31, 0.5, 0.8)]
    + [Condition('astronaut_1280x720_0.3m', size=(1280, 720)),
       Condition('rocket_1280x720_0.5m', texture='rocket', size=(1280, 720), height=0.5),
       Condition('turn_180deg', frames=120, angular_speed=math.radians(25.0)),
       Condition('fast_30deg_s', angular_speed=math.radians(30.0)),
       Condition('dropped_1s', frames=60, drop=1.0),
       Condition('depth_2mm', depth_sigma=0.002, holes=0.1),
       Condition('depth_4mm', depth_sigma=0.004, holes=0.1),
       Condition('depth_0mm', depth_sigma=0.0, holes=0.0),
       Condition('wrong_object', shown='chelsea'),
       # Combined adversity: half hidden, exposure swing, moving shadow and hot spot, read noise
       # 8, a 40 ms motion blur and 30 % depth holes together.
       Condition('combined_adversity', frames=60, exposure=(1.0, 0.6), shadow=0.5,
                 hotspot=80.0, noise=8.0, blur_s=0.04, holes=0.3),
       # Repetitive tops lost for a second: re-acquired (brick) or refused (checkerboard).
       Condition('brick_dropped_1s', texture='brick', frames=60, drop=1.0),
       Condition('checkerboard_dropped_1s', texture='checkerboard', frames=60, drop=1.0,
                 may_lose=True),
       # Lighting: exposure 1.0 -> 0.45, a soft shadow crossing the top, a hot spot.
       Condition('lighting_0.5m', height=0.5, exposure=(1.0, 0.45), shadow=0.6,
                 hotspot=90.0),
       # Low texture: a flat top with one 20 mm logo.
       Condition('low_texture_logo', texture='logo', may_refuse=True),
       # A static object moved 9 cm across a 1 s gap just after registration.
       Condition('moved_9cm_in_gap', frames=40, angular_speed=0.0, drop=1.0, drop_at=0.03,
                 moved=(0.09, 0.0, 0.0))])


def condition_sequence(cond, seed=0, start=(0.5, 0.0, 0.0), centre=(0.0, -0.25)):
    """
    Return ``(K, frames, stamps)`` of one :class:`Condition`, rendered independently.

    The object turns about ``centre`` (object frame) at ``cond.angular_speed`` (0.25 m from it:
    11 deg/s is 4.8 cm/s); the camera follows with a wobble (+-2 cm, +-20 deg, +-3 cm in height,
    tilts to 3 deg); two fingers (dark, 3 cm above the top, in colour and depth) close in over
    the middle third until they hide ``cond.occlusion`` of the top; lighting gain and bias,
    shading, blur and noise as in :func:`tracker_sequence`; depth with ``cond.depth_sigma``
    noise and ``cond.holes`` missing pixels.  ``cond.drop`` [s] of frames are dropped from
    ``cond.drop_at`` of the sequence, and the object is moved by ``cond.moved`` meanwhile.
    Lighting (:func:`_lighting`): exposure from ``cond.exposure[0]`` to ``[1]``, a soft
    shadow edge of depth ``cond.shadow`` sweeping across the top, a hot spot of
    ``cond.hotspot`` grey levels moving over it; ``cond.blur_s`` averages the image over that
    exposure time (motion blur); read noise ``cond.noise``.
    """
    rng = np.random.default_rng(seed)
    w, h = cond.size
    f = 554.26 * w / 640.0
    K = intrinsics(f, f, w / 2.0, h / 2.0)
    shape = (h, w)
    tex = named_texture(cond.shown or cond.texture)
    renderer = RgbdRenderer(K, w, h)
    c = se2_apply(start, np.asarray(centre, float)[None])[0]
    n = cond.frames
    k0 = int(n / 2 - cond.drop * cond.rate / 2) if cond.drop_at is None else \
        int(round(n * cond.drop_at))
    drop = (k0, k0 + int(round(cond.drop * cond.rate)))
    frames, stamps = [], []

    def scene(t, k):
        s = t * cond.rate / max(n - 1, 1)    # the wobble moves within an exposure too
        pose, T = _turn_and_wobble(start, c, cond.angular_speed * t, s, cond.height)
        if cond.moved is not None and cond.drop and k >= drop[1]:
            pose = (pose[0] + cond.moved[0], pose[1] + cond.moved[1], pose[2] + cond.moved[2])
        return pose, T

    for k in range(n):
        if cond.drop and drop[0] <= k < drop[1]:
            continue
        t = k / cond.rate
        s = k / max(n - 1, 1)
        pose, T = scene(t, k)
        mask = object_mask(BOX, pose, K, T, TOP, shape)
        subs = [0.0] if cond.blur_s <= 0 else np.linspace(-0.5, 0.5, 5) * cond.blur_s
        img = np.zeros((h, w, 3), np.float32)
        for dt in subs:   # motion blur: the image integrated over the exposure
            p_s, T_s = scene(t + dt, k) if dt else (pose, T)
            part = render_plane(tex, (0.16, 0.12), p_s, K, T_s, TOP, shape).astype(np.float32)
            part[~object_mask(BOX, p_s, K, T_s, TOP, shape)] = 120.0
            img += part / len(subs)
        occ_frac = cond.occlusion * math.sin(math.pi * (s - 0.33) / 0.34) \
            if 0.33 < s < 0.67 else 0.0
        cols = np.nonzero(mask.any(axis=0))[0]
        rows = np.nonzero(mask.any(axis=1))[0]
        occ = np.zeros(shape, bool)
        if len(cols) and occ_frac > 0:
            vc = 0.5 * (rows.min() + rows.max())
            band = np.abs(np.arange(h) - vc) < 0.35 * (rows.max() - rows.min())
            reach = int(cols.max() - cols.min()) // 2
            while reach > 0:   # the fingers close in until they hide occ_frac of the top
                occ[:] = False
                occ[band, :cols.min() + reach] = True
                occ[band, cols.max() - reach:] = True
                if (occ & mask).sum() <= occ_frac * mask.sum():
                    break
                reach = int(reach * 0.95)
        img[occ] = 40.0
        gain, bias = rng.uniform(0.75, 1.25), rng.uniform(-20.0, 20.0)
        img = img * gain * np.linspace(0.9, 1.1, w)[None, :, None] + bias
        img = _lighting(img, cond, s, pose, K, T)
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.5, 1.2))
        img = np.clip(img + rng.normal(0.0, cond.noise, img.shape), 0, 255).astype(np.uint8)
        _, depth = renderer.render(T, prism_faces(se2_apply(pose, BOX), 0.0, TOP, (0, 0, 0)))
        if occ.any():   # the fingers stand 3 cm above the top
            depth = depth.copy()
            depth[occ] = T[2, 3] - (TOP + 0.03)
        if cond.depth_sigma > 0:
            depth = depth + rng.normal(0.0, cond.depth_sigma, depth.shape).astype(np.float32)
        if cond.holes > 0:
            depth[rng.random(depth.shape) < cond.holes] = 0.0
        frames.append(Frame(img, depth, T, pose, mask,
                            float((occ & mask).sum() / max(mask.sum(), 1))))
        stamps.append(t)
    return K, frames, stamps


def _lighting(img, cond, s, pose, K, T):
    """
    ``img`` (h, w, 3) float under the condition's exposure, shadow and hot spot at ``s``.

    The exposure goes linearly from ``cond.exposure[0]`` to ``[1]``; the shadow is a soft edge
    (a logistic of 1 cm width) at ``cond.shadow`` depth, sweeping along the table's x from
    -0.1 m to +0.1 m of the object's centre; the hot spot a Gaussian of 2 cm sigma,
    ``cond.hotspot`` grey levels at its peak, moving across the top the other way.  Both are
    laid on the top's plane in the table's axes: the object turns under them.
    """
    e = cond.exposure[0] + (cond.exposure[1] - cond.exposure[0]) * s
    if e != 1.0:
        img = img * e
    if cond.shadow <= 0 and cond.hotspot <= 0:
        return img
    h, w = img.shape[:2]
    step = 4
    uu, vv = np.meshgrid(np.arange(0, w, step, dtype=float), np.arange(0, h, step, dtype=float))
    table = pixels_to_plane(np.column_stack([uu.ravel(), vv.ravel()]), K, T, TOP)
    d = table - np.asarray(pose[:2])
    along, across = d[:, 0].reshape(uu.shape), d[:, 1].reshape(uu.shape)
    gain = np.ones_like(along)
    if cond.shadow > 0:
        edge = -0.1 + 0.2 * s
        gain = 1.0 - cond.shadow / (1.0 + np.exp(-(along - edge) / 0.01))
    add = np.zeros_like(along)
    if cond.hotspot > 0:
        hx, hy = 0.06 - 0.12 * s, 0.02
        add = cond.hotspot * np.exp(-((along - hx) ** 2 + (across - hy) ** 2) / (2 * 0.02 ** 2))
    gain = cv2.resize(gain.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    add = cv2.resize(add.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    return img * gain[:, :, None] + add[:, :, None]
