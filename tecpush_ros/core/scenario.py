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
Scenario files: everything a trial needs, in one YAML document.

The keys: doc/simulator.md, "Scenario files".

Units are SI.  Object-frame quantities are relative to the footprint polygon's own frame (the
frame of the textured top: its origin is where the polygon's coordinates are zero); table-frame
quantities are relative to the table frame ``table`` (z up, REP 103).
"""

from dataclasses import dataclass, field
import os
import sys

import numpy as np
from tecpush_ros.core.files import find_in, inside, OutsideDirectory
from tecpush_ros.core.geometry import fixed_point, Polygon, se2_apply
from tecpush_ros.core.gripper import ParallelJawGripper
from tecpush_ros.core.mechanics import GRAVITY, support_loads, translation_twist, twist_about
from tecpush_ros.core.paths import rotate_pose
from tecpush_ros.core.scenario_schema import schema_errors
import yaml

PUSHER_PRESETS = {'kraft_paper': 0.38, 'rubber': 0.70}
PACKAGE = 'tecpush_ros'
# what a scenario without these keys gets (the simulator reads them from here too)
CAMERA_OFFSET = (0.0, 0.0, -0.30)   # wrist: optical centre in the top-down TCP frame [m]
CAMERA_FIXED = (0.55, 0.0, 0.60)    # fixed: above the table, looking down [m]
WORKSPACE_XY = ((-1.0, 1.0), (-1.0, 1.0))   # table frame [m]
MIN_TCP_Z = 0.002                   # [m] lowest fingertip height: never into the table


def share_directory():
    """Return the package's share directory: ament index, then the prefix, then the source."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return get_package_share_directory(PACKAGE)
    except Exception:  # noqa: B902 -- ament index missing or package not registered
        pass
    prefixed = os.path.join(sys.prefix, 'share', PACKAGE)
    if os.path.isdir(os.path.join(prefixed, 'config')):
        return prefixed
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def scenario_directory():
    """Return the shipped scenarios' directory, ``<share>/config/scenarios``."""
    return os.path.join(share_directory(), 'config', 'scenarios')


def scenario_path(name_or_path, directories=None):
    """
    Resolve a scenario name (``default``) or a path to a YAML file path.

    With ``directories`` (a list) the file must lie in the shipped scenarios' directory or in
    one of ``directories`` (:func:`~tecpush_ros.core.files.find_in`: raises
    ``OutsideDirectory`` for a path elsewhere); without, any existing file is taken.
    """
    if directories is not None:
        return str(find_in(name_or_path, [scenario_directory(), *directories], '.yaml'))
    if os.path.isfile(name_or_path):
        # absolute: a node started elsewhere, or one that reads only from the file's own
        # directory, finds it (a relative 'out/x.yaml' was looked for in 'out/out/x.yaml')
        return os.path.abspath(name_or_path)
    path = os.path.join(scenario_directory(), f'{name_or_path}.yaml')
    if not os.path.isfile(path):
        raise FileNotFoundError(f'no scenario file {name_or_path!r} (looked for {path})')
    return path


def texture_path(sc, directories=None):
    """
    Return the file of ``sc``'s ``object.texture`` (``None`` for ``procedural``).

    A relative name is taken from the scenario file's directory, then from the package's share
    directory; with ``directories`` (a list) the file must lie in the share directory, the
    scenario's own directory or one of ``directories`` (else ``OutsideDirectory``).
    """
    spec = sc.raw['object'].get('texture', 'procedural')
    if spec == 'procedural':
        return None
    bases = [os.path.dirname(sc.path)] if sc.path else []
    bases.append(share_directory())
    path = os.path.expanduser(spec)
    if not os.path.isabs(path):
        path = next((os.path.join(b, spec) for b in bases
                     if os.path.isfile(os.path.join(b, spec))), os.path.join(bases[-1], spec))
    if directories is not None and not any(inside(path, d) for d in [*bases, *directories]):
        raise OutsideDirectory(f'object texture {spec!r} is outside the directories files are '
                               f'read from')
    return path


def _array(value, shape, what):
    a = np.asarray(value, dtype=float)
    if a.ndim < 1 or a.shape[-1:] != shape:
        raise ValueError(f'{what}: expected shape (..., {shape}), got {a.shape}')
    if not np.all(np.isfinite(a)):
        raise ValueError(f'{what}: values must be finite')
    return a


