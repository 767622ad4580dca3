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

Physics choices, measured by ``bench sim`` on signals the friction code does not compute
(:mod:`tecpush_ros.bench.fidelity`):

- pybullet's friction (pyramid by default, ``enableConeFriction`` or not) misses Coulomb's law
  for several sliding feet, so the table is frictionless to pybullet and
  :func:`tecpush_ros.sim.friction.implicit_coulomb` gives the feet Coulomb friction
  ``mu_g N_i`` (``friction_model='coulomb'``).  The friction wrench acts at table level (so it
  tips the object as real friction does) and is coupled with the other contacts of the same step:
  while the fingers are near the object the step is solved to a fixed point (save the state,
  step with the friction wrench ``W``, read the velocity ``v`` pybullet ends with, friction of the
  free velocity ``a = v - h W / M``, restore, repeat until ``W`` stops changing); without
  finger contact the free velocity is known in closed form.  ``friction_model='pybullet'``
  keeps pybullet's cone friction for comparison.
- Normal loads ``N_i`` are those pybullet's contact solve gives the feet, which are compliant
  (``foot_stiffness``, ``foot_damping``) so that the load distribution is determinate and the
  pushing force's moment moves weight onto the leading feet; ``normal_loads='rigid_plate'`` uses
  the scenario's static loads instead (the selector's model), for comparison.
- The object's collision mesh has no collision margin: its surface is the polygon.
- Pusher-object friction is pybullet's cone friction with coefficient ``mu_p`` and friction
  anchors (its slip onset is atan(mu_p) to 0.08 deg, ``bench sim``).
- The arm stand-in is a constraint of bounded force pulling the gripper's base toward a target
  that moves toward the commanded TCP pose at bounded linear and angular speed; the fingers are
  position-controlled prismatic joints of bounded force that mirror each other about the TCP.

