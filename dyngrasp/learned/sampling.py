"""Seeds and groups: farthest point sampling of graspable points and the cylinder of points
around each seed along its selected view (GSNet's cylinder grouping). Camera frame."""

from __future__ import annotations

import numpy as np
from numba import njit

from dyngrasp.geometry import grasp_rotations
from dyngrasp.learned.network import GROUP_RADIUS_M
from dyngrasp.perception.cloud import voxel_indices

GROUP_VOXEL_M = 0.01   # the group cloud: one point per centimetre voxel
GROUP_BEHIND_M = 0.02  # the cylinder runs from 2 cm in front of the seed to 4 cm behind it
GROUP_AHEAD_M = 0.04


@njit(cache=True)
def _fps(points, count, start):
    n = points.shape[0]
    out = np.empty(count, np.int64)
    dist = np.full(n, np.inf)
    cur = start
    for i in range(count):
        out[i] = cur
        best, arg = -1.0, 0
        for j in range(n):
            dx = points[j, 0] - points[cur, 0]
            dy = points[j, 1] - points[cur, 1]
            dz = points[j, 2] - points[cur, 2]
            d = dx * dx + dy * dy + dz * dz
            if d < dist[j]:
                dist[j] = d
            if dist[j] > best:
                best, arg = dist[j], j
        cur = arg
    return out


def farthest_points(points: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of `count` points spread by farthest point sampling (all of them, when fewer)."""
    if len(points) <= count:
        return np.arange(len(points))
    return _fps(np.ascontiguousarray(points, np.float64), count, int(rng.integers(len(points))))


def group_cloud(points: np.ndarray) -> np.ndarray:
    """Indices of one point per GROUP_VOXEL_M voxel: what the cylinders are grouped from."""
    return voxel_indices(points, GROUP_VOXEL_M)


def view_frames(approaches: np.ndarray) -> np.ndarray:
    """(M, 3, 3) frames with x along each approach (angle 0 of `grasp_rotations`)."""
    return grasp_rotations(approaches, 1)[:, 0]


def cylinder_groups(points: np.ndarray, group_idx: np.ndarray, seeds: np.ndarray,
                    frames: np.ndarray, k: int):
    """For each seed (M, 3) with its view frame (M, 3, 3): k points of the group cloud
    (indices into group_idx) inside its cylinder, nearest first, padded with the nearest
    one; and their coordinates in the view frame / GROUP_RADIUS_M, (M, k, 3).

    Of the 4k group points nearest the seed (within reach of the cylinder), those inside are
    taken every other one, so a group spans ~3 cm; an empty cylinder gives the nearest point
    at the seed's own place. The group clouds are small (hundreds of points): a direct scan
    picks them faster than a k-d tree query (7 -> 1.9 ms for 512 seeds on a tank frame)."""
    gp = points[group_idx]
    nb, empty = _cylinders(np.ascontiguousarray(gp, np.float64), np.ascontiguousarray(seeds, np.float64),
                           np.ascontiguousarray(frames, np.float32), min(4 * k, len(gp)), k,
                           GROUP_RADIUS_M + GROUP_AHEAD_M, np.float32(GROUP_BEHIND_M),
                           np.float32(GROUP_AHEAD_M), np.float32(GROUP_RADIUS_M))
    # The coordinates by numpy's own product, as the network was trained on them.
    local = np.matmul((gp[nb] - seeds[:, None]).astype(np.float32), frames.astype(np.float32))
    local[empty] = 0.0
    return nb, (local / GROUP_RADIUS_M).astype(np.float32)


@njit(cache=True)
def _cylinders(gp, seeds, frames, kk, k, reach, behind, ahead, radius):
    M, n = seeds.shape[0], gp.shape[0]
    nb = np.zeros((M, k), np.int64)
    empty = np.ones(M, np.bool_)
    d2 = np.empty(n)               # the points within reach, nearest first (insertion sort:
    near = np.empty(n, np.int64)   # a few dozen a seed, no allocation per seed)
    reach2 = reach * reach
    for m in range(M):
        c = 0
        for j in range(n):
            d = (gp[j, 0] - seeds[m, 0]) ** 2 + (gp[j, 1] - seeds[m, 1]) ** 2 + (gp[j, 2] - seeds[m, 2]) ** 2
            if d >= reach2:
                continue
            r = c
            while r > 0 and d2[r - 1] > d:
                d2[r], near[r] = d2[r - 1], near[r - 1]
                r -= 1
            d2[r], near[r] = d, j
            c += 1
        if c == 0:
            continue   # nothing within reach: index 0 at the seed's place
        taken = 0      # inside points among the kk nearest, every other one kept
        for r in range(min(c, kk)):
            j = near[r]
            dx = np.float32(gp[j, 0] - seeds[m, 0])
            dy = np.float32(gp[j, 1] - seeds[m, 1])
            dz = np.float32(gp[j, 2] - seeds[m, 2])
            lx = dx * frames[m, 0, 0] + dy * frames[m, 1, 0] + dz * frames[m, 2, 0]
            ly = dx * frames[m, 0, 1] + dy * frames[m, 1, 1] + dz * frames[m, 2, 1]
            lz = dx * frames[m, 0, 2] + dy * frames[m, 1, 2] + dz * frames[m, 2, 2]
            if not (lx >= -behind and lx <= ahead and np.sqrt(ly * ly + lz * lz) <= radius):
                continue
            if taken % 2 == 0 and taken // 2 < k:
                nb[m, taken // 2] = j
            taken += 1
        if taken == 0:
            nb[m, :] = near[0]   # the nearest point, at the seed's own place
            continue
        empty[m] = False
        for q in range((taken + 1) // 2, k):   # padded with the nearest inside
            nb[m, q] = nb[m, 0]
    return nb, empty