@dataclass
class Scenario:
    """A parsed scenario; see ``config/scenarios/default.yaml`` for every key."""

    name: str
    polygon: Polygon
    height: float
    box_mass: float
    feet: np.ndarray
    foot_radius: float
    lead_positions: np.ndarray
    lead_masses: np.ndarray
    mu_g: float
    mu_p: float
    gripper: ParallelJawGripper
    initial_pose: tuple
    goal_centre: np.ndarray
    goal_angle: float
    raw: dict = field(default_factory=dict, repr=False)
    path: str = ''    # the file it was read from ('' when built from a mapping)

    @property
    def total_mass(self):
        """Box plus lead [kg]."""
        return float(self.box_mass + self.lead_masses.sum())

    @property
    def com(self):
        """Centre of mass ``(2,)`` [m], object frame (box mass at the footprint centroid)."""
        m = self.box_mass * self.polygon.centroid + (
            self.lead_masses[:, None] * self.lead_positions).sum(axis=0)
        return m / self.total_mass

    @property
    def support_loads(self):
        """Return the normal load on each foot [N], rigid plate on equal springs."""
        return support_loads(self.feet, self.com, self.total_mass, GRAVITY)

    @property
    def support_weights(self):
        """Friction magnitude of each foot while sliding, ``mu_g N_i`` [N]."""
        return self.mu_g * self.support_loads

    def goal_twist(self):
        """Planar twist ``(3,)`` of the goal motion (object frame, unit rate)."""
        return twist_about(self.goal_centre, float(np.sign(self.goal_angle)))


def load_scenario(name_or_path='default', directories=None):
    """
    Load and validate a scenario file by name or path (``directories``: see scenario_path).

    The file is read with ``yaml.safe_load`` (no Python objects).  Raises ``ValueError``
    naming the file when it is not YAML, breaks the schema
    (:mod:`tecpush_ros.core.scenario_schema`: unknown keys, wrong types, missing keys) or holds
    inconsistent values, and ``OutsideDirectory`` (a ``ValueError``) for a file or texture
    outside ``directories``.
    """
    path = scenario_path(name_or_path, directories)
    try:
        with open(path) as f:
            raw = yaml.safe_load(f)
    except yaml.YAMLError as e:
        raise ValueError(f'scenario file {path}: not valid YAML: {e}') from None
    try:
        sc = scenario_from_dict(raw, os.path.splitext(os.path.basename(path))[0])
    except ValueError as e:
        raise ValueError(f'scenario file {path}: {e}') from None
    sc.path = os.path.abspath(path)
    texture_path(sc, directories)   # raises for a texture outside the directories
    return sc


def scenario_from_dict(raw, name='scenario'):
    """Build a :class:`Scenario` from a parsed YAML mapping (checked against the schema)."""
    errors = schema_errors(raw)
    if errors:
        more = f' (and {len(errors) - 1} more: {"; ".join(errors[1:])})' if errors[1:] else ''
        raise ValueError(f'{errors[0]}{more}')
    try:
        obj = raw['object']
        polygon = Polygon(_array(obj['polygon'], (2,), 'object.polygon'))
        feet = _array(obj['feet']['positions'], (2,), 'object.feet.positions')
        lead = obj.get('lead_blocks', {}) or {}
        cells = np.asarray(lead.get('cells', []), dtype=int).reshape(-1, 2)
        lead_positions = _cell_centres(polygon, lead.get('grid', [1, 1]), cells)
        lead_masses = np.full(len(cells), float(lead.get('mass', 0.0)))
        mu_p = raw['mu_p']
        mu_p = PUSHER_PRESETS[mu_p] if isinstance(mu_p, str) else float(mu_p)
        g = raw['gripper']
        gripper = ParallelJawGripper(float(g['max_stroke']), float(g['finger_radius']),
                                     float(g.get('min_stroke', 0.0)))
        goal = raw['goal']
        sc = Scenario(
            name=str(raw.get('name', name)), polygon=polygon, height=float(obj['height']),
            box_mass=float(obj['box_mass']), feet=feet,
            foot_radius=float(obj['feet'].get('radius', 0.005)),
            lead_positions=lead_positions, lead_masses=lead_masses,
            mu_g=float(raw['mu_g']), mu_p=mu_p, gripper=gripper,
            initial_pose=tuple(float(v) for v in _array(obj['initial_pose'], (3,), 'pose')),
            goal_centre=_array(goal['rotation_centre'], (2,), 'goal.rotation_centre'),
            goal_angle=float(goal['angle']), raw=raw)
    except KeyError as e:
        raise ValueError(f'scenario {name!r} lacks the key {e}') from None
    except (TypeError, AttributeError) as e:
        raise ValueError(f'scenario {name!r} is malformed: {e}') from None
    for what, v in (('object.height', sc.height), ('object.box_mass', sc.box_mass),
                    ('mu_g', sc.mu_g)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f'{what} must be a positive number, got {v}')
    if not (np.isfinite(sc.mu_p) and sc.mu_p >= 0):
        raise ValueError(f'mu_p must be >= 0, got {sc.mu_p}')
    if not (np.isfinite(sc.goal_angle) and sc.goal_angle != 0.0):
        raise ValueError('goal.angle must be a non-zero number of radians')
    if not np.all(polygon.contains(feet)):
        raise ValueError('a foot lies outside the object polygon')
    sc.support_loads  # noqa: B018 -- raises when the CoM would lift a foot
    errors = geometry_errors(sc)
    if errors:
        raise ValueError('; '.join(errors))
    return sc


