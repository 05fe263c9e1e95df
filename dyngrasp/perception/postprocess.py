"""The paper's detection post-processing, for any detector: on the top grasps, gripper
centering (shift along the closing axis so both pads travel equally far to the outermost
points between them) and the 3-box collision check against the partial cloud, which a KD-tree
crops to each grasp's reach first. Frames: grasps and cloud in one frame (the camera's)."""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial import cKDTree

from dyngrasp.config import GripperGeometryConfig
from dyngrasp.grasp import GraspGroup
from dyngrasp.labels.object_labels import run_kernel


SHADOW_CELL = 0.008        # ray bins, in x/z and y/z: ~3 mm at 35 cm
SHADOW_MARGIN_M = 0.005    # behind the observed point by more than this
SHADOW_SAMPLES = (6, 3)    # points along each finger's length and height
# Per sample: share of the finger's length from its top, side (-1, +1), share of its height.
_FINGER_GRID = np.stack(np.meshgrid(np.linspace(0, 1, SHADOW_SAMPLES[0]), [-1.0, 1.0],
                                    np.linspace(-0.5, 0.5, SHADOW_SAMPLES[1]), indexing="ij"),
                        -1).reshape(-1, 3)


def _ray_cell(points: np.ndarray) -> np.ndarray:
    """(N,) one integer per camera ray bin of each point."""
    c = np.floor(points[:, :2] / points[:, 2:3] / SHADOW_CELL).astype(np.int64)
    return c[:, 0] * 1_000_003 + c[:, 1]


def _nearest_per_ray(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted ray bins that hold points, and the index of the nearest point in each."""
    key = _ray_cell(points)
    order = np.lexsort((points[:, 2], key))
    first = np.r_[True, key[order][1:] != key[order][:-1]]
    return key[order][first], order[first]


class PostProcessor:
    """Centres grasps and drops the ones whose gripper would hit the observed points."""

    def __init__(self, gripper: GripperGeometryConfig | None = None, neighbours: int = 256,
                 min_points: int = 2):
        self.gripper = gripper or GripperGeometryConfig()
        self.neighbours, self.min_points = neighbours, min_points
        self.last_timing_ms = 0.0

    def keep_mask(self, gg: GraspGroup, points: np.ndarray, tree: cKDTree | None = None,
                  collision_detection: bool = True) -> tuple[np.ndarray, GraspGroup]:
        """(G,) which grasps survive, and all G grasps centred with their widths re-measured
        (a grasp with nothing between its pads keeps its pose and fails)."""
        t0 = time.perf_counter()
        out = GraspGroup(gg.grasp_group_array.copy())
        if len(gg) == 0:
            self.last_timing_ms = 0.0
            return np.zeros(0, bool), out
        points = np.asarray(points, dtype=np.float64)
        # Each grasp at its own rotation and depth (the kernel evaluates every depth the group
        # uses). Normals only score force closure, which the detector already did: zeros skip it.
        depths, which = np.unique(gg.depths.astype(float), return_inverse=True)
        mu, width, shift = run_kernel(points, np.zeros_like(points), None, gg.translations,
                                      gg.rotation_matrices[:, None], depths, self.neighbours,
                                      self.gripper, self.min_points, per_origin=True,
                                      check_collision=collision_detection, tree=tree)
        i = np.arange(len(gg))
        mu, width, shift = mu[i, 0, which], width[i, 0, which], shift[i, 0, which]
        keep = np.isfinite(mu)
        arr = out.grasp_group_array
        arr[keep, 13:16] += gg.rotation_matrices[keep][:, :, 1] * shift[keep, None]
        arr[keep, 1] = width[keep]
        self.last_timing_ms = 1e3 * (time.perf_counter() - t0)
        return keep, out

    def fingers_in_shadow(self, gg: GraspGroup, points: np.ndarray) -> np.ndarray:
        """(G,) True where part of a finger lies behind an observed point (seen along the
        camera's ray) that is not between the pads: inside something whose top alone the camera
        saw, a neighbour the single view hides (the judge's most common failure on piles)."""
        if len(gg) == 0 or len(points) == 0:
            return np.zeros(len(gg), bool)
        points = np.asarray(points, dtype=np.float64)
        cells, front = _nearest_per_ray(points)
        g = self.gripper
        grid = _FINGER_GRID
        d, w = gg.depths[:, None], gg.widths[:, None]
        # Finger centre lines in each grasp's frame (x approach, y closing, z height), (G, S, 3).
        local = np.stack([d - g.finger_length_m * (1 - grid[None, :, 0]),
                          grid[None, :, 1] * (w / 2 + g.finger_width_m / 2),
                          np.broadcast_to(grid[None, :, 2] * g.height_m, (len(gg), len(grid)))], -1)
        R, t = gg.rotation_matrices, gg.translations
        samples = np.einsum("gij,gsj->gsi", R, local) + t[:, None]
        ahead = samples[..., 2] > 0   # a sample behind the camera is on no ray of it
        key = _ray_cell(np.where(ahead[..., None], samples, [0.0, 0.0, 1.0]).reshape(-1, 3))
        at = np.minimum(np.searchsorted(cells, key), len(cells) - 1)
        seen = (cells[at] == key).reshape(samples.shape[:2]) & ahead
        q = points[front[at]].reshape(samples.shape)
        behind = seen & (q[..., 2] < samples[..., 2] - SHADOW_MARGIN_M)
        q_local = np.einsum("gji,gsj->gsi", R, q - t[:, None])   # the occluder in the grasp frame
        between = (np.abs(q_local[..., 1]) < w / 2) & (q_local[..., 0] <= d)
        return (behind & ~between).any(axis=1)

    def __call__(self, gg: GraspGroup, points: np.ndarray, tree: cKDTree | None = None) -> GraspGroup:
        keep, centred = self.keep_mask(gg, points, tree)
        return centred[keep]
