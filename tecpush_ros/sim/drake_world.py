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
A judge on Drake: the same scenario and trial interface as the pybullet and MuJoCo worlds.

Drake's ``MultibodyPlant`` (pip ``drake``) with point contact, stepped as a discrete system;
none of the package's friction code runs in it.  Why Drake beside MuJoCo: MuJoCo's convex
contact lets a sliding contact separate at ``mu |v_t|``, so a block pushed over the table on
its feet hops (its normal loads swing from 0 to twice ``m g`` every few steps; ``bench
mujoco``'s ``sliding_load_spread_pct``), and a finger held by friction loses its contact at
each hop.  Drake's convex approximation ``kSap`` does the same (a pushed block's loads spread
104 % here); its ``kLagged`` approximation (Castro et al., the friction's normal force taken
from the previous step) does not: the loads sum to ``m g`` at every step.  So this world uses
``kLagged``.

- **Contacts**: each foot sphere with the table (``mu_g``) and each finger with the object's
  prism, a convex mesh of the footprint from the feet's height to the top (``mu_p``); both
  geometries of a pair carry the same coefficient, because Drake combines two coefficients
  as ``2 mu_1 mu_2 / (mu_1 + mu_2)``.  A finger is a column of ``finger_spheres`` spheres of
  its radius (:func:`finger_sphere_heights`), not a cylinder: a cylinder's side on the
  prism's side is a line contact, and Drake's point contact puts the whole finger force at
  one end of the line, which flips between the fingertip and the top with the object's tilt
  of 0.01 deg (452 flips in one turn of ``sweep random``'s ``s025/0062``), moving the force's
  height 38 mm and rocking an object whose centre of mass is a few millimetres inside its
  feet; that turn failed by 114 deg, and sticks with the column (2 deg, 1.1 mm).  The
  fingers do not touch the table or the feet (filtered).  The contacts are stiff
  (``point_contact_stiffness`` 1e6 N/m, the Hunt-Crossley dissipation 10 s/m).
- **Time**: the plant steps at the pybullet trial's control step over ``substeps`` (4: about
  1 kHz); the gripper's commands arrive once a control step.
- **Gripper**: a hand on prismatic x, y, z and a revolute z joint, and two fingers on prismatic
  joints along the jaw, each joint PD-controlled by Drake (implicitly, in the contact solve)
  toward a target that moves to the command at the speed limits, with the force bounds of the
  pybullet world (``max_force`` for the hand, ``finger_force`` a finger); gravity off on the
  hand (an arm holds it).

Frames as :mod:`tecpush_ros.sim.world`: ``table`` fixed, z up; the object frame at table
level; the TCP top-down between the finger axes at the fingertips, y along the jaw from finger
1 to finger 2 (``(sin yaw, -cos yaw)`` in the table).
"""

from dataclasses import dataclass
import math
import os
import tempfile

import numpy as np
from pydrake.geometry import (AddContactMaterial, Box, CollisionFilterDeclaration, Convex,
                              GeometrySet, ProximityProperties, Sphere)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import (AddMultibodyPlantSceneGraph, CoulombFriction,
                                     DiscreteContactApproximation,
                                     ExternallyAppliedSpatialForce)
from pydrake.multibody.tree import (PdControllerGains, PrismaticJoint, RevoluteJoint,
                                    RotationalInertia, SpatialInertia, UnitInertia)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from tecpush_ros.sim.fingers import scenario_workspace, SlipTracker
from tecpush_ros.sim.judge import JudgeWorld, object_inertia
from tecpush_ros.sim.world import SimSettings

GRAVITY = 9.81      # Drake's default gravity [m/s^2]


@dataclass
class DrakeSettings:
    """Drake's own solver and contact settings (module docstring: why each)."""

    substeps: int = 4                         # plant steps per control step
    approximation: str = 'kLagged'
    stiffness: float = 1e6                    # [N/m] point contact stiffness
    dissipation: float = 10.0                 # [s/m] Hunt-Crossley dissipation
    stiction_tolerance: float = 1e-7          # [m/s] the sliding speed below which it sticks
    hand_stiffness: float = 1e5               # [N/m] hand x, y, z
    hand_rot_stiffness: float = 1e3           # [N m/rad] hand yaw
    finger_stiffness: float = 2e4             # [N/m]
    finger_spheres: int = 4                   # spheres along a finger's side (module docstring)


