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
The MuJoCo world: a second judge of pushes, on an engine this package did not write.

The same scenario as :class:`~tecpush_ros.sim.world.SimWorld` (the footprint prism of the
object's height, its feet, mass, centre of mass and inertia with the lead blocks, ``mu_g``,
``mu_p``, the finger radius and the stroke limits) and the same trial interface
(``command_tcp``, ``command_stroke``, ``place_gripper``, ``step``, ``object_pose``, ``slip``,
...), so that a sweep trial, a ``bench verdict`` push and a ``bench robust`` choice
(:func:`tecpush_ros.bench.inprocess.tec_trial`) run unchanged on either engine
(:func:`tecpush_ros.sim.engines.make_world`).  No camera: it judges, it does not feed the
tracker.

Every friction force here is MuJoCo's own; none of the package's friction code runs:

- **Contacts** are explicit pairs (every geom has ``contype = conaffinity = 0``): each foot
  sphere with the table (friction ``mu_g``) and each finger cylinder with the object's prism
  (``mu_p``).  ``condim = 3``: a point contact with Coulomb friction in the tangent plane.
  The package's model has point supports without torsional friction and point finger contacts,
  and MuJoCo's torsional (``condim`` 4) and rolling (6) friction would need coefficients the
  scenario does not have.
- **Cones** are elliptic (``cone="elliptic"``): the Coulomb cone itself, not a pyramid.
- **Hard, non-creeping friction**: MuJoCo's constraints are soft; under a load below the limit a
  soft friction constraint creeps.  ``impratio`` 50 makes friction 50 times stiffer than the
  normal direction, ``solref`` (2 ms, critically damped) and ``solimp`` (0.99-0.9999 over 0.1 mm)
  make the contacts stiff, and the noslip post-processor (``noslip_iterations``) removes the
  slip that remains.  ``bench mujoco`` measures the creep under 0.5, 0.9 and 0.99 of the limit
  (:func:`tecpush_ros.bench.mujoco_checks.step_load_creep`), which fails on MuJoCo's own soft
  defaults (``solref`` 20 ms, ``impratio`` 1, no noslip: 0.15 mm in 1 s).  What these settings
  still get wrong (a sliding block's normal loads chatter) is in ``doc/benchmarks.md``.
- **Physics at 1 kHz** (``substeps`` 4 per control step of the pybullet trial's 1/240 s): the
  gripper's commands arrive at the same control rate, the integration runs finer.
  ``implicitfast`` integrates the servos' damping implicitly.

The gripper is driven kinematically, as the pybullet arm stand-in is: a hand with slide joints
x, y, z and a hinge about z, each held by a stiff position servo of bounded force, whose target
moves toward the commanded TCP pose at bounded speed; the fingers are two slide joints along the
jaw, mirrored by an equality constraint and position-controlled to half the stroke with
``finger_force`` each.  Gravity is compensated on the hand (an arm holds it).

Frames as :mod:`tecpush_ros.sim.world`: ``table`` fixed, z up; the object frame at table
level; the TCP top-down between the finger axes at the fingertips, y along the jaw from finger
1 to finger 2 (``(sin yaw, -cos yaw)`` in the table).
"""

from dataclasses import dataclass
import math

import mujoco
import numpy as np
from tecpush_ros.sim.fingers import scenario_workspace, SlipTracker
from tecpush_ros.sim.judge import JudgeWorld, object_inertia
from tecpush_ros.sim.world import FINGER_TOUCH_TOL, SimSettings

GRAVITY = 9.80665


@dataclass
class MujocoSettings:
    """MuJoCo's own solver and contact settings (module docstring: why each)."""

    substeps: int = 4                         # physics steps per control step
    cone: str = 'elliptic'
    condim: int = 3
    impratio: float = 50.0
    solref: tuple = (0.002, 1.0)              # [s] time constant, damping ratio
    solimp: tuple = (0.99, 0.9999, 0.0001, 0.5, 2.0)
    solreffriction: tuple = (0.0, 0.0)        # friction's own solref; (0, 0): solref's
    noslip_iterations: int = 30
    integrator: str = 'implicitfast'
    noslip_tolerance: float = 1e-10
    iterations: int = 200
    tolerance: float = 1e-10
    servo_stiffness: float = 1e5              # [N/m] hand x, y, z
    servo_rot_stiffness: float = 1e3          # [N m/rad] hand yaw
    finger_stiffness: float = 2e4             # [N/m]


def _f(values):
    return ' '.join(f'{float(v):.10g}' for v in values)


def model_xml(sc, settings, mj, fixed_object=False):
    """
    Return the MJCF text of ``sc``'s world (object at the origin, gripper open above it).

    ``fixed_object``: the object welded to the table (no free joint), for the checks.

    :param sc: :class:`~tecpush_ros.core.scenario.Scenario`.
    :param settings: :class:`~tecpush_ros.sim.world.SimSettings` (time step, finger height, the
        arm stand-in's and fingers' force bounds).
    :param mj: :class:`MujocoSettings`.
    """
    poly = sc.polygon.vertices
    foot_h = float(sc.raw['object']['feet'].get('height', 0.004))
    top = float(sc.height)
    r = float(sc.foot_radius)
    com = sc.com
    m, iz, ixy, com_z = object_inertia(sc)
    verts = [(x, y, z) for z in (foot_h, top) for x, y in poly]
    g = sc.gripper
    fr, fh = float(g.finger_radius), float(settings.finger_height)
    h = float(settings.time_step) / int(mj.substeps)
    sol = f'solref="{_f(mj.solref)}" solimp="{_f(mj.solimp)}"'
    if any(mj.solreffriction):
        sol += f' solreffriction="{_f(mj.solreffriction)}"'
    feet = '\n'.join(
        f'      <geom name="foot{i}" type="sphere" size="{r:.10g}" pos="{x:.10g} {y:.10g} '
        f'{r:.10g}" contype="0" conaffinity="0"/>' for i, (x, y) in enumerate(sc.feet))
    pairs = '\n'.join(
        [f'    <pair geom1="foot{i}" geom2="table" condim="{mj.condim}" '
         f'friction="{sc.mu_g:.10g} {sc.mu_g:.10g} 0 0 0" {sol}/>' for i in range(len(sc.feet))]
        + [f'    <pair geom1="finger{j}" geom2="prism" condim="{mj.condim}" '
           f'friction="{sc.mu_p:.10g} {sc.mu_p:.10g} 0 0 0" {sol}/>' for j in (1, 2)])
    kv = 2.0 * math.sqrt(mj.servo_stiffness * 0.6)          # critically damped servos
    kv_rot = 2.0 * math.sqrt(mj.servo_rot_stiffness * 5e-3)
    kv_f = 2.0 * math.sqrt(mj.finger_stiffness * 0.05)
    fmax, ffing = float(settings.max_force), float(settings.finger_force)
    half = float(g.max_stroke) / 2
    return f"""<mujoco model="tecpush_{sc.name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{h:.10g}" gravity="0 0 {-GRAVITY}" cone="{mj.cone}"
          impratio="{mj.impratio:.10g}" integrator="{mj.integrator}" solver="Newton"
          iterations="{int(mj.iterations)}" tolerance="{mj.tolerance:.3g}"
          noslip_iterations="{int(mj.noslip_iterations)}"
          noslip_tolerance="{mj.noslip_tolerance:.3g}"/>
  <asset>
    <mesh name="prism" vertex="{_f(np.ravel(verts))}"/>
  </asset>
  <worldbody>
    <geom name="table" type="plane" size="5 5 0.1" contype="0" conaffinity="0"/>
    <body name="object" pos="0 0 0">
      {'' if fixed_object else '<freejoint name="object"/>'}
      <inertial pos="{com[0]:.10g} {com[1]:.10g} {com_z:.10g}" mass="{m:.10g}"
                diaginertia="{ixy:.10g} {ixy:.10g} {iz:.10g}"/>
      <geom name="prism" type="mesh" mesh="prism" contype="0" conaffinity="0" margin="0"/>
{feet}
    </body>
    <body name="hand" pos="0 0 0" gravcomp="1">
      <joint name="hand_x" type="slide" axis="1 0 0"/>
      <joint name="hand_y" type="slide" axis="0 1 0"/>
      <joint name="hand_z" type="slide" axis="0 0 1"/>
      <joint name="hand_yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="5e-3 5e-3 5e-3"/>
      <body name="finger1" gravcomp="1">
        <joint name="finger1" type="slide" axis="0 1 0" range="0 {half:.10g}"/>
        <geom name="finger1" type="cylinder" size="{fr:.10g} {fh / 2:.10g}"
              pos="0 0 {fh / 2:.10g}" mass="0.05" contype="0" conaffinity="0"/>
      </body>
      <body name="finger2" gravcomp="1">
        <joint name="finger2" type="slide" axis="0 -1 0" range="0 {half:.10g}"/>
        <geom name="finger2" type="cylinder" size="{fr:.10g} {fh / 2:.10g}"
              pos="0 0 {fh / 2:.10g}" mass="0.05" contype="0" conaffinity="0"/>
      </body>
    </body>
  </worldbody>
  <contact>
{pairs}
  </contact>
  <equality>
    <joint joint1="finger2" joint2="finger1" polycoef="0 1 0 0 0"/>
  </equality>
  <actuator>
    <position name="hand_x" joint="hand_x" kp="{mj.servo_stiffness:.10g}" kv="{kv:.10g}"
              forcerange="{-fmax} {fmax}"/>
    <position name="hand_y" joint="hand_y" kp="{mj.servo_stiffness:.10g}" kv="{kv:.10g}"
              forcerange="{-fmax} {fmax}"/>
    <position name="hand_z" joint="hand_z" kp="{mj.servo_stiffness:.10g}" kv="{kv:.10g}"
              forcerange="{-fmax} {fmax}"/>
    <position name="hand_yaw" joint="hand_yaw" kp="{mj.servo_rot_stiffness:.10g}"
              kv="{kv_rot:.10g}"/>
    <position name="finger1" joint="finger1" kp="{mj.finger_stiffness:.10g}" kv="{kv_f:.10g}"
              forcerange="{-ffing} {ffing}"/>
    <position name="finger2" joint="finger2" kp="{mj.finger_stiffness:.10g}" kv="{kv_f:.10g}"
              forcerange="{-ffing} {ffing}"/>
  </actuator>
</mujoco>
"""


class MujocoWorld(JudgeWorld):
    """
    A deterministic MuJoCo world of one scenario.

    It has :class:`~tecpush_ros.sim.world.SimWorld`'s trial interface (no camera, no arm model).

    :meth:`step` advances ``time`` by ``settings.time_step`` (``mj.substeps`` physics steps);
    :meth:`close` is there for the same interface.
    """

    def __init__(self, scenario, settings=None, mj=None, seed=0, fixed_object=False,
                 hand_free=False):
        """
        Build the world of ``scenario`` (a :class:`~tecpush_ros.core.scenario.Scenario`).

        ``hand_free``: the hand's x, y and z servos off (no stiffness, no damping; yaw and
        fingers held), for ``bench mujoco``'s slip onset.
        """
        self.sc = scenario
        self.settings = settings or SimSettings.from_scenario(scenario)
        self.mj = mj or MujocoSettings()
        self.seed = int(seed)
        self.fixed_object = bool(fixed_object)
        self.xml = model_xml(scenario, self.settings, self.mj, self.fixed_object)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.hand_free = bool(hand_free)
        if hand_free:
            for i in range(3):         # the hand's x, y, z actuators
                self.model.actuator_gainprm[i, 0] = 0.0
                self.model.actuator_biasprm[i, 1:3] = 0.0
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.com = np.asarray(scenario.com, dtype=float)
        self.top_z = float(scenario.height)
        self.gravity = GRAVITY
        self.mass = np.array([scenario.total_mass] * 2 + [float(m.body_inertia[1][2])])
        self.workspace = scenario_workspace(scenario, self.settings.workspace_z)
        name = mujoco.mj_name2id
        G, J, B = mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_BODY
        self._obj_body = name(m, B, 'object')
        self._prism = name(m, G, 'prism')
        self._table = name(m, G, 'table')
        self._fingers = [name(m, G, 'finger1'), name(m, G, 'finger2')]
        self._feet = [name(m, G, f'foot{i}') for i in range(len(scenario.feet))]
        self._foot_index = {gid: i for i, gid in enumerate(self._feet)}
        self._finger_qadr = [int(m.jnt_qposadr[name(m, J, f'finger{j}')]) for j in (1, 2)]
        self._hand_qadr = int(m.jnt_qposadr[name(m, J, 'hand_x')])
        self._hand_dadr = int(m.jnt_dofadr[name(m, J, 'hand_x')])
        if fixed_object:    # placed at the initial pose for good
            x, y, yaw = scenario.initial_pose
            m.body_pos[self._obj_body] = (x, y, 0.0)
            m.body_quat[self._obj_body] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
            self._obj_qadr = self._obj_dadr = None
        else:
            self._obj_qadr = int(m.jnt_qposadr[name(m, J, 'object')])
            self._obj_dadr = int(m.jnt_dofadr[name(m, J, 'object')])
        self.reset()

    # -- state ---------------------------------------------------------------------------
    def reset(self):
        """Return to the scenario's initial state: object at rest, gripper parked and open."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        x, y, yaw = self.sc.initial_pose
        q = self._obj_qadr
        if q is not None:
            d.qpos[q:q + 3] = (x, y, 0.0)
            d.qpos[q + 3:q + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        park = self._park()
        self._set_hand(park, self._stroke_cmd)
        self.time, self.steps = 0.0, 0
        self._slips = SlipTracker()
        mujoco.mj_forward(self.model, d)
        self.step(int(round(0.05 / self.settings.time_step)))    # settle onto the feet
        self.time, self.steps = 0.0, 0

    def _set_hand(self, tcp, stroke):
        d, a = self.data, self._hand_qadr
        d.qpos[a:a + 4] = tcp
        d.qvel[self._hand_dadr:self._hand_dadr + 4] = 0.0
        for qa in self._finger_qadr:
            d.qpos[qa] = stroke / 2
        d.qvel[self._hand_dadr + 4:self._hand_dadr + 6] = 0.0
        self._before = np.r_[self._target, self._stroke_target]     # at rest there
        self._apply_commands()

    def close(self):
        """Free the model and data (the same interface as the pybullet world)."""
        self.model = self.data = None

    def object_pose(self):
        """Object-frame pose ``(x, y, yaw)`` in the table frame."""
        if self._obj_qadr is None:
            p, (w, x, y, z) = self.data.xpos[self._obj_body], self.data.xquat[self._obj_body]
        else:
            q = self.data.qpos[self._obj_qadr:self._obj_qadr + 7]
            p, (w, x, y, z) = q[:3], q[3:7]
        return (float(p[0]), float(p[1]),
                math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))

    def object_matrix(self):
        """4x4 pose of the object frame (at table level) in the table frame."""
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[self._obj_body].reshape(3, 3)
        T[:3, 3] = self.data.xpos[self._obj_body]
        return T

    def object_twist(self):
        """Planar CoM twist ``(vx, vy, wz)`` in table axes [m/s, m/s, rad/s]."""
        v = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY,
                                 self._obj_body, v, 0)
        # v is (angular, linear) at the body's CoM, world axes
        return np.array([v[3], v[4], v[2]])

    def set_object_velocity(self, v, w=0.0):
        """Give the object's frame the velocity ``v`` ``(2,)`` [m/s] and spin ``w`` [rad/s]."""
        d = self._obj_dadr
        self.data.qvel[d:d + 6] = (float(v[0]), float(v[1]), 0.0, 0.0, 0.0, float(w))

    def object_com(self):
        """Return the object's centre of mass ``(3,)`` [m], table frame."""
        return np.array(self.data.xipos[self._obj_body], float)

    def lift_object(self, z):
        """Put the object's frame ``z`` [m] above the table, at rest (a check's set-up)."""
        self.data.qpos[self._obj_qadr + 2] = float(z)
        mujoco.mj_forward(self.model, self.data)

    @property
    def physics_step(self):
        """Return the engine's own step [s] (a control step is ``substeps`` of them)."""
        return float(self.model.opt.timestep)

    def tcp_pose(self):
        """Measured TCP ``(x, y, z, yaw)`` in the table frame (yaw: heading of TCP x)."""
        a = self._hand_qadr
        return tuple(float(v) for v in self.data.qpos[a:a + 4])

    def stroke(self):
        """Measured stroke [m]: the distance between the finger axes."""
        return float(sum(self.data.qpos[qa] for qa in self._finger_qadr))

    def finger_centres(self):
        """Finger axis positions ``(2, 2)`` in the table frame."""
        return np.array([self.data.geom_xpos[g][:2] for g in self._fingers])

    # -- commands ------------------------------------------------------------------------
    def place_gripper(self, x, y, z, yaw, stroke=None):
        """Put the TCP at ``(x, y, z, yaw)`` at rest and the fingers at ``stroke`` [m]."""
        self._place(x, y, z, yaw, stroke)
        self._set_hand(self._target, self._stroke_target)
        mujoco.mj_forward(self.model, self.data)

    def _apply_commands(self, fraction=1.0):
        """Set the servos' controls ``fraction`` through the control step (:meth:`_ramp`)."""
        at = self._ramp(fraction)
        self.data.ctrl[:4] = at[:4]
        self.data.ctrl[4:6] = at[4] / 2

    # -- external loads and stepping ------------------------------------------------------
    def _xfrc(self):
        """Return the external loads as MuJoCo's ``xfrc_applied`` of the object (at its CoM)."""
        total = np.zeros(6)
        com = self.data.xipos[self._obj_body]
        for f, r, tau in self._external:
            total[:3] += f
            total[5] += tau
            if r is not None:
                total[3:6] += np.cross(r - com, f)
        return total

    def step(self, n=1):
        """Advance the world by ``n`` control steps; external loads act during the first."""
        m, d = self.model, self.data
        for _ in range(int(n)):
            self._move_targets()
            d.xfrc_applied[self._obj_body] = self._xfrc()
            if self._finger_load is not None:
                j, f, r = self._finger_load
                body = m.geom_bodyid[self._fingers[j]]
                d.xfrc_applied[body] = [*f, *np.cross(r - d.xipos[body], f)]
            sub = int(self.mj.substeps)
            for k in range(1, sub + 1):
                self._apply_commands(k / sub)
                mujoco.mj_step(m, d)
            d.xfrc_applied[:] = 0.0
            self._external, self._finger_load = [], None
            self.steps += 1
            self.time = self.steps * self.settings.time_step
            self._track_slip()

    # -- contacts ------------------------------------------------------------------------
    def _finger_contacts(self, touching_only=True):
        """
        Yield ``(j, point (3,), force (3,), normal force)`` of finger ``j + 1``'s prism contacts.

        Those no farther apart than ``FINGER_TOUCH_TOL`` (every one without ``touching_only``);
        ``force`` is the finger's on the object (world axes) and ``normal force`` its
        component along the contact normal, both from ``mj_contactForce``.
        """
        m, d = self.model, self.data
        f6 = np.zeros(6)
        tol = FINGER_TOUCH_TOL if touching_only else float('inf')
        for i in range(d.ncon):
            c = d.contact[i]
            for j, g in enumerate(self._fingers):
                if {c.geom1, c.geom2} == {g, self._prism} and c.dist <= tol:
                    mujoco.mj_contactForce(m, d, i, f6)
                    # frame rows: the normal (geom1 -> geom2), the tangents; the force of
                    # geom1 on geom2
                    f = c.frame.reshape(3, 3).T @ f6[:3]
                    yield j, np.array(c.pos), (f if c.geom1 == g else -f), float(f6[0])

    def foot_loads(self):
        """Return the normal loads ``(n,)`` [N] on the feet (MuJoCo's contact solve)."""
        loads = np.zeros(len(self._feet))
        f6 = np.zeros(6)
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            for g in (c.geom1, c.geom2):
                if g in self._foot_index:
                    mujoco.mj_contactForce(self.model, self.data, i, f6)
                    loads[self._foot_index[g]] += f6[0]
        return loads

    def gap(self, j):
        """Distance [m] MuJoCo's collision reports between finger ``j + 1`` and the object."""
        return float(mujoco.mj_geomDistance(self.model, self.data, self._fingers[j],
                                            self._prism, 0.1, None))

    def _track_slip(self):
        """Slip: how far each finger's axis has moved over the object since it touched it."""
        touching = [False, False]
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            for j, g in enumerate(self._fingers):
                if {c.geom1, c.geom2} == {g, self._prism} and c.dist <= FINGER_TOUCH_TOL:
                    touching[j] = True
        self._slips.update(touching, self.object_matrix, self.finger_centres)
