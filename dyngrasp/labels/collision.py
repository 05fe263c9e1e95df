"""Scene collisions of already-labelled grasps: the 3-box gripper (two pads, the palm bar)
placed with each grasp's width and centering, tested against obstacle points.

An object's labels hold its own collisions already; a scene only adds other objects and the
environment, so this pass needs no contact search and runs ~30x faster than relabelling.
Grasp frame as in `kernel.py`: x approach, y closing, z height, origin at the label point.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from dyngrasp.config import GripperGeometryConfig
from dyngrasp.labels.object_labels import neighbourhoods, reach_m


@njit(parallel=True, cache=True)
def _collisions(obs, oidx, n_obs, origins, rotations, depths, valid, widths, shifts, finger_w,
                finger_l, height):
    P, R, D = valid.shape
    hit = np.zeros((P, R, D), np.bool_)
    half_h = 0.5 * height
    for p in prange(P):
        for r in range(R):
            left = 0
            for di in range(D):
                left += valid[p, r, di]
            if left == 0:
                continue
            Rm = rotations[r]
            for k in range(n_obs[p]):
                if left == 0:
                    break   # every depth of this rotation already collides
                q = oidx[p, k]
                px = obs[q, 0] - origins[p, 0]
                py = obs[q, 1] - origins[p, 1]
                pz = obs[q, 2] - origins[p, 2]
                z = px * Rm[0, 2] + py * Rm[1, 2] + pz * Rm[2, 2]
                if abs(z) > half_h:
                    continue
                x = px * Rm[0, 0] + py * Rm[1, 0] + pz * Rm[2, 0]
                y = px * Rm[0, 1] + py * Rm[1, 1] + pz * Rm[2, 1]
                for di in range(D):
                    if not valid[p, r, di] or hit[p, r, di]:
                        continue
                    d = depths[di]
                    # Between or on the pads (an obstacle between them is closed on too), or
                    # the palm bar behind them.
                    if x <= d and x >= d - finger_l - finger_w and \
                            abs(y - shifts[p, r, di]) <= 0.5 * widths[p, r, di] + finger_w:
                        hit[p, r, di] = True
                        left -= 1
    return hit


def scene_collisions(obstacles: np.ndarray, origins: np.ndarray, rotations: np.ndarray,
                     depths: np.ndarray, valid: np.ndarray, widths: np.ndarray, shifts: np.ndarray,
                     gripper: GripperGeometryConfig, neighbours: int = 1024) -> np.ndarray:
    """(P, R, D) bool: grasp (origin p, rotation r, depth d) hits an obstacle point. Only
    `valid` grasps are tested (the others come back False). Frames: all in one (the world's)."""
    origins = np.ascontiguousarray(origins, dtype=np.float64)
    if len(obstacles) == 0 or len(origins) == 0:
        return np.zeros(valid.shape, bool)
    obstacles = np.ascontiguousarray(obstacles, dtype=np.float64)
    oidx, n_obs = neighbourhoods(obstacles, origins, neighbours, reach_m(gripper))
    g = gripper
    return _collisions(obstacles, oidx.astype(np.int64), n_obs.astype(np.int64), origins,
                       np.ascontiguousarray(rotations.reshape(-1, 3, 3), dtype=np.float64),
                       np.asarray(depths, np.float64), np.ascontiguousarray(valid),
                       np.ascontiguousarray(widths, dtype=np.float64),
                       np.ascontiguousarray(shifts, dtype=np.float64),
                       g.finger_width_m, g.finger_length_m, g.height_m)
