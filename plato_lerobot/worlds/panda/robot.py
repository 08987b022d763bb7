"""The Franka Panda of the 3D worlds, its 50 Hz operational-space torque controller and the waypoint P-law.

``pybullet_data/franka_panda/panda.urdf`` with the Franka hand (the authors' Robotiq variant is not
public); docs/reference.md, '3D robot', '3D controller' and 'Waypoint actions and the P-law'.
"""

from __future__ import annotations

import numpy as np
import pybullet

from plato_lerobot.worlds.panda.geometry import (
    clip_norm,
    ee_euler,
    euler_to_quat,
    orientation_error,
    quat_multiply,
    rotvec_to_quat,
)
from plato_lerobot.worlds.panda.scene import DT, TABLE_TOP_Z

# --- Robot ('3D robot'; here the Franka hand) --------------------------------------------
ROBOT_BASE = (0.4, 0.5, 0.0)
ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
MOVABLE_JOINTS = ARM_JOINTS + FINGER_JOINTS
EE_LINK = 11  # panda_grasptarget, between the finger pads
FINGER_LINKS = (9, 10)  # left, right finger (their pads)
REST_Q = np.array([-np.pi / 2, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
ARM_DAMPING = (0.1, 0.05, 0.04, 0.01, 0.01, 0.01, 0.01)
FINGER_DAMPING = 0.01
EFFORT_LIMITS = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
FINGER_OPEN = 0.04  # m per finger (URDF upper limit); 0 = closed
FINGER_FORCE = 20.0  # N, URDF effort limit of the Franka fingers
FINGER_FRICTION = 1.5
DOWN_EULER = np.array([np.pi, 0.0, -np.pi / 2])  # gripper pointing down, released start orientation
START_HEIGHT = 0.35  # m above the surface for a randomised robot start

# --- Controller ('3D controller': os_torque_control_panda_cfg, xddot_pid) ----------------
KX, KV = 100.0, 20.0
KQ = 3.0
KQD = 2.0 * np.sqrt(KQ)
OSC_REGULARISATION = 1e-6 * np.eye(6)  # keeps the operational-space inertia invertible near singularities

# --- Waypoint P-law ('Waypoint actions and the P-law'; uniform-velocity mode) -------------
KP = np.array([30.0, 30.0, 10.0])
MAX_SPEED = 0.4  # m/s
KO = 30.0
MAX_ANGULAR_SPEED = 10.0  # rad/s
KG = 20.0
MAX_GRIPPER_SPEED = 150.0  # units/s
GRIPPER_CLOSED = 255.0


class PandaRobot:
    """One Panda in a pybullet client: loading, joint state, OSC torque control, P-law, its state vector."""

    def __init__(self):
        self.bullet = None
        self.body: int | None = None

    def load(self, b, ignore_visual_shapes: bool = False) -> int:
        """Load the arm at ``ROBOT_BASE`` with the released joint damping and finger friction."""
        # Visual meshes only feed the renderer; without one, skipping them halves a reset (physics unchanged).
        flags = pybullet.URDF_IGNORE_VISUAL_SHAPES if ignore_visual_shapes else 0
        self.bullet = b
        self.body = b.loadURDF("franka_panda/panda.urdf", ROBOT_BASE, useFixedBase=True, flags=flags)
        for joint, damping in zip(ARM_JOINTS, ARM_DAMPING, strict=True):
            b.changeDynamics(self.body, joint, jointDamping=damping)
        for joint in FINGER_JOINTS:
            b.changeDynamics(self.body, joint, jointDamping=FINGER_DAMPING, lateralFriction=FINGER_FRICTION)
        return self.body

    def pass_through(self, bodies: list[int]) -> None:
        """No collisions between any robot link and ``bodies`` (the walls and platforms)."""
        b = self.bullet
        for link in range(-1, b.getNumJoints(self.body)):
            for other in bodies:
                b.setCollisionFilterPair(self.body, other, link, -1, 0)

    def set_joints(self, arm_q) -> None:
        """Arm joints to ``arm_q``, fingers open, arm motors off (torque control from here on)."""
        b = self.bullet
        for joint, q in zip(ARM_JOINTS, arm_q, strict=True):
            b.resetJointState(self.body, joint, q)
        for joint in FINGER_JOINTS:
            b.resetJointState(self.body, joint, FINGER_OPEN)
        b.setJointMotorControlArray(self.body, list(ARM_JOINTS), pybullet.VELOCITY_CONTROL, forces=[0.0] * 7)

    def start_q(self, xy: np.ndarray) -> tuple[float, ...]:
        """Released robot start: IK-place the gripper above ``xy`` at surface + 0.35 m, pointing down."""
        b = self.bullet
        for joint, q in zip(ARM_JOINTS, REST_Q, strict=True):
            b.resetJointState(self.body, joint, q)
        target = [float(xy[0]), float(xy[1]), TABLE_TOP_Z + START_HEIGHT]
        lower = [b.getJointInfo(self.body, j)[8] for j in MOVABLE_JOINTS]
        upper = [b.getJointInfo(self.body, j)[9] for j in MOVABLE_JOINTS]
        q = b.calculateInverseKinematics(
            self.body,
            EE_LINK,
            target,
            euler_to_quat(DOWN_EULER).tolist(),
            lowerLimits=lower,
            upperLimits=upper,
            jointRanges=[u - lo for u, lo in zip(upper, lower, strict=True)],
            restPoses=[*REST_Q, FINGER_OPEN, FINGER_OPEN],
            maxNumIterations=200,
            residualThreshold=1e-6,
        )
        return tuple(float(x) for x in q[:7])

    def read(self) -> None:
        b = self.bullet
        states = b.getJointStates(self.body, MOVABLE_JOINTS)
        self.q = np.array([s[0] for s in states])
        self.qd = np.array([s[1] for s in states])
        link = b.getLinkState(self.body, EE_LINK, computeLinkVelocity=1, computeForwardKinematics=1)
        self.ee_pos, self.ee_quat = np.array(link[0]), np.array(link[1])
        self.ee_vel, self.ee_angvel = np.array(link[6]), np.array(link[7])

    def control(self, target_pos: np.ndarray, target_quat: np.ndarray, gripper: float) -> None:
        """One 50 Hz OSC torque update ('3D controller') toward the set-point, fingers by position control.

        ``tau = J^T M_x (Kx e - Kv xdot) + N^T M (Kq (q_rest - q) - Kqd qdot) + ID(q, qdot)``
        """
        b = self.bullet
        self.read()
        q, qd = self.q.tolist(), self.qd.tolist()
        zeros = [0.0] * len(MOVABLE_JOINTS)
        jac_lin, jac_ang = b.calculateJacobian(self.body, EE_LINK, [0.0, 0.0, 0.0], q, qd, zeros)
        jac = np.vstack([np.array(jac_lin)[:, :7], np.array(jac_ang)[:, :7]])
        mass = np.array(b.calculateMassMatrix(self.body, q))[:7, :7]
        mass_inv = np.linalg.inv(mass)
        op_mass = np.linalg.inv(jac @ mass_inv @ jac.T + OSC_REGULARISATION)
        error = np.concatenate([target_pos - self.ee_pos, orientation_error(target_quat, self.ee_quat)])
        twist = np.concatenate([self.ee_vel, self.ee_angvel])
        tau_task = jac.T @ (op_mass @ (KX * error - KV * twist))
        jac_bar = mass_inv @ jac.T @ op_mass
        null = np.eye(7) - jac.T @ jac_bar.T
        tau_null = null @ (mass @ (KQ * (REST_Q - self.q[:7]) - KQD * self.qd[:7]))
        tau_bias = np.array(b.calculateInverseDynamics(self.body, q, qd, zeros))[:7]
        tau = np.clip(tau_task + tau_null + tau_bias, -EFFORT_LIMITS, EFFORT_LIMITS)
        b.setJointMotorControlArray(self.body, list(ARM_JOINTS), pybullet.TORQUE_CONTROL, forces=tau.tolist())
        finger = FINGER_OPEN * (1.0 - np.clip(gripper, 0.0, GRIPPER_CLOSED) / GRIPPER_CLOSED)
        b.setJointMotorControlArray(
            self.body,
            list(FINGER_JOINTS),
            pybullet.POSITION_CONTROL,
            targetPositions=[finger, finger],
            forces=[FINGER_FORCE, FINGER_FORCE],
        )

    def setpoint(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """The released P-law: one speed-capped P-step from the current pose toward the waypoint ``action``."""
        position = self.ee_pos + clip_norm(KP * (action[0:3] - self.ee_pos), MAX_SPEED) * DT
        rotation = clip_norm(KO * orientation_error(euler_to_quat(action[3:6]), self.ee_quat), MAX_ANGULAR_SPEED) * DT
        quat = quat_multiply(rotvec_to_quat(rotation), self.ee_quat)
        g = self.gripper_pos()
        gripper = float(
            np.clip(g + np.clip(KG * (action[6] - g), -MAX_GRIPPER_SPEED, MAX_GRIPPER_SPEED) * DT, 0, GRIPPER_CLOSED)
        )
        return position, quat / np.linalg.norm(quat), gripper

    def gripper_pos(self) -> float:
        """0 (open) .. 255 (closed) from the mean finger opening."""
        return float(GRIPPER_CLOSED * (1.0 - np.mean(self.q[7:9]) / FINGER_OPEN))

    def finger_contacts(self) -> tuple[bool, bool]:
        b = self.bullet
        return tuple(bool(b.getContactPoints(bodyA=self.body, linkIndexA=link)) for link in FINGER_LINKS)

    def state(self) -> np.ndarray:
        """``agent_pos``: ee position, ee Euler (gripper chart), linear and angular velocity, gripper, finger contacts."""
        left, right = self.finger_contacts()
        return np.array(
            [*self.ee_pos, *ee_euler(self.ee_quat), *self.ee_vel, *self.ee_angvel, self.gripper_pos(), left, right],
            np.float32,
        )
