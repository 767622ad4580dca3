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
The pybullet world: the object on its feet, the table, the gripper on an arm stand-in, a camera.

Frames (REP 103/105): ``table`` is the fixed world frame, z up, the table surface at z = 0; the
object frame is the scenario's footprint frame at table level; the TCP frame sits between the
finger axes at the fingertips and is top-down (:mod:`tecpush_ros.core.frames`): z along the
fingers toward the fingertips, y along the jaw from finger 1 to finger 2, heading ``yaw`` about
the table's z; the camera frame is an optical frame (z forward, x right, y down).

Physics choices, measured by ``bench sim``:

- pybullet's friction (pyramid by default, ``enableConeFriction`` or not) misses Coulomb's law
  for several sliding feet, so the table is frictionless to pybullet and
  :func:`tecpush_ros.sim.friction.implicit_coulomb` applies ``mu_g N_i`` at each foot in contact,
  with the scenario's rigid-plate loads ``N_i`` (``friction_model='coulomb'``).
  ``friction_model='pybullet'`` keeps pybullet's cone friction for comparison.
- Pusher-object friction is pybullet's cone friction with coefficient ``mu_p``.
- The arm stand-in is a constraint of bounded force pulling the gripper's base toward a target
  that moves toward the commanded TCP pose at bounded linear and angular speed; the fingers are
  position-controlled prismatic joints of bounded force.
"""

from dataclasses import dataclass
import math
import os

import cv2
import numpy as np
import pybullet
from pybullet_utils import bullet_client
from tecpush_ros.core.frames import (matrix_quaternion, quaternion_matrix, top_down_rotation,
                                     yaw_rotation)
from tecpush_ros.core.geometry import se2_apply, wrap_angle
from tecpush_ros.core.scenario import share_directory
from tecpush_ros.core.tracking import intrinsics
from tecpush_ros.sim.friction import implicit_coulomb
from tecpush_ros.sim.render import cylinder_polygon, Face, prism_faces, procedural_texture
from tecpush_ros.sim.render import RgbdRenderer

FOOT_CONTACT_TOL = 1e-3   # [m] a foot further above the table than this carries no friction
MIN_TCP_Z = 0.002           # [m] lowest fingertip height: the fingers never touch the table


class SetpointRefused(ValueError):
    """A commanded setpoint outside the arm's workspace or the gripper's stroke."""


@dataclass
class SimSettings:
    """Simulator settings of a scenario (its ``sim``, ``camera``, ``gripper`` keys)."""

    time_step: float = 1.0 / 240.0
    friction_model: str = 'coulomb'
    max_speed: float = 0.25            # [m/s] TCP target speed limit
    max_angular_speed: float = 2.0     # [rad/s]
    max_force: float = 80.0            # [N] arm stand-in force bound
    finger_force: float = 40.0         # [N] per finger
    finger_speed: float = 0.1          # [m/s] per finger
    finger_height: float = 0.04        # [m]
    camera_mount: str = 'wrist'
    camera_offset: tuple = (0.0, 0.0, -0.30)       # wrist: camera in the TCP frame [m]
    camera_fixed: tuple = (0.55, 0.0, 0.60)        # fixed: camera above the table [m]
    camera_noise: float = 0.0          # std of additive colour noise [0-255]
    workspace_z: tuple = (MIN_TCP_Z, 0.5)

    @classmethod
    def from_scenario(cls, sc, **overrides):
        """Read the settings from a scenario's raw mapping; ``overrides`` win."""
        raw = sc.raw or {}
        sim, cam, grip = raw.get('sim', {}) or {}, raw.get('camera', {}) or {}, raw['gripper']
        kw = {k: v for k, v in sim.items() if k in cls.__dataclass_fields__}
        kw['finger_height'] = float(grip.get('finger_height', cls.finger_height))
        kw['camera_mount'] = cam.get('mount', cls.camera_mount)
        for key, attr in (('offset', 'camera_offset'), ('fixed_position', 'camera_fixed')):
            if key in cam:
                kw[attr] = tuple(float(v) for v in cam[key])
        kw['camera_noise'] = float(cam.get('noise', 0.0))
        if 'z' in (raw.get('workspace') or {}):
            kw['workspace_z'] = tuple(float(v) for v in raw['workspace']['z'])
        kw.update({k: v for k, v in overrides.items() if v is not None})
        s = cls(**kw)
        if s.friction_model not in ('coulomb', 'pybullet'):
            raise ValueError('friction_model must be coulomb or pybullet, not '
                             f'{s.friction_model!r}')
        if s.camera_mount not in ('wrist', 'fixed'):
            raise ValueError(f'camera mount must be wrist or fixed, not {s.camera_mount!r}')
        for name in ('time_step', 'max_speed', 'max_angular_speed', 'max_force', 'finger_force',
                     'finger_speed', 'finger_height'):
            v = float(getattr(s, name))
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f'sim setting {name} must be a positive number, got {v}')
        return s


