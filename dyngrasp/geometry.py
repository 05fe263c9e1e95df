"""SE(3) helpers on 4x4 homogeneous matrices. Transforms are named a_T_b (frame b in frame a)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def make_T(R: np.ndarray | None = None, t: np.ndarray | None = None) -> np.ndarray:
    """Homogeneous 4x4 transform from a rotation matrix and a translation (m)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if t is not None:
        T[:3, 3] = t
    return T


def inv_T(a_T_b: np.ndarray) -> np.ndarray:
    """b_T_a from a_T_b, using the orthonormality of the rotation."""
    R = a_T_b[:3, :3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ a_T_b[:3, 3]
    return out


def rot_z(yaw_rad: float) -> np.ndarray:
    """Rotation about z by yaw (rad)."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_x(angle_rad: float) -> np.ndarray:
    """Rotation about x by angle (rad)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def in_own_frames(a_T_poses: np.ndarray, ids: np.ndarray, a_T_frames: np.ndarray) -> np.ndarray:
    """(N, 4, 4) each pose moved into frame ids[n] of a_T_frames (K, 4, 4); identity where
    ids[n] < 0 (on no frame)."""
    out = np.tile(np.eye(4), (len(ids), 1, 1))
    on = np.asarray(ids) >= 0
    out[on] = np.linalg.inv(a_T_frames)[np.asarray(ids)[on]] @ a_T_poses[on]
    return out


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle (rad) of the relative rotation R_a^T R_b."""
    cos = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(np.arccos(np.clip(cos, -1.0, 1.0)))


def rotation_angles(R1: np.ndarray, R2: np.ndarray) -> np.ndarray:
    """(N1, N2) angles (rad) between every rotation of R1 (N1, 3, 3) and every one of R2."""
    tr = np.einsum("aij,bij->ab", R1, R2)
    return np.arccos(np.clip((tr - 1) / 2, -1.0, 1.0))


def grasp_angles(R1: np.ndarray, R2: np.ndarray) -> np.ndarray:
    """`rotation_angles` between grasp rotations, the smaller of the two half turns about the
    approach (x): a parallel gripper turned so is the same grasp."""
    return np.minimum(rotation_angles(R1, R2), rotation_angles(R1, R2 @ rot_x(np.pi)))


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, rad) of a rotation matrix."""
    return Rotation.from_matrix(R).as_rotvec()


def wrap_angle(angle_rad: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle to [-pi, pi)."""
    return (np.asarray(angle_rad) + np.pi) % (2.0 * np.pi) - np.pi


def top_down_R(yaw_rad: float) -> np.ndarray:
    """Rotation of a tool whose z (approach) points straight down, turned by yaw about world z."""
    return rot_z(yaw_rad) @ rot_x(np.pi)


def tool_yaw(R: np.ndarray) -> float:
    """Yaw (rad) about world z of a tool's x axis; the angle top_down_R inverts."""
    return float(np.arctan2(R[1, 0], R[0, 0]))


def grasp_rotations(approaches: np.ndarray, angles: int) -> np.ndarray:
    """(M, angles, 3, 3) grasp-frame rotations: x = approach, y (closing) turned about x
    through [0, pi) in equal steps, z = x cross y. A turn of pi gives the same grasp."""
    a = approaches / np.linalg.norm(approaches, axis=1, keepdims=True)
    ref = np.where((np.abs(a[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    y0 = np.cross(a, ref)
    y0 /= np.linalg.norm(y0, axis=1, keepdims=True)
    z0 = np.cross(a, y0)
    th = np.arange(angles) * np.pi / angles
    y = np.cos(th)[None, :, None] * y0[:, None] + np.sin(th)[None, :, None] * z0[:, None]
    a = np.broadcast_to(a[:, None], y.shape)
    return np.stack([a, y, np.cross(a, y)], axis=3)