def _obj_file(vertices, z0, z1, directory):
    """Write the footprint's prism (``z0`` to ``z1`` [m]) as an OBJ file; return its path."""
    n = len(vertices)
    lines = [f'v {x:.10g} {y:.10g} {z:.10g}' for z in (z0, z1) for x, y in vertices]
    lines.append('f ' + ' '.join(str(i + 1) for i in reversed(range(n))))       # bottom
    lines.append('f ' + ' '.join(str(n + i + 1) for i in range(n)))              # top
    for i in range(n):
        j = (i + 1) % n
        lines.append(f'f {i + 1} {j + 1} {n + j + 1} {n + i + 1}')
    path = os.path.join(directory, 'prism.obj')
    with open(path, 'w') as f:
        f.write('\n'.join(lines) + '\n')
    return path


def finger_sphere_heights(radius, height, dk):
    """
    Return the heights [m] above the fingertip of a finger's ``dk.finger_spheres`` spheres.

    Evenly from one radius above the tip to one radius below the finger's top, so that the
    column's side reaches as far as the cylinder's less a radius at each end.

    >>> finger_sphere_heights(0.01, 0.04, DrakeSettings()).round(4).tolist()
    [0.01, 0.0167, 0.0233, 0.03]
    """
    return np.linspace(radius, height - radius, int(dk.finger_spheres))