def polygon_inertia(vertices):
    """
    Area [m^2], centroid ``(2,)`` and polar moment of area about the centroid [m^4].

    >>> a, c, j = polygon_inertia([[0, 0], [2, 0], [2, 1], [0, 1]])
    >>> round(a, 6), c.tolist(), round(j, 6)   # 2 x 1: (2 * 1) (4 + 1) / 12
    (2.0, [1.0, 0.5], 0.833333)
    """
    v = np.asarray(vertices, dtype=float)
    x, y = v[:, 0], v[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    area = cr.sum() / 2.0
    c = np.array([((x + xn) * cr).sum(), ((y + yn) * cr).sum()]) / (6.0 * area)
    j0 = (cr * (x * x + x * xn + xn * xn + y * y + y * yn + yn * yn)).sum() / 12.0
    return float(abs(area)), c, float(abs(j0) - abs(area) * float(c @ c))


def pose_matrix(position, quaternion):
    """4x4 homogeneous matrix of a position and an (x, y, z, w) quaternion."""
    T = np.eye(4)
    T[:3, :3] = quaternion_matrix(quaternion)
    T[:3, 3] = position
    return T


def yaw_of(quaternion):
    """Heading [rad] of the x axis of an (x, y, z, w) quaternion's frame about the table's z."""
    R = quaternion_matrix(quaternion)
    return math.atan2(R[1, 0], R[0, 0])


def _quat_yaw(yaw):
    return tuple(matrix_quaternion(yaw_rotation(yaw)))


def _quat_tcp(yaw):
    """Quaternion of the top-down TCP with heading ``yaw``."""
    return tuple(matrix_quaternion(top_down_rotation(yaw)))


class SimWorld:
    """
    A deterministic, headless pybullet world of one scenario.

    Call :meth:`step` to advance ``time`` by ``settings.time_step``; command the gripper with
    :meth:`command_tcp` and :meth:`command_stroke`; read state with the accessors; render the
    camera with :meth:`render`.  :meth:`close` frees the physics client.
    """

    def __init__(self, scenario, settings=None, seed=0):
        """Build the world of ``scenario`` (a :class:`~tecpush_ros.core.scenario.Scenario`)."""
        self.sc = scenario
        self.settings = settings or SimSettings.from_scenario(scenario)
        self.seed = int(seed)
        self.p = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        self._texture = self._load_texture()
        cam = scenario.raw.get('camera', {}) or {}
        self.width, self.height = int(cam.get('width', 640)), int(cam.get('height', 480))
        self.K = intrinsics(float(cam.get('fx', 554.26)), float(cam.get('fy', 554.26)),
                            float(cam.get('cx', self.width / 2)),
                            float(cam.get('cy', self.height / 2)))
        self.renderer = RgbdRenderer(self.K, self.width, self.height)
        ws = scenario.raw.get('workspace', {}) or {}
        self.workspace = (tuple(ws.get('x', (-1.0, 1.0))), tuple(ws.get('y', (-1.0, 1.0))),
                          self.settings.workspace_z)
        self._build()
        self.reset()

    # -- construction ---------------------------------------------------------------------
    def _load_texture(self):
        obj = self.sc.raw['object']
        spec = obj.get('texture', 'procedural')
        lo = self.sc.polygon.vertices.min(axis=0)
        hi = self.sc.polygon.vertices.max(axis=0)
        w = 512
        h = max(8, int(round(w * (hi[1] - lo[1]) / (hi[0] - lo[0]))))
        if spec == 'procedural':
            img = procedural_texture((h, w), int(obj.get('texture_seed', 0)))
        else:
            path = spec if os.path.isabs(spec) else os.path.join(share_directory(), spec)
            bgr = cv2.imread(path, cv2.IMREAD_COLOR)
            if bgr is None:
                raise ValueError(f'object texture {spec!r} is not a readable image ({path})')
            img = cv2.resize(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), (w, h))
        # Texture pixel (col, row) -> object (x, y): columns along +x, rows along -y.
        self._tex_map = np.array([[(hi[0] - lo[0]) / w, 0.0, lo[0]],
                                  [0.0, -(hi[1] - lo[1]) / h, hi[1]],
                                  [0.0, 0.0, 1.0]])
        return img

    def _build(self):
        p, sc, st = self.p, self.sc, self.settings
        p.setGravity(0, 0, -9.80665)
        p.setTimeStep(st.time_step)
        p.setPhysicsEngineParameter(enableConeFriction=1, deterministicOverlappingPairs=1)
        plane = p.createCollisionShape(p.GEOM_PLANE)
        self.table = p.createMultiBody(0, plane)
        mu_table = sc.mu_g if st.friction_model == 'pybullet' else 0.0
        p.changeDynamics(self.table, -1, lateralFriction=mu_table)

        com = sc.com
        self.com = com
        foot_h = float(sc.raw['object']['feet'].get('height', 0.004))
        self.foot_height = foot_h
        self.top_z = float(sc.height)
        r = float(sc.foot_radius)
        self.com_z = 0.5 * (foot_h + self.top_z)
        poly = sc.polygon.vertices - com
        zlo, zhi = foot_h - self.com_z, self.top_z - self.com_z
        verts = [[x, y, z] for z in (zlo, zhi) for x, y in poly]
        box = p.createCollisionShape(p.GEOM_MESH, vertices=verts)
        sphere = p.createCollisionShape(p.GEOM_SPHERE, radius=r)
        area, _, j_area = polygon_inertia(sc.polygon.vertices)
        m = sc.total_mass
        d_box = sc.polygon.centroid - com
        iz = sc.box_mass * (j_area / area + d_box @ d_box) + float(
            (sc.lead_masses * np.sum((sc.lead_positions - com) ** 2, axis=1)).sum())
        self.mass = np.array([m, m, iz])
        n = len(sc.feet)
        foot_mass = 1e-6
        self.obj = p.createMultiBody(
            baseMass=m, baseCollisionShapeIndex=box, basePosition=[0, 0, 1],
            linkMasses=[foot_mass] * n, linkCollisionShapeIndices=[sphere] * n,
            linkVisualShapeIndices=[-1] * n,
            linkPositions=[[fx - com[0], fy - com[1], r - self.com_z] for fx, fy in sc.feet],
            linkOrientations=[[0, 0, 0, 1]] * n, linkInertialFramePositions=[[0, 0, 0]] * n,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * n, linkParentIndices=[0] * n,
            linkJointTypes=[p.JOINT_FIXED] * n, linkJointAxis=[[0, 0, 1]] * n)
        hz = self.top_z - foot_h
        p.changeDynamics(self.obj, -1, lateralFriction=1.0,
                         localInertiaDiagonal=[iz / 2 + m * hz * hz / 12] * 2 + [iz],
                         linearDamping=0.0, angularDamping=0.0)
        for j in range(n):
            p.changeDynamics(self.obj, j, lateralFriction=1.0)

        # The gripper: a base at the (top-down) TCP held by the arm constraint, two prismatic
        # fingers reaching up from the fingertips (TCP -z), finger 1 along -y, finger 2 along +y.
        g = sc.gripper
        fh = st.finger_height
        cyl = p.createCollisionShape(p.GEOM_CYLINDER, radius=g.finger_radius, height=fh)
        self.hand = p.createMultiBody(
            baseMass=0.5, baseCollisionShapeIndex=-1, basePosition=[0.5, 0, 0.3],
            linkMasses=[0.05, 0.05], linkCollisionShapeIndices=[cyl, cyl],
            linkVisualShapeIndices=[-1, -1],
            linkPositions=[[0, 0, -fh / 2], [0, 0, -fh / 2]],
            linkOrientations=[[0, 0, 0, 1]] * 2, linkInertialFramePositions=[[0, 0, 0]] * 2,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * 2, linkParentIndices=[0, 0],
            linkJointTypes=[p.JOINT_PRISMATIC] * 2, linkJointAxis=[[0, -1, 0], [0, 1, 0]])
        for j in (0, 1):
            p.changeDynamics(self.hand, j, lateralFriction=sc.mu_p, jointLowerLimit=0.0,
                             jointUpperLimit=g.max_stroke / 2)
        self.arm = p.createConstraint(self.hand, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0],
                                      [0, 0, 0], [0.5, 0, 0.3])

    # -- state ---------------------------------------------------------------------------
    def reset(self):
        """Return to the scenario's initial state: object at rest, gripper parked and open."""
        p, sc = self.p, self.sc
        x, y, yaw = sc.initial_pose
        c = se2_apply((x, y, yaw), self.com[None])[0]
        p.resetBasePositionAndOrientation(self.obj, [c[0], c[1], self.com_z], _quat_yaw(yaw))
        p.resetBaseVelocity(self.obj, [0, 0, 0], [0, 0, 0])
        park = self.park_pose()
        self._target = np.array(park, dtype=float)
        self._command = np.array(park, dtype=float)
        p.resetBasePositionAndOrientation(self.hand, park[:3], _quat_tcp(park[3]))
        p.resetBaseVelocity(self.hand, [0, 0, 0], [0, 0, 0])
        self._stroke_cmd = self.sc.gripper.max_stroke
        for j in (0, 1):
            p.resetJointState(self.hand, j, self._stroke_cmd / 2, 0.0)
        self._apply_commands()
        self.time = 0.0
        self.steps = 0
        self._q_guess = None
        self._v_friction = None
        self.ground_wrench = np.zeros(3)
        self._slip_ref = [None, None]
        self._slip = [0.0, 0.0]
        self._rng = np.random.default_rng(self.seed)
        # Settle the object onto its feet.
        for _ in range(int(0.05 / self.settings.time_step)):
            self.step()
        self.time = 0.0
        self.steps = 0

    def park_pose(self):
        """Parked TCP ``(x, y, z, yaw)``: above the object's initial pose, clear of it."""
        x, y, yaw = self.sc.initial_pose
        return (x, y, self.top_z + 0.06, 0.0)

    def close(self):
        """Disconnect the physics client."""
        if self.p is not None:
            self.p.disconnect()
            self.p = None

    def object_pose(self):
        """Object-frame pose ``(x, y, yaw)`` in the table frame."""
        pos, q = self.p.getBasePositionAndOrientation(self.obj)
        yaw = yaw_of(q)
        c, s = math.cos(yaw), math.sin(yaw)
        cx, cy = self.com
        return (pos[0] - (c * cx - s * cy), pos[1] - (s * cx + c * cy), yaw)

    def object_matrix(self):
        """4x4 pose of the object frame (at table level) in the table frame."""
        pos, q = self.p.getBasePositionAndOrientation(self.obj)
        T = pose_matrix(pos, q)
        off = np.eye(4)
        off[:3, 3] = [-self.com[0], -self.com[1], -self.com_z]
        return T @ off

    def object_twist(self):
        """Planar CoM twist ``(vx, vy, wz)`` in table axes [m/s, m/s, rad/s]."""
        v, w = self.p.getBaseVelocity(self.obj)
        return np.array([v[0], v[1], w[2]])

    def tcp_pose(self):
        """Measured TCP ``(x, y, z, yaw)`` in the table frame (yaw: heading of TCP x)."""
        pos, q = self.p.getBasePositionAndOrientation(self.hand)
        return (pos[0], pos[1], pos[2], yaw_of(q))

    def tcp_matrix(self):
        """4x4 measured TCP pose in the table frame."""
        return pose_matrix(*self.p.getBasePositionAndOrientation(self.hand))

    def stroke(self):
        """Measured stroke [m]: the distance between the finger axes."""
        return float(sum(self.p.getJointState(self.hand, j)[0] for j in (0, 1)))

    def finger_joint_states(self):
        """Joint positions [m], velocities [m/s] and efforts [N] of the two fingers."""
        st = [self.p.getJointState(self.hand, j) for j in (0, 1)]
        return [s[0] for s in st], [s[1] for s in st], [s[3] for s in st]

    def finger_centres(self):
        """Finger axis positions ``(2, 2)`` in the table frame."""
        return np.array([self.p.getLinkState(self.hand, j)[0][:2] for j in (0, 1)])

    # -- commands ------------------------------------------------------------------------
    def command_tcp(self, x, y, z, yaw):
        """
        Set the TCP setpoint ``(x, y, z, yaw)`` (table frame).

        Raises :class:`SetpointRefused` outside the workspace; the last setpoint stays.
        """
        vals = (x, y, z, yaw)
        if not all(math.isfinite(float(v)) for v in vals):
            raise SetpointRefused(f'setpoint {vals} is not finite')
        for name, v, (lo, hi) in zip('xyz', (x, y, z), self.workspace):
            if not lo <= v <= hi:
                raise SetpointRefused(f'setpoint {name} = {v:.3f} m is outside the workspace '
                                      f'[{lo:.3f}, {hi:.3f}] m')
        self._command = np.array([x, y, z, yaw], dtype=float)

    def command_stroke(self, stroke):
        """Set the stroke [m]; raises :class:`SetpointRefused` outside the gripper's range."""
        g = self.sc.gripper
        if not (math.isfinite(stroke) and g.effective_min_stroke <= stroke <= g.max_stroke):
            raise SetpointRefused(f'stroke {stroke} m is outside [{g.effective_min_stroke:.3f}, '
                                  f'{g.max_stroke:.3f}] m')
        self._stroke_cmd = float(stroke)

    def _apply_commands(self):
        p, st = self.p, self.settings
        h = st.time_step
        d = self._command[:3] - self._target[:3]
        n = float(np.linalg.norm(d))
        lim = st.max_speed * h
        self._target[:3] += d if n <= lim else d * (lim / n)
        dy = wrap_angle(self._command[3] - self._target[3])
        self._target[3] += float(np.clip(dy, -st.max_angular_speed * h, st.max_angular_speed * h))
        p.changeConstraint(self.arm, jointChildPivot=self._target[:3].tolist(),
                           jointChildFrameOrientation=_quat_tcp(self._target[3]),
                           maxForce=st.max_force)
        for j in (0, 1):
            p.setJointMotorControl2(self.hand, j, p.POSITION_CONTROL,
                                    targetPosition=self._stroke_cmd / 2, force=st.finger_force,
                                    maxVelocity=st.finger_speed)

    # -- stepping ------------------------------------------------------------------------
    def _ground_friction(self):
        """Apply one step of Coulomb friction at the feet; store its wrench (object frame)."""
        p, h = self.p, self.settings.time_step
        pos, q = p.getBasePositionAndOrientation(self.obj)
        R = np.array(p.getMatrixFromQuaternion(q)).reshape(3, 3)
        feet = np.column_stack([self.sc.feet - self.com,
                                np.full(len(self.sc.feet), float(self.sc.foot_radius)
                                        - self.com_z)])
        world = feet @ R.T + pos
        active = world[:, 2] - self.sc.foot_radius < FOOT_CONTACT_TOL
        weights = self.sc.support_weights * active
        v, w = p.getBaseVelocity(self.obj)
        now = np.array([v[0], v[1], w[2]])
        # Backward Euler over the whole step: friction is evaluated at the velocity the step
        # ends with, predicted from the impulse the other forces (pusher, drive) gave the
        # previous step.  Evaluating it at the start of the step instead (plain splitting)
        # turns the twist by up to h mu_g g / |v| and gave 40-75 % moment errors.
        a = now if self._v_friction is None else 2.0 * now - self._v_friction
        offsets = (world - pos)[:, :2]
        qn = implicit_coulomb(a, self.mass, h, offsets, weights, guess=self._q_guess)
        self._q_guess = qn
        vf = now + (qn - a)
        self._v_friction = vf
        p.resetBaseVelocity(self.obj, [vf[0], vf[1], v[2]], [w[0], w[1], vf[2]])
        imp = self.mass * (qn - a) / h
        # Wrench about the object-frame origin, object axes.
        yaw = yaw_of(q)
        c, s = math.cos(yaw), math.sin(yaw)
        f = np.array([c * imp[0] + s * imp[1], -s * imp[0] + c * imp[1]])
        m = imp[2] + self.com[0] * f[1] - self.com[1] * f[0]
        self.ground_wrench = np.array([f[0], f[1], m])

    def step(self, n=1):
        """Advance the world by ``n`` time steps."""
        for _ in range(int(n)):
            self._apply_commands()
            if self.settings.friction_model == 'coulomb':
                self._ground_friction()
            self.p.stepSimulation()
            self.steps += 1
            self.time = self.steps * self.settings.time_step
            self._track_slip()

    def contact_wrench(self):
        """Total finger force ``(2,)`` [N] and moment [N m] about the object origin (table)."""
        origin = self.object_matrix()[:2, 3]
        total = np.zeros(3)
        for j in (0, 1):
            for c in self.p.getContactPoints(self.hand, self.obj, linkIndexA=j):
                # contactNormalOnB points from the object (B) to the finger (A), so the normal
                # force on the object is -normalForce n; pybullet's lateral friction terms
                # (force times direction) are the friction force on B, the object: measured
                # against the object's momentum balance (test_contact_wrench_...).
                f = -c[9] * np.asarray(c[7]) + c[10] * np.asarray(c[11]) \
                    + c[12] * np.asarray(c[13])
                r = np.asarray(c[6])[:2] - origin
                total += [f[0], f[1], r[0] * f[1] - r[1] * f[0]]
        return total

    def _track_slip(self):
        """Slip: how far each finger's axis has moved over the object since it touched it."""
        touching = [bool(self.p.getContactPoints(self.hand, self.obj, linkIndexA=j))
                    for j in (0, 1)]
        if not any(touching) and all(r is None for r in self._slip_ref):
            return
        T = np.linalg.inv(self.object_matrix())
        centres = self.finger_centres()
        for j in (0, 1):
            if not touching[j]:
                self._slip_ref[j] = None
                self._slip[j] = 0.0
                continue
            local = T[:2, :2] @ centres[j] + T[:2, 3]
            if self._slip_ref[j] is None:
                self._slip_ref[j] = local
            self._slip[j] = float(np.linalg.norm(local - self._slip_ref[j]))

    def slip(self):
        """Largest slip [m] of a finger in contact since it touched (0 with no contact)."""
        return max(self._slip)

    def fingers_in_contact(self):
        """Which fingers touch the object."""
        return [r is not None for r in self._slip_ref]

    # -- camera --------------------------------------------------------------------------
    def camera_matrix(self):
        """4x4 pose of the camera's optical frame in the table frame."""
        st = self.settings
        if st.camera_mount == 'wrist':   # optical axes are the TCP's: z down, y along the jaw
            off = np.eye(4)
            off[:3, 3] = st.camera_offset
            return self.tcp_matrix() @ off
        T = np.eye(4)
        T[:3, :3] = top_down_rotation(0.0)   # looking down, x along the table's x
        T[:3, 3] = st.camera_fixed
        return T

    def scene_faces(self):
        """Return the faces the camera can see: the object's top and sides, the fingers."""
        sc = self.sc
        T = self.object_matrix()
        obj_faces = prism_faces(sc.polygon.vertices, self.foot_height, self.top_z, (200, 190, 170),
                                self._texture, self._tex_map)
        faces = [_transform_face(f, T) for f in obj_faces]
        tz = self.tcp_pose()[2]
        for c in self.finger_centres():
            faces += prism_faces(cylinder_polygon(c, sc.gripper.finger_radius, 12), tz,
                                 tz + self.settings.finger_height, (60, 60, 70))
        return faces

    def render(self):
        """Return ``(rgb, depth, T_table_cam)``: uint8 ``(h, w, 3)``, float32 metres, 4x4."""
        T = self.camera_matrix()
        rgb, depth = self.renderer.render(T, self.scene_faces())
        if self.settings.camera_noise > 0:
            noise = self._rng.normal(0.0, self.settings.camera_noise, rgb.shape)
            rgb = np.clip(rgb + noise, 0, 255).astype(np.uint8)
        return rgb, depth, T


def _transform_face(face, T):
    """Face moved by the 4x4 transform ``T``."""
    v = face.vertices @ T[:3, :3].T + T[:3, 3]
    out = Face(v, T[:3, :3] @ face.normal, face.colour, face.texture)
    if face.texture_to_plane is not None:
        out.texture_to_plane = T @ face.texture_to_plane
    return out
