"""Where and how a tracked grasp is measured on its object: the centre and the mean yaw of
the grasps around it.

Dense grasps cover a fish from head to tail, and which of them a frame's detector returns
changes from frame to frame; a single grasp's position then slides along the body and its
velocity is not the fish's, and a single grasp's yaw jumps between the detector's angle bins.
The centre and the mean yaw of the grasps connected to the tracked one move with the object.
Base frame throughout."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from dyngrasp.perception.objects import cluster


def object_grasps(translations: np.ndarray, idx: int, link_m: float, radius_m: float) -> np.ndarray:
    """Indices of the grasps connected to grasp `idx` by chains of grasps closer than link_m,
    kept within radius_m of it (two touching objects stay apart beyond that)."""
    near = np.flatnonzero(np.linalg.norm(translations - translations[idx], axis=1) <= radius_m)
    # Pairs, not distances: two grasps at one point (other angles) are linked too.
    labels = cluster(translations[near], cKDTree(translations[near]), link_m)
    own = labels[int(np.flatnonzero(near == idx)[0])]
    return near[labels == own]


def mean_yaw(yaws: np.ndarray, weights: np.ndarray) -> float:
    """Weighted mean of tool yaws (rad) modulo a half turn (a parallel gripper's symmetry),
    in [-pi/2, pi/2)."""
    c = np.sum(weights * np.cos(2 * yaws))
    s = np.sum(weights * np.sin(2 * yaws))
    return float(np.arctan2(s, c) / 2)


def long_axis_yaw(translations: np.ndarray, elongation: float = 4.0) -> float | None:
    """Yaw (rad, modulo a half turn) of the long axis of grasp centres in the horizontal
    plane, where their spread is at least `elongation` times longer than wide; else None.
    A gripper closes across an elongated body: its TCP x lies along this axis."""
    if len(translations) < 3:
        return None
    xy = translations[:, :2] - translations[:, :2].mean(axis=0)
    w, v = np.linalg.eigh(xy.T @ xy)
    if w[1] < elongation * max(w[0], 1e-12):
        return None
    return float(np.arctan2(v[1, 1], v[0, 1]))
