"""Where and how a tracked grasp is measured on its object: the centre and the mean yaw of
the grasps around it, and the object's speed from the ends of its cloud segment.

Dense grasps cover a fish from head to tail, and which of them a frame's detector returns
changes from frame to frame; a single grasp's position then slides along the body and its
velocity is not the fish's, and a single grasp's yaw jumps between the detector's angle bins.
The centre and the mean yaw of the grasps connected to the tracked one move with the object.
Base frame throughout."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from dyngrasp.perception.object_row import AXIS, CUT, EXTENT, OBJECT_DIM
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


def lies_along(row: np.ndarray) -> bool:
    """Whether an object row (`perception/object_row.py`) is elongated along a horizontal axis
    (not round, not standing on end): only then has it a yaw and tips to measure."""
    return bool(np.hypot(*row[AXIS][:2]) > 0.5)


def seen_end_speed(previous_row: np.ndarray, row: np.ndarray, dt_s: float) -> tuple[float, np.ndarray] | None:
    """(speed along the axis (m/s), unit horizontal axis) of an elongated object from two of its
    cloud segments dt_s apart (object rows, `perception/object_row.py`): the mean motion of the
    ends seen in both (not cut by the edge of view); None when no end is.

    The segment's centre is a poor velocity sensor: which part of the body is in view changes as
    the wrist camera moves, and its centroid slides with it (frame to frame, a speed error of
    3 cm/s median). A seen end is the body's tip and moves with it (1.8 cm/s)."""
    if dt_s <= 0 or previous_row.shape[-1] < OBJECT_DIM or row.shape[-1] < OBJECT_DIM:
        return None
    if not lies_along(row) or not lies_along(previous_row):
        return None
    axis, prev_axis = row[AXIS], previous_row[AXIS]
    (lo, hi), cut = row[EXTENT], row[CUT] > 0.5
    if axis @ prev_axis < 0:   # principal axes have no sign: turn this one to match
        axis, (lo, hi), cut = -axis, (-hi, -lo), cut[::-1]
    (prev_lo, prev_hi), prev_cut = previous_row[EXTENT], previous_row[CUT] > 0.5
    unit = axis[:2] / np.linalg.norm(axis[:2])
    speeds = [float(((row[:3] + s * axis) - (previous_row[:3] + p * prev_axis))[:2] @ unit) / dt_s
              for s, p, c, pc in ((lo, prev_lo, cut[0], prev_cut[0]), (hi, prev_hi, cut[1], prev_cut[1]))
              if not c and not pc]
    return (float(np.mean(speeds)), unit) if speeds else None
