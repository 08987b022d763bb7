"""Small rotation helpers (pybullet quaternions are x, y, z, w), shared by the Panda worlds and their primitives."""

from __future__ import annotations

import numpy as np
import pybullet


def quat_multiply(a, b) -> np.ndarray:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])  # fmt: skip


def quat_conjugate(q) -> np.ndarray:
    return np.array([-q[0], -q[1], -q[2], q[3]])


def quat_to_rotvec(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q[3] < 0:
        q = -q
    s = np.linalg.norm(q[:3])
    if s < 1e-12:
        return 2.0 * q[:3]
    return q[:3] / s * (2.0 * np.arctan2(s, q[3]))


def rotvec_to_quat(v) -> np.ndarray:
    angle = np.linalg.norm(v)
    if angle < 1e-12:
        return np.array([v[0] / 2, v[1] / 2, v[2] / 2, 1.0])
    axis = np.asarray(v) / angle
    return np.array([*(axis * np.sin(angle / 2)), np.cos(angle / 2)])


def orientation_error(target_quat, quat) -> np.ndarray:
    """World-frame rotation vector that turns ``quat`` into ``target_quat`` (shortest way)."""
    return quat_to_rotvec(quat_multiply(target_quat, quat_conjugate(quat)))


def quat_angle(a, b) -> float:
    """Geodesic angle between two orientations (docs/reference.md, 'Success tests')."""
    return float(2.0 * np.arccos(min(1.0, abs(float(np.dot(a, b))))))


def euler_to_quat(euler) -> np.ndarray:
    return np.array(pybullet.getQuaternionFromEuler([float(x) for x in euler]))


def ee_euler(quat) -> np.ndarray:
    """pybullet roll-pitch-yaw on the gripper chart: roll in [0, 2pi), yaw in [-3pi/2, pi/2)."""
    roll, pitch, yaw = pybullet.getEulerFromQuaternion(quat)
    return np.array([roll % (2 * np.pi), pitch, (yaw + 1.5 * np.pi) % (2 * np.pi) - 1.5 * np.pi])


def clip_norm(v, max_norm: float) -> np.ndarray:
    n = np.linalg.norm(v)
    return v * (max_norm / n) if n > max_norm else v
