"""The gripper's TCP and the graspnetAPI grasp frame: the one place their relation is stated.

TCP frame (site `tcp`, fingertip centre): z = approach, y = closing, x = y cross z.
Grasp frame (graspnetAPI / AnyGrasp SDK): x = approach, y = closing, z = height; its origin is
the grasp point and the fingertips reach `depth` further along x.

So  base_T_tcp = base_T_grasp @ grasp_T_tcp(depth), with
    grasp_T_tcp = [ grasp_R_tcp | (depth, 0, 0) ].
"""

from __future__ import annotations

import numpy as np

# Columns: TCP x, y, z axes expressed in the grasp frame (tcp z = grasp x, tcp y = grasp y).
GRASP_R_TCP = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def grasp_T_tcp(depth_m: float) -> np.ndarray:
    """TCP pose in the grasp frame for a grasp of the given depth (m)."""
    T = np.eye(4)
    T[:3, :3] = GRASP_R_TCP
    T[0, 3] = depth_m
    return T


def base_T_tcp_from_grasp(base_T_grasp: np.ndarray, depth_m: float) -> np.ndarray:
    """Where the TCP must be to execute a grasp given in the base frame."""
    return base_T_grasp @ grasp_T_tcp(depth_m)


def base_T_grasp_from_tcp(base_T_tcp: np.ndarray, depth_m: float) -> np.ndarray:
    """The grasp frame that a TCP pose executes (inverse of base_T_tcp_from_grasp)."""
    return base_T_tcp @ np.linalg.inv(grasp_T_tcp(depth_m))
