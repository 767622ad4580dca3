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
The Franka Panda of ``pybullet_data`` as the arm that carries the gripper (no rclpy).

The arm's flange ends in ``panda_grasptarget`` (the Panda hand's fingertip centre), which is
held at the top-down TCP (:func:`~tecpush_ros.core.frames.tcp_quaternion`): TCP setpoints go
through pybullet's damped least-squares inverse kinematics with the joint limits and a rest
pose, and the seven joints follow in position control with the Panda's torque limits.  The
arm's own links do not collide (the scenario's fingers, carried by the flange, make the
contacts); its hand fingers stay shut.

:class:`ArmReach` answers, for TCP poses or a whole path, whether the arm reaches them within
``POSITION_TOL`` and ``ANGLE_TOL`` with every joint inside its limits, in a physics client of
its own (so queries never disturb a running world); the pusher's plan check calls it through
:attr:`~tecpush_ros.core.pusher.PlanLimits.reachable`.
"""

import math

import numpy as np
import pybullet
import pybullet_data
from pybullet_utils import bullet_client
from tecpush_ros.core.frames import tcp_quaternion

URDF = 'franka_panda/panda.urdf'
ARM_JOINTS = tuple(range(7))              # panda_joint1 .. panda_joint7
HAND_FINGERS = (9, 10)                    # the Panda's own fingers (kept shut)
TCP_LINK = 11                             # panda_grasptarget
# a top-down rest pose (elbow up) that IK is pulled towards
REST = (0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785)
# seeds of a TCP reached without a pose before it: the wrist (joint 7) turned either way
SEEDS = tuple(REST[:6] + (q7,) for q7 in (REST[6], 2.6, -2.6, -0.785))
POSITION_TOL = 5e-4                       # [m] a reached TCP within this of the setpoint
ANGLE_TOL = math.radians(0.5)             # [rad] and within this in orientation
JOINT_MARGIN = 1e-3                       # [rad] inside the limits
# pybullet's position servo is velocity-level: gain 1 reaches the IK target in one step as far
# as the torque limits allow (0.004 mm p95 lag at 5 cm/s; 0.3 left 0.54 mm, 0.6 0.16 mm)
POSITION_GAIN = 1.0
#: IK iterations a physics step (seeded from the joints now; a target moves under 0.1 mm a
#: step): the hand's p95 error against the target 0.05 mm on the default push (50: 0.002 mm)
#: for 7 % less of a step's CPU (``bench sim``'s ``arm_*``).
DRIVE_IK_ITERATIONS = 10


def _angle_between(q1, q2):
    d = abs(float(np.dot(q1, q2)))
    return 2.0 * math.acos(min(1.0, d))


class _Panda:
    """A Panda in physics client ``p`` at base ``(x, y, yaw)`` (table frame, on the table)."""

    def __init__(self, p, base=(0.0, 0.0, 0.0)):
        self.p = p
        p.setAdditionalSearchPath(pybullet_data.getDataPath())
        x, y, yaw = (float(v) for v in base)
        self.base = (x, y, yaw)
        self.body = p.loadURDF(URDF, [x, y, 0.0], p.getQuaternionFromEuler([0.0, 0.0, yaw]),
                               useFixedBase=True)
        for link in range(-1, p.getNumJoints(self.body)):
            p.setCollisionFilterGroupMask(self.body, link, 0, 0)
        info = [p.getJointInfo(self.body, j) for j in ARM_JOINTS]
        self.lower = np.array([i[8] for i in info])
        self.upper = np.array([i[9] for i in info])
        self.max_torque = np.array([i[10] for i in info])
        self.max_velocity = np.array([i[11] for i in info])
        self.names = [i[1].decode() for i in info]
        self.set_joints(REST)

    def set_joints(self, q):
        """Put the arm at joint positions ``q`` ``(7,)`` [rad] at rest."""
        for j, v in zip(ARM_JOINTS, q):
            self.p.resetJointState(self.body, j, float(v), 0.0)
        for j in HAND_FINGERS:
            self.p.resetJointState(self.body, j, 0.0, 0.0)

    def link_poses(self):
        """Return ``[(link name, position (3,), quaternion (4,))]`` of the base and every link."""
        p, b = self.p, self.body
        pos, q = p.getBasePositionAndOrientation(b)      # the base's inertial frame: undo it
        inertial = p.getDynamicsInfo(b, -1)[3:5]
        pos, q = p.multiplyTransforms(pos, q, *p.invertTransform(*inertial))
        out = [('panda_link0', np.array(pos), np.array(q))]
        for j in range(p.getNumJoints(b)):
            ls = p.getLinkState(b, j, computeForwardKinematics=True)
            out.append((p.getJointInfo(b, j)[12].decode(), np.array(ls[4]), np.array(ls[5])))
        return out

    def joints(self):
        """Joint positions ``(7,)`` [rad], velocities ``(7,)`` and torques ``(7,)``."""
        st = self.p.getJointStates(self.body, ARM_JOINTS)
        return (np.array([s[0] for s in st]), np.array([s[1] for s in st]),
                np.array([s[3] for s in st]))

    def tcp(self):
        """Reached TCP ``(position (3,), quaternion (4,))``, table frame, by forward kinematics."""
        ls = self.p.getLinkState(self.body, TCP_LINK, computeForwardKinematics=True)
        return np.array(ls[4]), np.array(ls[5])

    def ik(self, position, yaw, iterations=200):
        """Joint positions ``(7,)`` for a TCP at ``position``, heading ``yaw`` (seeded here)."""
        q = self.p.calculateInverseKinematics(
            self.body, TCP_LINK, [float(v) for v in position], tcp_quaternion(yaw),
            lowerLimits=self.lower.tolist(), upperLimits=self.upper.tolist(),
            jointRanges=(self.upper - self.lower).tolist(), restPoses=list(REST),
            maxNumIterations=int(iterations), residualThreshold=1e-7)
        return np.array(q[:7])


class PandaArm(_Panda):
    """The arm in a running world: joint position control towards the IK of each setpoint."""

    def __init__(self, p, base=(0.0, 0.0, 0.0), torque_scale=1.0):
        """Load the arm in the world's client ``p``; ``torque_scale`` scales the Panda's limits."""
        super().__init__(p, base)
        self.torque_scale = float(torque_scale)
        for j in HAND_FINGERS:
            p.setJointMotorControl2(self.body, j, p.POSITION_CONTROL, targetPosition=0.0,
                                    force=20.0)

    def attach(self, hand):
        """Hold body ``hand`` (its base frame is the TCP) at the flange; the constraint id."""
        return self.p.createConstraint(self.body, TCP_LINK, hand, -1, self.p.JOINT_FIXED,
                                       [0, 0, 0], [0, 0, 0], [0, 0, 0],
                                       parentFrameOrientation=[0, 0, 0, 1],
                                       childFrameOrientation=[0, 0, 0, 1])

    def place(self, position, yaw):
        """Put the arm at rest with its TCP at ``position`` / ``yaw`` (IK iterated from REST)."""
        self.set_joints(REST)
        for _ in range(5):
            self.set_joints(self.ik(position, yaw))
        return self.joints()[0]

    def drive(self, position, yaw):
        """Set the joint targets for a TCP at ``position`` / ``yaw`` (IK from the state now)."""
        q = np.clip(self.ik(position, yaw, DRIVE_IK_ITERATIONS), self.lower, self.upper)
        self.p.setJointMotorControlArray(
            self.body, list(ARM_JOINTS), self.p.POSITION_CONTROL, targetPositions=q.tolist(),
            forces=(self.torque_scale * self.max_torque).tolist(),
            positionGains=[POSITION_GAIN] * 7, velocityGains=[1.0] * 7)
        return q

    def snapshot(self):
        """Joint positions and velocities (for the friction fixed point's repeated steps)."""
        q, v, _ = self.joints()
        return q, v

    def restore(self, snap):
        """Go back to :meth:`snapshot`."""
        for j, x, v in zip(ARM_JOINTS, *snap):
            self.p.resetJointState(self.body, j, float(x), float(v))


class ArmReach:
    """
    Reachability of TCP poses by a Panda at ``base``, in a physics client of its own.

    >>> reach = ArmReach((0.0, 0.0, 0.0))
    >>> reach.check([[0.5, 0.0, 0.1, 0.0]]) is None      # in front of the base, 10 cm up
    True
    >>> reach.check([[1.2, 0.0, 0.1, 0.0]])[:28]          # beyond its 0.855 m reach
    'TCP 1 of 1 at (1.200, 0.000,'
    >>> reach.close()
    """

    def __init__(self, base=(0.0, 0.0, 0.0), position_tol=POSITION_TOL, angle_tol=ANGLE_TOL):
        """Start the client and load the arm at ``base`` ``(x, y, yaw)`` [m, m, rad]."""
        self._client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        self.arm = _Panda(self._client, base)
        self.position_tol, self.angle_tol = float(position_tol), float(angle_tol)

    def solve(self, tcp, seed=None, iterations=50):
        """
        Joints ``(7,)`` for one TCP ``(x, y, z, yaw)`` and its residual ``(metres, radians)``.

        IK (200 steps) is repeated up to ``iterations`` times from ``seed``, as a path is
        followed from the pose before, until 0.1 of the tolerances (a wrist near a joint limit
        converged only after 50: 7.0 deg off after 5, 0.17 deg after 50).  Without a seed, each
        of :data:`SEEDS` in turn until one converges: IK is local, and from REST alone a TCP
        turned -176 deg, where the arm itself had gone, came out 26 mm off.
        """
        if seed is None:
            best = None
            for s in SEEDS:
                q, err = self.solve(tcp, s, iterations)
                if best is None or err[0] / self.position_tol + err[1] / self.angle_tol < \
                        best[1][0] / self.position_tol + best[1][1] / self.angle_tol:
                    best = (q, err)
                if err[0] <= self.position_tol and err[1] <= self.angle_tol:
                    break
            return best
        a = self.arm
        a.set_joints(seed)
        x, y, z, yaw = (float(v) for v in tcp)
        for _ in range(int(iterations)):
            q = np.clip(a.ik((x, y, z), yaw), a.lower + JOINT_MARGIN, a.upper - JOINT_MARGIN)
            a.set_joints(q)
            pos, quat = a.tcp()
            err = (float(np.linalg.norm(pos - (x, y, z))),
                   _angle_between(quat, tcp_quaternion(yaw)))
            if err[0] <= 0.1 * self.position_tol and err[1] <= 0.1 * self.angle_tol:
                break
        return q, err

    def check(self, tcps, seed=None, spacing=5e-3, turn=math.radians(2.0)):
        """
        Return ``None`` when every TCP ``(k, 4)`` is reached in turn, else why the first is not.

        The residual is the forward kinematics of the joints IK gave, clipped to the joint
        limits: a pose that needs a joint past its limit is missed by more than the tolerance.
        Along a path, a sample is solved once the TCP has moved ``spacing`` [m] or turned
        ``turn`` [rad] from the last one solved (and the last sample always): ~0.5 ms each.
        """
        tcps = np.asarray(tcps, dtype=float).reshape(-1, 4)
        q, last = seed, None
        for k, t in enumerate(tcps):
            if last is not None and k + 1 < len(tcps) and np.linalg.norm(
                    t[:3] - last[:3]) < spacing and abs(t[3] - last[3]) < turn:
                continue
            last = t
            q, (dp, da) = self.solve(t, q)
            if dp > self.position_tol or da > self.angle_tol:
                return (f'TCP {k + 1} of {len(tcps)} at ({t[0]:.3f}, {t[1]:.3f}, {t[2]:.3f}) m, '
                        f'yaw {math.degrees(t[3]):.1f} deg: the arm misses it by '
                        f'{1e3 * dp:.1f} mm / {math.degrees(da):.2f} deg (reach or joint '
                        'limits)')
        return None

    def __call__(self, tcps):
        """:meth:`check`, as :attr:`~tecpush_ros.core.pusher.PlanLimits.reachable` calls it."""
        return self.check(tcps)

    def close(self):
        """Disconnect the client."""
        if self._client is not None:
            self._client.disconnect()
            self._client = None
