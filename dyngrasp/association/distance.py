"""The paper's grasp distance in the object frame: d = dt / w_max + gamma * dR / pi, infinite
between grasps on different objects. Labels only: it needs each grasp's object and pose."""

from __future__ import annotations

import numpy as np

from dyngrasp.geometry import grasp_angles, rotation_angles


def grasp_distances(obj_T_g1: np.ndarray, obj1: np.ndarray, obj_T_g2: np.ndarray,
                    obj2: np.ndarray, w_max_m: float, gamma: float,
                    symmetric: bool = True) -> np.ndarray:
    """(N1, N2) distances between grasps (N, 4, 4) given in their own object's frame; obj*
    (N,) object ids (-1: on no object, infinite to everything). symmetric: a parallel gripper
    turned half a turn about its approach is the same grasp, so dR is the smaller of the two."""
    t = np.linalg.norm(obj_T_g1[:, None, :3, 3] - obj_T_g2[None, :, :3, 3], axis=-1)
    dR = (grasp_angles if symmetric else rotation_angles)(obj_T_g1[:, :3, :3], obj_T_g2[:, :3, :3])
    d = t / w_max_m + gamma * dR / np.pi
    same = (obj1[:, None] == obj2[None, :]) & (obj1[:, None] >= 0)
    return np.where(same, d, np.inf)
