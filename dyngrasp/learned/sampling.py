"""Seeds and groups: farthest point sampling of graspable points and the cylinder of points
around each seed along its selected view (GSNet's cylinder grouping). Camera frame."""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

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
                    frames: np.ndarray, k: int, tree: cKDTree | None = None):
    """For each seed (M, 3) with its view frame (M, 3, 3): k points of the group cloud
    (indices into group_idx) inside its cylinder, nearest first, padded with the nearest
    one; and their coordinates in the view frame / GROUP_RADIUS_M, (M, k, 3)."""
    gp = points[group_idx]
    tree = tree or cKDTree(gp)
    kk = min(4 * k, len(gp))
    dist, nb = tree.query(seeds, k=kk, distance_upper_bound=GROUP_RADIUS_M + GROUP_AHEAD_M)
    nb = nb.reshape(len(seeds), kk)
    found = nb < len(gp)
    nb = np.where(found, nb, 0)
    local = np.matmul((gp[nb] - seeds[:, None]).astype(np.float32), frames.astype(np.float32))
    inside = found & (local[..., 0] >= -GROUP_BEHIND_M) & (local[..., 0] <= GROUP_AHEAD_M) & \
        (np.hypot(local[..., 1], local[..., 2]) <= GROUP_RADIUS_M)
    # Inside first (stable: nearest first among them), every other one of the 2k nearest so
    # the group spans ~3 cm, padded with the nearest.
    order = np.argsort(~inside, axis=1, kind="stable")[:, : 2 * k: 2]
    take = np.take_along_axis(inside, order, 1)
    first = order[:, :1]
    order = np.where(take, order, first)
    nb = np.take_along_axis(nb, order, 1)
    local = np.take_along_axis(local, order[..., None], 1)
    local[~np.take_along_axis(inside, first, 1)[:, 0]] = 0.0   # an empty cylinder: the seed alone
    if order.shape[1] < k:
        pad = k - order.shape[1]
        nb = np.concatenate([nb, np.repeat(nb[:, :1], pad, 1)], 1)
        local = np.concatenate([local, np.repeat(local[:, :1], pad, 1)], 1)
    return nb, (local / GROUP_RADIUS_M).astype(np.float32)