One module: :class:`SimWorld` is one pybullet client whose object, feet, gripper, arm, camera
and ground friction are stepped together (the friction is coupled with the contacts in each
step's fixed point).
"""

from collections import deque
from dataclasses import dataclass, field
import math

import cv2
import numpy as np
import pybullet
from pybullet_utils import bullet_client
from tecpush_ros.core.camera import intrinsics
from tecpush_ros.core.frames import (matrix_quaternion, quaternion_matrix, tcp_quaternion,
                                     top_down_rotation, yaw_rotation)
from tecpush_ros.core.geometry import se2_apply, wrap_angle
from tecpush_ros.core.scenario import (CAMERA_FIXED, camera_model, CAMERA_OFFSET, MIN_TCP_Z,
                                       texture_path)
from tecpush_ros.sim import quiet
from tecpush_ros.sim.fingers import (check_setpoint, check_stroke, scenario_workspace,
                                     SetpointRefused, SlipTracker)
from tecpush_ros.sim.friction import implicit_coulomb
from tecpush_ros.sim.render import cylinder_polygon, Face, prism_faces, procedural_texture
from tecpush_ros.sim.render import RgbdRenderer
from tecpush_ros.sim.sensors import ForceSensorModel, WristForceSensor

FOOT_CONTACT_TOL = 1e-3     # [m] a foot further above the table than this carries no friction
FINGER_TOUCH_TOL = 1e-4     # [m] a finger this close to the object touches it (slip is tracked)
STALE_NORMAL_COS = 0.5      # a touching finger point whose normal is 60 deg or more off
#                             the polygon's outward normal at the finger is stale
STREAM_PERIOD = 0.25        # [s] setpoints closer than this in time are a stream
STREAM_DELAY = 0.1          # [s] a stream is replayed at least this far behind its setpoints
STREAM_MARGIN = 0.03        # [s] ... and at least this far behind the latest one to arrive
STREAM_MAX_DELAY = 0.3      # [s] ... and never further behind than this
CONTACT_SLOP = 1e-5         # [m] pybullet's allowed penetration: a foot at rest sinks N / k + this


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
    camera_offset: tuple = CAMERA_OFFSET   # wrist: camera in the TCP frame [m]
    camera_fixed: tuple = CAMERA_FIXED     # fixed: camera above the table [m]
    camera_noise: float = 0.0          # std of additive colour noise [0-255]
    workspace_z: tuple = (MIN_TCP_Z, 0.5)
    normal_loads: str = 'pybullet'     # pybullet (its contact solve) or rigid_plate (static)
    foot_stiffness: float = 1.0e4      # [N/m] per foot
    foot_damping: float = 30.0         # [N s/m] per foot
    solver_iterations: int = 200       # pybullet's constraint solver, residual 1e-10
    friction_tol: float = 1e-4         # fixed point: change of W relative to sum(mu_g N_i)
    friction_max_iter: int = 8
    arm: str = 'none'                  # none (a floating gripper) or panda (pybullet_data's)
    arm_base: tuple = (0.0, 0.0, 0.0)  # [m, m, rad] the arm's base on the table
    arm_torque_scale: float = 1.0      # of the Panda's joint torque limits
    force_sensor: ForceSensorModel = field(default_factory=ForceSensorModel)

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
        arm = raw.get('arm') or {}
        if arm:
            kw['arm'] = str(arm.get('model', 'none'))
            kw['arm_base'] = tuple(float(v) for v in arm.get('base', cls.arm_base))
            kw['arm_torque_scale'] = float(arm.get('torque_scale', 1.0))
        if raw.get('force_sensor'):
            kw['force_sensor'] = ForceSensorModel(**{k: float(v) for k, v in raw[
                'force_sensor'].items()})
        if 'z' in (raw.get('workspace') or {}):
            kw['workspace_z'] = tuple(float(v) for v in raw['workspace']['z'])
        kw.update({k: v for k, v in overrides.items() if v is not None})
        s = cls(**kw)
        if s.friction_model not in ('coulomb', 'pybullet'):
            raise ValueError('friction_model must be coulomb or pybullet, not '
                             f'{s.friction_model!r}')
        if s.normal_loads not in ('pybullet', 'rigid_plate'):
            raise ValueError('normal_loads must be pybullet or rigid_plate, not '
                             f'{s.normal_loads!r}')
        if s.arm not in ('none', 'panda'):
            raise ValueError(f'arm must be none or panda, not {s.arm!r}')
        if s.camera_mount not in ('wrist', 'fixed'):
            raise ValueError(f'camera mount must be wrist or fixed, not {s.camera_mount!r}')
        for name in ('time_step', 'max_speed', 'max_angular_speed', 'max_force', 'finger_force',
                     'finger_speed', 'finger_height', 'foot_stiffness', 'foot_damping',
                     'friction_tol', 'solver_iterations', 'friction_max_iter'):
            v = float(getattr(s, name))
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f'sim setting {name} must be a positive number, got {v}')
        for name in ('solver_iterations', 'friction_max_iter'):
            v = getattr(s, name)
            if int(v) != v or v < 1:
                raise ValueError(f'sim setting {name} must be a whole number >= 1, got {v}')
            setattr(s, name, int(v))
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
    x, y, z, w = quaternion
    return math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))


def _quat_yaw(yaw):
    return tuple(matrix_quaternion(yaw_rotation(yaw)))


class BoundClient(bullet_client.BulletClient):
    """
    pybullet's ``BulletClient`` that binds each function once, not at every call.

    ``BulletClient.__getattr__`` wraps a pybullet function in a new ``functools.partial`` with
    the client's id each time it is looked up, some 40 lookups a simulated step: binding each
    once took ``bench robust --quick`` from 26.8 to 24.7 s of CPU time.  The first lookup's
    binding is kept as an attribute (``disconnect`` excepted, whose lookup ends the client).
    """

    def __getattr__(self, name):
        """Bind ``name`` as ``BulletClient`` does and keep it."""
        attribute = super().__getattr__(name)
        if name != 'disconnect':
            self.__dict__[name] = attribute
        return attribute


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
        with quiet(1):      # its "argv[0]=" on stdout
            self.p = BoundClient(connection_mode=pybullet.DIRECT)
        self._texture = self._load_texture()
        self.width, self.height, *pinhole = camera_model(scenario.raw)
        self.K = intrinsics(*pinhole)
        self.renderer = RgbdRenderer(self.K, self.width, self.height)
        self.workspace = scenario_workspace(scenario, self.settings.workspace_z)
        # the wrist force-torque sensor: its bias drawn once a world (seeded)
        self.force_sensor = WristForceSensor(self.settings.force_sensor, self.seed)
        self._build()
        self.reset()

    # -- construction ---------------------------------------------------------------------
    def _load_texture(self):
        obj = self.sc.raw['object']
        path = texture_path(self.sc)
        lo = self.sc.polygon.vertices.min(axis=0)
        hi = self.sc.polygon.vertices.max(axis=0)
        w = 512
        h = max(8, int(round(w * (hi[1] - lo[1]) / (hi[0] - lo[0]))))
        if path is None:
            img = procedural_texture((h, w), int(obj.get('texture_seed', 0)))
        else:
            bgr = cv2.imread(path, cv2.IMREAD_COLOR)
            if bgr is None:
                raise ValueError(f'object texture {obj["texture"]!r} is not a readable image '
                                 f'({path})')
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
        p.setPhysicsEngineParameter(enableConeFriction=1, deterministicOverlappingPairs=1,
                                    numSolverIterations=int(st.solver_iterations),
                                    solverResidualThreshold=1e-10, contactSlop=CONTACT_SLOP)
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
        # Compliant feet sink by their static load over their stiffness (and the solver's slop):
        # they are mounted that much lower, so that the object at rest stands at its height.
        sink = sc.support_loads / float(st.foot_stiffness) + CONTACT_SLOP
        self._foot_z = r - self.com_z - sink    # foot centres below the CoM [m]
        self.obj = p.createMultiBody(
            baseMass=m, baseCollisionShapeIndex=box, basePosition=[0, 0, 1],
            linkMasses=[foot_mass] * n, linkCollisionShapeIndices=[sphere] * n,
            linkVisualShapeIndices=[-1] * n,
            linkPositions=[[fx - com[0], fy - com[1], fz]
                           for (fx, fy), fz in zip(sc.feet, self._foot_z)],
            linkOrientations=[[0, 0, 0, 1]] * n, linkInertialFramePositions=[[0, 0, 0]] * n,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * n, linkParentIndices=[0] * n,
            linkJointTypes=[p.JOINT_FIXED] * n, linkJointAxis=[[0, 0, 1]] * n)
        hz = self.top_z - foot_h
        # A GEOM_MESH gets a 1 mm collision margin by default: the fingers would touch a
        # surface 1 mm outside the polygon (test_collision_surface_is_the_polygon).
        p.changeDynamics(self.obj, -1, lateralFriction=1.0, collisionMargin=0.0,
                         localInertiaDiagonal=[iz / 2 + m * hz * hz / 12] * 2 + [iz],
                         linearDamping=0.0, angularDamping=0.0)
        for j in range(n):
            p.changeDynamics(self.obj, j, lateralFriction=1.0,
                             contactStiffness=float(st.foot_stiffness),
                             contactDamping=float(st.foot_damping))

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
        # Friction anchors keep a sticking finger contact where it stuck: without them the
        # contact's friction frame is rebuilt each step and a held object crept down the
        # fingers (0.25 mm and 10 N onto its feet in 2 s of a slow grasped turn).
        p.changeDynamics(self.obj, -1, frictionAnchor=1)
        for j in (0, 1):
            p.changeDynamics(self.hand, j, lateralFriction=sc.mu_p, jointLowerLimit=0.0,
                             jointUpperLimit=g.max_stroke / 2, frictionAnchor=1)
        # The fingers mirror each other about the TCP, as a parallel gripper's do (one drive):
        # with independent force-limited fingers, a held object would float along the jaw.
        self.mimic = p.createConstraint(self.hand, 0, self.hand, 1, p.JOINT_GEAR, [0, 1, 0],
                                        [0, 0, 0], [0, 0, 0])
        p.changeConstraint(self.mimic, gearRatio=-1, maxForce=1000.0)
        self.panda = None
        if st.arm == 'panda':    # the hand at the Panda's flange, the arm driven by IK
            from tecpush_ros.sim.arm import ArmReach, PandaArm
            self.panda = PandaArm(p, st.arm_base, st.arm_torque_scale)
            self.panda.place([0.5, 0.0, 0.3], 0.0)
            p.resetBasePositionAndOrientation(self.hand, [0.5, 0, 0.3], tcp_quaternion(0.0))
            self.arm = self.panda.attach(self.hand)
            p.changeConstraint(self.arm, maxForce=1e4)
            self.reach = ArmReach(st.arm_base)
        else:
            self.arm = p.createConstraint(self.hand, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0],
                                          [0, 0, 0], [0.5, 0, 0.3])
            self.reach = None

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
        self._setpoints = deque(maxlen=128)   # (time, setpoint) of the current stream
        self._replay_delay = STREAM_DELAY     # world time less replay time of the stream
        self._replay_time = -np.inf
        self._place_arm(park)
        p.resetBasePositionAndOrientation(self.hand, park[:3], tcp_quaternion(park[3]))
        p.resetBaseVelocity(self.hand, [0, 0, 0], [0, 0, 0])
        self._stroke_cmd = self.sc.gripper.max_stroke
        for j in (0, 1):
            p.resetJointState(self.hand, j, self._stroke_cmd / 2, 0.0)
        self._apply_commands()
        self.time = 0.0
        self.steps = 0
        self._q_guess = None
        self._w_friction = np.zeros(3)
        self._w_previous = None           # the coupled step's W before the last (warm start)
        self._external = []
        self.friction_iterations = 0
        self.friction_unconverged = 0
        self.friction_iteration_counts = {}   # {tries: coupled steps that took them}
        self.ground_wrench = np.zeros(3)
        self._slips = SlipTracker()
        self.stale_contacts_dropped = 0
        self._rng = np.random.default_rng(self.seed)
        # Settle the object onto its feet.
        for _ in range(int(0.05 / self.settings.time_step)):
            self.step()
        self.time = 0.0
        self.steps = 0

    def _place_arm(self, tcp):
        if self.panda is not None:
            self._reach_q = self.panda.place(tcp[:3], tcp[3])

    def arm_joint_states(self):
        """Return the arm's joint names, positions [rad], velocities, torques [N m], or None."""
        if self.panda is None:
            return None
        q, v, tau = self.panda.joints()
        return list(self.panda.names), q.tolist(), v.tolist(), tau.tolist()

    def arm_links(self):
        """Return the arm's link poses ``[(name, position, quaternion)]`` (table), or []."""
        return [] if self.panda is None else self.panda.link_poses()

    def arm_tcp(self):
        """Return the arm's flange TCP ``(x, y, z, yaw)`` by forward kinematics, or None."""
        if self.panda is None:
            return None
        pos, q = self.panda.tcp()
        return (float(pos[0]), float(pos[1]), float(pos[2]), yaw_of(q))

    def park_pose(self):
        """Parked TCP ``(x, y, z, yaw)``: above the object's initial pose, clear of it."""
        x, y, yaw = self.sc.initial_pose
        return (x, y, self.top_z + 0.06, 0.0)

    def close(self):
        """Disconnect the physics client."""
        if self.reach is not None:
            self.reach.close()
            self.reach = None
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
        T = np.eye(4)      # pybullet's own rotation: scipy's costs 0.1 ms, called every step
        T[:3, :3] = np.reshape(self.p.getMatrixFromQuaternion(q), (3, 3))
        T[:3, 3] = pos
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

    def tcp_target(self):
        """Return the arm's TCP target ``(x, y, z, yaw)`` this step (the rate-limited setpoint)."""
        return tuple(float(v) for v in self._target)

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
    def command_tcp(self, x, y, z, yaw, stamp=None):
        """
        Set the TCP setpoint ``(x, y, z, yaw)`` (table frame), meant for sim time ``stamp``.

        Raises :class:`SetpointRefused` outside the workspace; the last setpoint stays.  A
        stream of setpoints (less than ``STREAM_PERIOD`` apart) is replayed by their stamps
        (their arrival times without stamps), ``STREAM_DELAY`` behind or more.
        """
        new = check_setpoint(x, y, z, yaw, self.workspace)
        if self.reach is not None:   # the arm's reach and joint limits (IK from the last one)
            q, (dp, da) = self.reach.solve(new, self._reach_q)
            if dp > self.reach.position_tol or da > self.reach.angle_tol:
                raise SetpointRefused(
                    f'setpoint ({x:.3f}, {y:.3f}, {z:.3f}) m, yaw {math.degrees(yaw):.1f} deg '
                    f"is out of the arm's reach: IK misses it by {1e3 * dp:.1f} mm / "
                    f'{math.degrees(da):.2f} deg (reach or joint limits)')
            self._reach_q = q
        # A stream of setpoints is replayed as an arm's trajectory interpolator with a jitter
        # buffer does: linearly between setpoints by their times, STREAM_DELAY behind, and as
        # far behind as the setpoints arrive late (plus STREAM_MARGIN, up to STREAM_MAX_DELAY:
        # the replay slows down, it never runs out of setpoints or goes back), not in jumps at
        # the speed limit.  A lone setpoint, or the first after STREAM_PERIOD of silence, is
        # approached at the speed limit.
        t = self.time if stamp is None else float(stamp)
        sp = self._setpoints
        if sp and not 0.0 <= t - sp[-1][0] <= STREAM_PERIOD:
            sp.clear()
        if not sp:
            self._replay_delay = STREAM_DELAY
            self._replay_time = -np.inf
        self._replay_delay = min(max(self._replay_delay, self.time - t + STREAM_MARGIN),
                                 STREAM_MAX_DELAY)
        if sp:
            new[3] = sp[-1][1][3] + wrap_angle(new[3] - sp[-1][1][3])   # unwrapped
            if t == sp[-1][0]:
                sp.pop()        # two setpoints for one time: the later one counts
        sp.append((t, new))
        self._command = new

    def place_gripper(self, x, y, z, yaw, stroke=None):
        """
        Put the TCP at ``(x, y, z, yaw)`` at rest and the fingers at ``stroke`` [m].

        The setpoint goes with it; for the set-ups of tests and benchmarks (an arm would move).
        """
        self.command_tcp(x, y, z, yaw)
        self._target = np.array([x, y, z, yaw], dtype=float)
        self._place_arm(self._target)
        self.p.resetBasePositionAndOrientation(self.hand, [x, y, z], tcp_quaternion(yaw))
        self.p.resetBaseVelocity(self.hand, [0, 0, 0], [0, 0, 0])
        if stroke is not None:
            self.command_stroke(stroke)
            for j in (0, 1):
                self.p.resetJointState(self.hand, j, stroke / 2, 0.0)
        self._apply_commands()

    def command_stroke(self, stroke):
        """Set the stroke [m]; raises :class:`SetpointRefused` outside the gripper's range."""
        self._stroke_cmd = check_stroke(self.sc.gripper, stroke)

    def _apply_commands(self):
        p, st = self.p, self.settings
        h = st.time_step
        ref = self._command
        sp = self._setpoints
        if len(sp) > 1:
            tq = max(self._replay_time, self.time + h - self._replay_delay)
            self._replay_time = tq
            ts = [e[0] for e in sp]
            if tq <= ts[0]:
                ref = sp[0][1]
            elif tq < ts[-1]:
                i = int(np.searchsorted(ts, tq))
                (t0, a), (t1, b) = sp[i - 1], sp[i]
                ref = a + (b - a) * ((tq - t0) / (t1 - t0))
        d = ref[:3] - self._target[:3]
        dy = wrap_angle(ref[3] - self._target[3])
        n = float(np.linalg.norm(d))
        lim = st.max_speed * h
        self._target[:3] += d if n <= lim else d * (lim / n)
        self._target[3] += float(np.clip(dy, -st.max_angular_speed * h, st.max_angular_speed * h))
        if self.panda is not None:
            self.panda.drive(self._target[:3], self._target[3])
        else:
            p.changeConstraint(self.arm, jointChildPivot=self._target[:3].tolist(),
                               jointChildFrameOrientation=tcp_quaternion(self._target[3]),
                               maxForce=st.max_force)
        for j in (0, 1):
            p.setJointMotorControl2(self.hand, j, p.POSITION_CONTROL,
                                    targetPosition=self._stroke_cmd / 2, force=st.finger_force,
                                    maxVelocity=st.finger_speed)

    # -- external loads and stepping ------------------------------------------------------
    def apply_external_wrench(self, force, point=None, torque=0.0):
        """
        Load the object during the next step only, as pybullet's ``applyExternalForce`` does.

        ``force`` ``(2,)`` or ``(3,)`` [N] acts at ``point`` ``(3,)`` [m] (table frame; the CoM
        if None), ``torque`` [N m] about the table's z.  Loads add up until the next step.
        """
        f = np.zeros(3)
        f[:len(force)] = np.asarray(force, dtype=float)
        pos = np.asarray(self.p.getBasePositionAndOrientation(self.obj)[0])
        r = pos if point is None else np.asarray(point, dtype=float)
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(r)) and math.isfinite(torque)):
            raise ValueError(f'external load {force}, {point}, {torque} is not finite')
        self._external.append((f, r, float(torque)))

    def _apply_external(self):
        p = self.p
        for f, r, tau in self._external:
            p.applyExternalForce(self.obj, -1, f.tolist(), r.tolist(), p.WORLD_FRAME)
            if tau:
                p.applyExternalTorque(self.obj, -1, [0.0, 0.0, tau], p.WORLD_FRAME)

    def _external_planar(self, com):
        """Planar wrench ``(fx, fy, mz)`` of the external loads about the CoM (table axes)."""
        total = np.zeros(3)
        for f, r, tau in self._external:
            d = r[:2] - com[:2]
            total += [f[0], f[1], tau + d[0] * f[1] - d[1] * f[0]]
        return total

    def foot_loads(self):
        """
        Return the normal loads ``(n,)`` [N] on the feet in the last step.

        pybullet's contact solve with ``normal_loads='pybullet'``, the scenario's static
        rigid-plate loads of the feet touching the table with ``'rigid_plate'``.
        """
        if self.settings.normal_loads == 'rigid_plate':
            return self._rigid_loads()
        loads = np.zeros(len(self.sc.feet))
        for c in self.p.getContactPoints(self.obj, self.table):
            if c[3] >= 0:
                loads[c[3]] += c[9]
        return loads

    def _rigid_loads(self):
        pos, q = self.p.getBasePositionAndOrientation(self.obj)
        R = np.array(self.p.getMatrixFromQuaternion(q)).reshape(3, 3)
        z = np.column_stack([self.sc.feet - self.com, self._foot_z]) @ R[2] + pos[2]
        return self.sc.support_loads * (z - self.sc.foot_radius < FOOT_CONTACT_TOL)

    def _fingers_near(self):
        reach = 0.005 + 2.0 * self.settings.max_speed * self.settings.time_step
        return bool(self.p.getClosestPoints(self.hand, self.obj, reach))

    def _apply_friction(self, W, com):
        """Friction wrench ``W`` (about the CoM, table axes) at table level below the CoM."""
        p = self.p
        p.applyExternalForce(self.obj, -1, [W[0], W[1], 0.0], [com[0], com[1], 0.0],
                             p.WORLD_FRAME)
        p.applyExternalTorque(self.obj, -1, [0.0, 0.0, W[2]], p.WORLD_FRAME)

    def _snapshot(self):
        """Positions and velocities of the object, the hand and its fingers (cheap)."""
        p = self.p
        return ([(p.getBasePositionAndOrientation(b), p.getBaseVelocity(b))
                 for b in (self.obj, self.hand)],
                [p.getJointState(self.hand, j)[:2] for j in (0, 1)],
                self.panda.snapshot() if self.panda is not None else None)

    def _restore(self, snap):
        """
        Go back to the state of :meth:`_snapshot`.

        pybullet's ``saveState`` does too, with the contact cache, but costs ~1 ms against the
        ~0.05 ms of this; the contact solve is run to convergence (``solver_iterations``), so
        its warm start does not matter (the grid paths compared gave the same figures with both).
        """
        p = self.p
        bodies, joints, arm = snap
        for b, ((pos, q), (v, w)) in zip((self.obj, self.hand), bodies):
            p.resetBasePositionAndOrientation(b, pos, q)
            p.resetBaseVelocity(b, v, w)
        for j, (x, v) in zip((0, 1), joints):
            p.resetJointState(self.hand, j, x, v)
        if arm is not None:
            self.panda.restore(arm)

    def _twist(self):
        v, w = self.p.getBaseVelocity(self.obj)
        return np.array([v[0], v[1], w[2]])

    def _coulomb_step(self):
        """
        One step with Coulomb friction at the feet, coupled with the step's other contacts.

        The friction wrench ``W`` acts during the step; the velocity it is evaluated at is the one
        the step ends with (backward Euler).  Without the fingers near, the free velocity (what
        the step would end with without friction) is known: ``a = v + h M^-1 W_ext``.  With them,
        their contact impulses depend on ``W``: the step is repeated from a saved state with
        ``W`` from the free velocity ``a = v_end - h M^-1 W`` of the last try until ``W`` changes
        by less than ``friction_tol`` of the friction limit, at most ``friction_max_iter`` tries
        (each a pybullet step: the step's cost).  The first try is the last two coupled steps'
        ``W`` extrapolated linearly (on a sticking push it changes smoothly: 1.5 tries a step
        on the default TEC push against 2.2 from the last ``W`` alone); the tries a step took
        are counted in ``friction_iteration_counts`` (:meth:`friction_iteration_stats`).
        """
        p, st, h, M = self.p, self.settings, self.settings.time_step, self.mass
        pos, q = p.getBasePositionAndOrientation(self.obj)
        R = np.array(p.getMatrixFromQuaternion(q)).reshape(3, 3)
        offsets = ((self.sc.feet - self.com) @ R[:2, :2].T)
        mu = float(self.sc.mu_g)
        W = self._w_friction
        if not self._fingers_near():
            a = self._twist() + h * self._external_planar(pos) / M
            weights = mu * self.foot_loads()
            qn = implicit_coulomb(a, M, h, offsets, weights, guess=self._q_guess)
            W = M * (qn - a) / h
            self._apply_external()
            self._apply_friction(W, pos)
            p.stepSimulation()
            self.friction_iterations = 0
        else:
            state = self._snapshot()
            reach = float(np.max(np.linalg.norm(offsets, axis=1)))
            last = W
            if self._w_previous is not None:
                W = 2.0 * W - self._w_previous
            for it in range(int(st.friction_max_iter)):
                self._apply_external()
                self._apply_friction(W, pos)
                p.stepSimulation()
                a = self._twist() - h * W / M
                weights = mu * self.foot_loads()
                qn = implicit_coulomb(a, M, h, offsets, weights, guess=self._q_guess)
                Wn = M * (qn - a) / h
                tol = st.friction_tol * max(float(weights.sum()), 1e-9)
                d = Wn - W
                done = math.hypot(d[0], d[1]) <= tol and abs(d[2]) <= tol * reach
                if done or it + 1 == st.friction_max_iter:
                    break
                self._restore(state)
                W = Wn
            self.friction_iterations = it + 1
            self.friction_unconverged += int(not done)
            counts = self.friction_iteration_counts
            counts[it + 1] = counts.get(it + 1, 0) + 1
        # extrapolated only across consecutive coupled steps
        self._w_previous = last if self.friction_iterations else None
        self._q_guess = qn
        self._w_friction = W
        # Wrench about the object-frame origin, object axes.
        yaw = yaw_of(q)
        c, s = math.cos(yaw), math.sin(yaw)
        f = np.array([c * W[0] + s * W[1], -s * W[0] + c * W[1]])
        m = W[2] + self.com[0] * f[1] - self.com[1] * f[0]
        self.ground_wrench = np.array([f[0], f[1], m])

    def friction_iteration_stats(self):
        """
        Return the coupled Coulomb steps' cost since :meth:`reset`.

        ``coupled_steps`` (steps with a finger near the object) of ``steps``, ``mean`` and
        ``max`` tries a coupled step (each try one pybullet step), ``unconverged`` (steps that
        ended at ``friction_max_iter``), ``histogram`` (``{tries: steps}``).
        """
        c = self.friction_iteration_counts
        n = sum(c.values())
        return {'coupled_steps': n, 'steps': int(self.steps),
                'mean': sum(k * v for k, v in c.items()) / n if n else 0.0,
                'max': max(c, default=0), 'unconverged': int(self.friction_unconverged),
                'histogram': dict(sorted(c.items()))}

    def step(self, n=1):
        """Advance the world by ``n`` time steps; external loads act during the first."""
        for _ in range(int(n)):
            self._apply_commands()
            if self.settings.friction_model == 'coulomb':
                self._coulomb_step()
            else:
                self._apply_external()
                self.p.stepSimulation()
            self._external = []
            self.steps += 1
            self.time = self.steps * self.settings.time_step
            self._drop_stale_finger_contacts()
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

    def jaw_forces(self):
        """
        Return each finger's force on the object and the squeeze along the jaw [N].

        As :meth:`tecpush_ros.sim.mujoco_world.MujocoWorld.jaw_forces`, from pybullet's
        contact points: ``forces`` ``(2, 2)`` (each finger's planar force on the object,
        table frame), ``normals`` ``(2,)`` (the normal forces), ``tangential`` ``(2,)`` (the
        friction forces' magnitudes), ``squeeze`` (the force along the jaw common to both
        fingers: finger 1's along +jaw and finger 2's along -jaw, the smaller when both push
        toward each other, else 0) and ``along_jaw`` (the net force along the jaw).
        """
        yaw = self.tcp_pose()[3]
        u = np.array([math.sin(yaw), -math.cos(yaw)])      # jaw: finger 1 -> finger 2
        forces, normals, tangential = np.zeros((2, 2)), np.zeros(2), np.zeros(2)
        for j in (0, 1):
            t = np.zeros(3)
            for c in self.p.getContactPoints(self.hand, self.obj, linkIndexA=j):
                if c[8] > FINGER_TOUCH_TOL:
                    continue
                t += c[10] * np.asarray(c[11]) + c[12] * np.asarray(c[13])
                forces[j] += (-c[9] * np.asarray(c[7]))[:2]
                normals[j] += c[9]
            forces[j] += t[:2]
            tangential[j] = float(np.linalg.norm(t))
        a1, a2 = float(forces[0] @ u), float(forces[1] @ u)
        squeeze = min(a1, -a2) if a1 > 0 and a2 < 0 else 0.0
        return {'forces': forces, 'normals': normals, 'tangential': tangential,
                'squeeze': squeeze, 'along_jaw': a1 + a2}

    def sensed_wrench(self):
        """
        One reading ``(fx, fy, tz)`` of the wrist force-torque sensor [N, N, N m], TCP frame.

        The object's wrench on the tool (:func:`~tecpush_ros.sim.sensors.tool_wrench` of
        :meth:`contact_wrench`) with the sensor's bias and noise: what a node may measure.
        """
        x, y, _, yaw = self.tcp_pose()
        return self.force_sensor.measure(self.contact_wrench(), self.object_matrix()[:2, 3],
                                         (x, y, yaw))

    def _drop_stale_finger_contacts(self):
        """
        Drop a finger's contact points whose normal disagrees with the geometry's.

        pybullet keeps a persistent contact point's normal from the step it was made in.  Such
        points appeared at a finger's mid-height with a normal along a table axis, at right
        angles to the edge the finger touched, carrying up to 0.9 N along that edge; as the
        object turned on, the normal stayed.  After turns of 140 deg or more a finger backing
        off along the edge pushed the object 25-31 mm through one (normal ``-y`` of the
        table, the edge's ``(0.73, 0.69)``), and in a 107 deg turn they left the object
        7.8 deg off.  A touching point whose normal is 60 deg or more off the polygon's
        outward normal at the finger's axis (:data:`STALE_NORMAL_COS`) is no contact of that
        edge: the finger's pair is switched off and on, which clears its points (its friction
        anchors too), and the next step makes them again from the geometry.  The count is
        ``stale_contacts_dropped``.
        """
        for j, active, normal in self._finger_points_and_normals():
            if any(float(np.dot(c[7][:2], normal)) < STALE_NORMAL_COS for c in active):
                self.p.setCollisionFilterPair(self.hand, self.obj, j, -1, 0)
                self.p.setCollisionFilterPair(self.hand, self.obj, j, -1, 1)
                self.stale_contacts_dropped += 1

    def _finger_points_and_normals(self):
        """
        Yield ``(j, points, normal)`` for each finger touching the prism.

        ``points``: finger ``j + 1``'s pybullet contact points with the prism within
        ``FINGER_TOUCH_TOL``; ``normal`` ``(2,)``: the polygon's outward normal at the
        finger's axis, table frame.  A finger whose axis is on the edge (no direction to
        judge by) is left out; the poses are read only when a finger touches.
        """
        centres = None
        for j in (0, 1):
            points = self.p.getContactPoints(self.hand, self.obj, linkIndexA=j, linkIndexB=-1)
            active = [c for c in points if c[8] <= FINGER_TOUCH_TOL]
            if not active:
                continue
            if centres is None:
                centres = self.finger_centres()
                M = self.object_matrix()
                T = np.linalg.inv(M)
            local = T[:2, :2] @ centres[j] + T[:2, 3]
            try:
                normal = M[:2, :2] @ self.sc.polygon.outward_normal_at(local)
            except ValueError:     # the axis on the edge: no direction to judge by
                continue
            yield j, active, normal

    def _track_slip(self):
        """Slip: how far each finger's axis has moved over the object since it touched it."""
        # pybullet also lists points up to its breaking threshold apart: only those within
        # FINGER_TOUCH_TOL are a touch (a closing finger near the edge is not slipping on it).
        touching = [any(c[8] <= FINGER_TOUCH_TOL for c in
                        self.p.getContactPoints(self.hand, self.obj, linkIndexA=j))
                    for j in (0, 1)]
        self._slips.update(touching, self.object_matrix, self.finger_centres)

    def slip(self):
        """Largest slip [m] of a finger in contact since it touched (0 with no contact)."""
        return self._slips.largest()

    def finger_normal_errors(self):
        """
        Return each finger's largest angle [deg] between a contact's normal and the true one.

        A round finger touching the prism has one contact normal: from the nearest point of the
        footprint to the finger's axis (:meth:`~tecpush_ros.core.geometry.Polygon.
        outward_normal_at`, a side's normal on a side).  Each of pybullet's contact points
        (``getContactPoints``) against it: pybullet keeps a point whose friction is inside its
        cone with the normal it was made with (its friction anchors), so while the object
        turns in the grip that normal stays put in the table frame and the angle grows with
        the turn (``doc/benchmarks.md``).  ``nan`` for a finger not touching (or whose axis is
        on the edge).  ``(2,)``.
        """
        out = np.full(2, np.nan)
        for j, active, n in self._finger_points_and_normals():
            points = [c for c in active if c[9] > 0.0]
            if not points:
                continue
            m = np.array([c[7][:2] for c in points], float)
            cosang = np.abs(m @ n) / np.maximum(np.linalg.norm(m, axis=1), 1e-12)
            out[j] = math.degrees(math.acos(min(1.0, float(cosang.min()))))
        return out

    def fingers_in_contact(self):
        """Which fingers touch the object."""
        return self._slips.in_contact()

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