class DrakeWorld(JudgeWorld):
    """
    A deterministic Drake world of one scenario.

    It has :class:`~tecpush_ros.sim.world.SimWorld`'s trial interface (no camera, no arm model).
    :meth:`step` advances ``time`` by ``settings.time_step`` (``dk.substeps`` plant steps).
    """

    def __init__(self, scenario, settings=None, dk=None, seed=0, fixed_object=False,
                 gravity=True, hand_free=False):
        """
        Build the world of ``scenario`` (a :class:`~tecpush_ros.core.scenario.Scenario`).

        ``fixed_object``: welded to the table at its initial pose; ``gravity`` False: none;
        ``hand_free``: the hand's x, y and z joints without servos (``bench drake``'s slip
        onset).
        """
        self.sc = sc = scenario
        self.settings = st = settings or SimSettings.from_scenario(scenario)
        self.dk = dk = dk or DrakeSettings()
        self.seed, self.fixed_object = int(seed), bool(fixed_object)
        self.com = np.asarray(sc.com, dtype=float)
        self.top_z = float(sc.height)
        self.gravity = GRAVITY
        self.workspace = scenario_workspace(sc, st.workspace_z)
        self._dir = tempfile.TemporaryDirectory(prefix='tecpush_drake_')
        builder = DiagramBuilder()
        self.h = float(st.time_step) / int(dk.substeps)
        plant, sg = AddMultibodyPlantSceneGraph(builder, self.h)
        plant.set_discrete_contact_approximation(
            getattr(DiscreteContactApproximation, dk.approximation))
        plant.set_stiction_tolerance(float(dk.stiction_tolerance))
        self.plant, self.sg = plant, sg

        def props(mu):
            p = ProximityProperties()
            AddContactMaterial(dk.dissipation, dk.stiffness, CoulombFriction(mu, mu), p)
            return p
        mu_g, mu_p = float(sc.mu_g), float(sc.mu_p)
        world = plant.world_body()
        # the table a slab whose top is z = 0 (a half space draws a warning on every build:
        # Drake's deformable contact does not take one)
        self._table = plant.RegisterCollisionGeometry(
            world, RigidTransform([0.0, 0.0, -0.05]), Box(10.0, 10.0, 0.1), 'table', props(mu_g))
        # the object: its frame at table level, the prism from the feet's height to the top
        foot_h = float(sc.raw['object']['feet'].get('height', 0.004))
        r = float(sc.foot_radius)
        m, iz, ixy, com_z = object_inertia(sc)
        self.mass = np.array([m, m, iz])
        self.com_z = com_z
        obj_inst = plant.AddModelInstance('object')
        self._obj = plant.AddRigidBody('object', obj_inst, SpatialInertia.MakeFromCentralInertia(
            m, [self.com[0], self.com[1], com_z], RotationalInertia(ixy, ixy, iz)))
        prism = _obj_file(sc.polygon.vertices, foot_h, self.top_z, self._dir.name)
        self._prism = plant.RegisterCollisionGeometry(self._obj, RigidTransform(),
                                                      Convex(prism), 'prism', props(mu_p))
        self._feet = [plant.RegisterCollisionGeometry(
            self._obj, RigidTransform([x, y, r]), Sphere(r), f'foot{i}', props(mu_g))
            for i, (x, y) in enumerate(sc.feet)]
        self._foot_index = {g: i for i, g in enumerate(self._feet)}
        if fixed_object:
            x, y, yaw = sc.initial_pose
            plant.WeldFrames(plant.world_frame(), self._obj.body_frame(),
                             RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y, 0.0]))
        # the hand: x, y, z, yaw joints, then the two fingers along the jaw (hand y)
        hand_inst = plant.AddModelInstance('hand')
        tiny = SpatialInertia(0.1, np.zeros(3), UnitInertia.SolidSphere(0.01))
        links = [plant.AddRigidBody(n, hand_inst, tiny) for n in ('hand_x', 'hand_y', 'hand_z')]
        hand = plant.AddRigidBody('hand', hand_inst, SpatialInertia(
            0.3, np.zeros(3), UnitInertia.SolidSphere(0.02)))
        frames = [plant.world_frame()] + [b.body_frame() for b in links] + [hand.body_frame()]
        self._joints = [plant.AddJoint(PrismaticJoint(f'j_{a}', frames[k], frames[k + 1], ax))
                        for k, (a, ax) in enumerate(zip('xyz', np.eye(3)))]
        self._joints.append(plant.AddJoint(RevoluteJoint('j_yaw', frames[3], frames[4],
                                                         [0.0, 0.0, 1.0])))
        fr, fh = float(sc.gripper.finger_radius), float(st.finger_height)
        self._fingers, self._finger_bodies = [], []
        for j, sign in ((0, 1.0), (1, -1.0)):        # finger 1 along the hand's +y, as MuJoCo's
            body = plant.AddRigidBody(f'finger{j + 1}', hand_inst, SpatialInertia(
                0.05, np.zeros(3), UnitInertia.SolidCylinder(fr, fh, [0.0, 0.0, 1.0])))
            self._joints.append(plant.AddJoint(PrismaticJoint(
                f'j_finger{j + 1}', hand.body_frame(), body.body_frame(), [0.0, sign, 0.0])))
            # the finger's side as a column of spheres of its radius, fingertip to top (the
            # module docstring: a cylinder's side on a face is a line Drake meets at one end)
            self._fingers.append([plant.RegisterCollisionGeometry(
                body, RigidTransform([0.0, 0.0, float(z)]), Sphere(fr), f'finger{j + 1}_{k}',
                props(mu_p)) for k, z in enumerate(finger_sphere_heights(fr, fh, dk))])
            self._finger_bodies.append(body)
        gains = [(dk.hand_stiffness, 0.6, st.max_force)] * 3      # stiffness, mass, bound
        gains += [(dk.hand_rot_stiffness, 5e-3, 1e4)]
        gains += [(dk.finger_stiffness, 0.05, st.finger_force)] * 2
        self._servoed = list(range(3 if hand_free else 0, 6))    # of x, y, z, yaw, f1, f2
        for k in self._servoed:
            kp, mass, limit = gains[k]
            joint = self._joints[k]
            act = plant.AddJointActuator(f'a_{joint.name()}', joint, float(limit))
            act.set_controller_gains(PdControllerGains(p=kp, d=2.0 * math.sqrt(kp * mass)))
        plant.set_gravity_enabled(hand_inst, False)
        if not gravity:
            plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        self._hand_inst = hand_inst
        self.hand_free = bool(hand_free)
        plant.Finalize()
        cfm = sg.collision_filter_manager()
        cfm.Apply(CollisionFilterDeclaration().ExcludeBetween(
            GeometrySet([g for gs in self._fingers for g in gs]),
            GeometrySet([self._table, *self._feet])))
        self.diagram = builder.Build()
        self.sim = Simulator(self.diagram)
        self.ctx = self.sim.get_mutable_context()
        self.pc = plant.GetMyMutableContextFromRoot(self.ctx)
        self._forces = plant.get_applied_spatial_force_input_port()
        self._desired = plant.get_desired_state_input_port(hand_inst)
        self.reset()

    # -- state ---------------------------------------------------------------------------
    def reset(self):
        """Return to the scenario's initial state: object at rest, gripper parked and open."""
        self.ctx.SetTime(0.0)
        self.sim.Initialize()
        x, y, yaw = self.sc.initial_pose
        if not self.fixed_object:
            self.plant.SetFreeBodyPose(self.pc, self._obj, RigidTransform(
                RotationMatrix.MakeZRotation(yaw), [x, y, 0.0]))
            self.plant.SetFreeBodySpatialVelocity(self.pc, self._obj, SpatialVelocity(
                np.zeros(3), np.zeros(3)))
        park = self._park()
        self._set_hand(park, self._stroke_cmd)
        self.time, self.steps = 0.0, 0
        self._slips = SlipTracker()
        self.step(int(round(0.05 / self.settings.time_step)))    # settle onto the feet
        self.time, self.steps = 0.0, 0

    def _set_hand(self, tcp, stroke):
        """Put the hand's joints at ``tcp`` and half the ``stroke`` each, at rest."""
        for joint, q in zip(self._joints, [*tcp, stroke / 2, stroke / 2]):
            if isinstance(joint, RevoluteJoint):
                joint.set_angle(self.pc, float(q))
                joint.set_angular_rate(self.pc, 0.0)
            else:
                joint.set_translation(self.pc, float(q))
                joint.set_translation_rate(self.pc, 0.0)
        self._rates = np.zeros(5)
        self._before = np.r_[self._target, self._stroke_target]
        self._fix_desired()

    def close(self):
        """Free the plant and its files."""
        self.sim = self.ctx = self.pc = None
        self._dir.cleanup()

    def _pose(self):
        return self.plant.EvalBodyPoseInWorld(self.pc, self._obj)

    def object_pose(self):
        """Object-frame pose ``(x, y, yaw)`` in the table frame."""
        X = self._pose()
        R = X.rotation().matrix()
        p = X.translation()
        return (float(p[0]), float(p[1]), math.atan2(R[1, 0], R[0, 0]))

    def object_matrix(self):
        """4x4 pose of the object frame (at table level) in the table frame."""
        return self._pose().GetAsMatrix4()

    def object_twist(self):
        """Planar CoM twist ``(vx, vy, wz)`` in table axes [m/s, m/s, rad/s]."""
        V = self.plant.EvalBodySpatialVelocityInWorld(self.pc, self._obj)
        v = self.plant.CalcCenterOfMassTranslationalVelocityInWorld(
            self.pc, [self._obj.model_instance()])
        return np.array([v[0], v[1], V.rotational()[2]])

    def set_object_velocity(self, v, w=0.0):
        """Give the object's frame the velocity ``v`` ``(2,)`` [m/s] and spin ``w`` [rad/s]."""
        self.plant.SetFreeBodySpatialVelocity(self.pc, self._obj, SpatialVelocity(
            [0.0, 0.0, float(w)], [float(v[0]), float(v[1]), 0.0]))

    def object_com(self):
        """Return the object's centre of mass ``(3,)`` [m], table frame."""
        return np.asarray(self.plant.CalcCenterOfMassPositionInWorld(
            self.pc, [self._obj.model_instance()]), float)

    def lift_object(self, z):
        """Put the object's frame ``z`` [m] above the table, at rest (a check's set-up)."""
        X = self._pose()
        self.plant.SetFreeBodyPose(self.pc, self._obj, RigidTransform(
            X.rotation(), [*X.translation()[:2], float(z)]))

    def gap(self, j):
        """Distance [m] Drake's geometry query reports between finger ``j + 1`` and the object."""
        q = self.sg.get_query_output_port().Eval(self.sg.GetMyContextFromRoot(self.ctx))
        return min(float(q.ComputeSignedDistancePairClosestPoints(g, self._prism).distance)
                   for g in self._fingers[j])

    @property
    def physics_step(self):
        """Return the engine's own step [s] (a control step is ``substeps`` of them)."""
        return self.h

    def tcp_pose(self):
        """Measured TCP ``(x, y, z, yaw)`` in the table frame (yaw: heading of TCP x)."""
        q = [j.get_translation(self.pc) for j in self._joints[:3]]
        return (*(float(v) for v in q), float(self._joints[3].get_angle(self.pc)))

    def stroke(self):
        """Measured stroke [m]: the distance between the finger axes."""
        return float(sum(j.get_translation(self.pc) for j in self._joints[4:]))

    def finger_centres(self):
        """Finger axis positions ``(2, 2)`` in the table frame."""
        return np.array([self.plant.EvalBodyPoseInWorld(self.pc, b).translation()[:2]
                         for b in self._finger_bodies])

    # -- commands ------------------------------------------------------------------------
    def place_gripper(self, x, y, z, yaw, stroke=None):
        """Put the TCP at ``(x, y, z, yaw)`` at rest and the fingers at ``stroke`` [m]."""
        self._place(x, y, z, yaw, stroke)
        self._set_hand(self._target, self._stroke_target)

    def _apply_commands(self):
        """Move the targets toward the commands at the speed limits; their rates [unit/s]."""
        self._move_targets()
        self._rates = (np.r_[self._target, self._stroke_target] - self._before) / (
            self.settings.time_step)

    def _fix_desired(self, fraction=1.0):
        """Give the servos the targets ``fraction`` through the control step (:meth:`_ramp`)."""
        at = self._ramp(fraction)
        q = np.array([*at[:4], at[4] / 2, at[4] / 2])
        v = np.array([*self._rates[:4], self._rates[4] / 2, self._rates[4] / 2])
        k = self._servoed
        self._desired.FixValue(self.pc, np.r_[q[k], v[k]])

    # -- external loads and stepping ------------------------------------------------------
    def _fix_forces(self, loads, finger=None):
        out = []
        X = self._pose()
        if finger is not None:
            j, f, r = finger
            body = self._finger_bodies[j]
            F = ExternallyAppliedSpatialForce()
            F.body_index = body.index()
            F.p_BoBq_B = self.plant.EvalBodyPoseInWorld(self.pc, body).inverse().multiply(r)
            F.F_Bq_W = SpatialForce(np.zeros(3), f)
            out.append(F)
        for f, r, tau in loads:
            F = ExternallyAppliedSpatialForce()
            F.body_index = self._obj.index()
            at = X.inverse().multiply(r) if r is not None else np.array(
                [self.com[0], self.com[1], self.com_z])
            F.p_BoBq_B = at
            F.F_Bq_W = SpatialForce([0.0, 0.0, tau], f)
            out.append(F)
        self._forces.FixValue(self.pc, out)

    def step(self, n=1):
        """Advance the world by ``n`` control steps; external loads act during the first."""
        for _ in range(int(n)):
            self._apply_commands()
            self._fix_forces(self._external, self._finger_load)
            t0, sub = self.ctx.get_time(), int(self.dk.substeps)
            for k in range(1, sub + 1):
                self._fix_desired(k / sub)
                self.sim.AdvanceTo(t0 + self.settings.time_step * k / sub)
            if self._external or self._finger_load is not None:
                self._fix_forces([])
                self._external, self._finger_load = [], None
            self.steps += 1
            self.time = self.steps * self.settings.time_step
            self._track_slip()

    # -- contacts ------------------------------------------------------------------------
    def _contacts(self):
        """Yield ``(geometry ids, force on the first's body (3,), point (3,), normal force)``."""
        cr = self.plant.get_contact_results_output_port().Eval(self.pc)
        for i in range(cr.num_point_pair_contacts()):
            info = cr.point_pair_contact_info(i)
            pair = info.point_pair()
            f_b = np.asarray(info.contact_force())        # on B, world axes
            n_ba = np.asarray(pair.nhat_BA_W)             # from B toward A
            yield (pair.id_A, pair.id_B), -f_b, np.asarray(info.contact_point()), \
                float(-f_b @ n_ba), pair.depth

    def _finger_contacts(self, touching_only=True):
        """Yield ``(j, point, force of finger j + 1 on the object (3,), normal force)``."""
        for (a, b), f_a, p, fn, _ in self._contacts():
            for j, gs in enumerate(self._fingers):
                if self._prism in (a, b) and (a in gs or b in gs):
                    # the finger's force on the object: on A if the object is A
                    yield j, p, (f_a if a == self._prism else -f_a), abs(fn)

    def foot_loads(self):
        """Return the normal loads ``(n,)`` [N] on the feet (Drake's contact solve)."""
        loads = np.zeros(len(self._feet))
        for (a, b), f_a, _, fn, _ in self._contacts():
            for g in (a, b):
                if g in self._foot_index:
                    loads[self._foot_index[g]] += abs(fn)
        return loads

    def _track_slip(self):
        touching = [False, False]
        for j, _, _, _ in self._finger_contacts():
            touching[j] = True
        self._slips.update(touching, self.object_matrix, self.finger_centres)