def goal_pose(sc):
    """
    Return the object's table-frame pose ``(x, y, yaw)`` after the scenario's goal turn.

    The turn is ``goal.angle`` about ``goal.rotation_centre`` (object frame at the initial
    pose): with the default scenario, +60 deg about (0, -0.25) from (0.5, 0, 0):

    >>> [round(v, 4) for v in goal_pose(load_scenario('default'))]
    [0.2835, -0.125, 1.0472]
    """
    start = np.asarray(sc.initial_pose, float)
    centre = se2_apply(tuple(start), sc.goal_centre[None])[0]
    return tuple(float(v) for v in rotate_pose(start, centre, sc.goal_angle))


def camera_model(raw):
    """
    Return ``(width, height, fx, fy, cx, cy)`` of a scenario's camera [px].

    Keys the scenario's ``camera`` lacks take the defaults of ``default.yaml`` (640 x 480,
    f = 554.26 px, the principal point at the image centre).

    >>> camera_model({})
    (640, 480, 554.26, 554.26, 320.0, 240.0)
    """
    cam = (raw or {}).get('camera') or {}
    width, height = int(cam.get('width', 640)), int(cam.get('height', 480))
    return (width, height, float(cam.get('fx', 554.26)), float(cam.get('fy', 554.26)),
            float(cam.get('cx', width / 2)), float(cam.get('cy', height / 2)))


def geometry_errors(sc):
    """
    Every way ``sc``'s geometry cannot work, one line each (empty: none found).

    The camera must be above the object's top (a wrist camera at the lowest TCP height, its
    offset along the TCP's z into the table) and a fixed one must have the object in view;
    the object (its frame's origin) must be inside the workspace at the initial pose and
    after the goal turn (the workspace bounds the TCP and the fingers: a footprint's edge
    may reach past it).
    A camera ``offset`` of ``[0, 0, 0.3]`` (the sign flipped) puts it under the table.
    """
    raw = sc.raw or {}
    cam, ws = raw.get('camera') or {}, raw.get('workspace') or {}
    errors = []
    top = sc.height
    if cam.get('mount', 'wrist') == 'wrist':
        off = np.asarray(cam.get('offset', CAMERA_OFFSET), float)
        z_lo = float((ws.get('z') or (MIN_TCP_Z, 0.5))[0])
        cam_z = z_lo - off[2]      # the TCP's z points down, into the table
        if cam_z <= top:
            errors.append(f'camera.offset {off.tolist()}: with the fingertips at '
                          f'{z_lo:.3f} m the wrist camera is at {cam_z:.3f} m, not above the '
                          f"object's top ({top:.3f} m); the TCP's z points into the table, so "
                          'a camera above the fingers has a negative z offset')
    else:
        pos = np.asarray(cam.get('fixed_position', CAMERA_FIXED), float)
        depth = pos[2] - top
        if depth <= 0:
            errors.append(f'camera.fixed_position {pos.tolist()}: at {pos[2]:.3f} m, not above '
                          f"the object's top ({top:.3f} m)")
        else:
            w, h, fx, fy, cx, cy = camera_model(raw)
            f = min(fx, fy)
            reach = np.hypot(max(cx, w - cx), max(cy, h - cy))   # the image's far corner
            r = float(np.hypot(sc.initial_pose[0] - pos[0], sc.initial_pose[1] - pos[1]))
            if r * f / depth > reach:
                errors.append(f'camera.fixed_position {pos.tolist()}: the object at '
                              f'{sc.initial_pose[:2]} is {r:.3f} m off its axis, outside '
                              'its view')
    bounds = [tuple(float(v) for v in ws.get(k, d)) for k, d in zip('xy', WORKSPACE_XY)]
    for what, pose in (('object.initial_pose', sc.initial_pose),
                       ('the goal (goal.rotation_centre, goal.angle)', goal_pose(sc))):
        for k, (lo, hi) in enumerate(bounds):
            if not lo <= pose[k] <= hi:
                errors.append(f'{what}: the object at ({pose[0]:.3f}, {pose[1]:.3f}) m is '
                              f'outside workspace.{"xy"[k]} [{lo}, {hi}]')
    return errors


def _cell_centres(polygon, grid, cells):
    """Centres ``(k, 2)`` of grid cells ``(row, col)`` over the polygon's bounding box."""
    rows, cols = (int(v) for v in grid)
    lo = polygon.vertices.min(axis=0)
    hi = polygon.vertices.max(axis=0)
    if len(cells) and (cells.min() < 0 or np.any(cells >= [rows, cols])):
        raise ValueError(f'lead block cell outside the {rows}x{cols} grid')
    size = (hi - lo) / [cols, rows]
    return lo + (cells[:, ::-1] + 0.5) * size


def goal_from_displacement(displacement):
    """Return ``(centre, angle)`` of an SE(2) displacement (``centre`` ``None``: translation)."""
    return fixed_point(displacement), float(displacement[2])


def displacement_twist(displacement):
    """
    Planar twist ``(3,)`` that carries the object along ``displacement`` (object frame).

    A rotation turns about the displacement's fixed point; a pure translation (ZMTEP) moves
    along ``(dx, dy)``.
    """
    centre, angle = goal_from_displacement(displacement)
    if centre is None:
        return translation_twist(displacement[:2])
    return twist_about(centre, float(np.sign(angle)))
