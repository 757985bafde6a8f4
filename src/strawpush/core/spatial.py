"""Spatial math of poses and twists: Euler angles, rotation matrices, quaternions.

Poses are ``[x, y, z, roll, pitch, yaw]`` in the base frame (extrinsic x-y-z Euler angles,
R = Rz(yaw) Ry(pitch) Rx(roll)); twists ``[vx, vy, vz, wx, wy, wz]`` in the base frame, referred
to the moving frame's origin. Quaternions are ``[w, x, y, z]`` (MuJoCo's order) unless a function
says otherwise.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

__all__ = [
    "euler_to_mat",
    "finger_to_ee_twist",
    "integrate_pose",
    "mat_to_euler",
    "mat_to_quat",
    "matrix_to_pose",
    "pose_to_matrix",
    "residual_twist",
]


def euler_to_mat(rpy: np.ndarray) -> np.ndarray:
    """Rotation matrix from extrinsic x-y-z Euler angles (roll, pitch, yaw)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def mat_to_euler(R: np.ndarray) -> np.ndarray:
    """Extrinsic x-y-z Euler angles (roll, pitch, yaw) of a rotation matrix."""
    pitch = np.arcsin(np.clip(-R[2, 0], -1.0, 1.0))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def integrate_pose(pose: np.ndarray, twist: np.ndarray, dt: float) -> np.ndarray:
    """The pose reached from ``pose`` by applying base-frame ``twist`` for ``dt`` seconds
    (position += v dt, rotation = exp([w] dt) R): what the IK is asked to reach."""
    p = np.asarray(pose, dtype=float)
    tw = np.asarray(twist, dtype=float)
    R = euler_to_mat(p[3:])
    w = tw[3:] * dt
    ang = float(np.linalg.norm(w))
    if ang > 0:
        k = w / ang
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        R = (np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K) @ R
    return np.concatenate([p[:3] + tw[:3] * dt, mat_to_euler(R)])


def mat_to_quat(R: np.ndarray, order: str = "wxyz") -> np.ndarray:
    """Unit quaternion of a rotation matrix, ``[w, x, y, z]`` (``order="wxyz"``, MuJoCo's) or
    ``[x, y, z, w]`` (``order="xyzw"``, the convention of franky's ``Affine``)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q if order == "wxyz" else np.array([q[1], q[2], q[3], q[0]])


def residual_twist(
    rate: float, ee_pose: np.ndarray, pivot_finger: np.ndarray, facing: int = 1
) -> np.ndarray:
    """Base-frame twist at the finger-frame origin of a rotation ``rate`` [rad/s] about the
    contact line: the finger's ``z`` axis (``-z`` for the mirrored mount, ``facing = -1``)
    through ``pivot_finger`` (the reference contact point in the finger frame [m]). The rate is
    checked where it enters the loop (the controller's output, ``PushTask.step``)."""
    r = float(rate)
    if r == 0.0:
        return np.zeros(6)
    R = euler_to_mat(np.asarray(ee_pose, dtype=float)[3:])
    w = (r * facing) * R[:, 2]
    arm = -(R @ np.asarray(pivot_finger, dtype=float))  # origin - pivot, base frame
    return np.concatenate([np.cross(w, arm), w])


def pose_to_matrix(pose: Any) -> np.ndarray:
    """4x4 homogeneous matrix of ``[x y z roll pitch yaw]`` (extrinsic xyz)."""
    p = np.asarray(pose, dtype=float)
    T = np.eye(4)
    T[:3, :3] = euler_to_mat(p[3:])
    T[:3, 3] = p[:3]
    return T


def matrix_to_pose(T: np.ndarray) -> np.ndarray:
    """``[x y z roll pitch yaw]`` of a 4x4 homogeneous matrix (extrinsic xyz)."""
    return np.concatenate([T[:3, 3], mat_to_euler(T[:3, :3])])


def finger_to_ee_twist(twist: np.ndarray, p_finger: np.ndarray, p_ee: np.ndarray) -> np.ndarray:
    """The base-frame twist of the finger-frame origin referred to the end-effector origin."""
    t = np.asarray(twist, dtype=float)
    w = t[3:]
    return np.concatenate([t[:3] + np.cross(w, np.asarray(p_ee) - np.asarray(p_finger)), w])
