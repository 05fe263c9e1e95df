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
from dyngrasp.labels.object_labels import reach_m, run_kernel
from dyngrasp.perception.normals import estimate_normals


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
        # Normals only score force closure, which the detector already did: zeros skip it.
        depths, which = np.unique(gg.depths.astype(float), return_inverse=True)
        mu, width, shift = run_kernel(points, np.zeros_like(points), None, gg.translations,
                                      gg.rotation_matrices[:, None], depths,
                                      self.neighbours, self.gripper, self.min_points,
                                      per_origin=True, check_collision=collision_detection,
                                      tree=tree)
        # One rotation per grasp, the detector's few depths for each: take its own.
        i = np.arange(len(gg))
        mu, width, shift = mu[i, 0, which], width[i, 0, which], shift[i, 0, which]
        keep = np.isfinite(mu)
        arr = out.grasp_group_array
        arr[keep, 13:16] += gg.rotation_matrices[keep][:, :, 1] * shift[keep, None]
        arr[keep, 1] = width[keep]
        self.last_timing_ms = 1e3 * (time.perf_counter() - t0)
        return keep, out

    def friction(self, gg: GraspGroup, points: np.ndarray, tree: cKDTree,
                 normal_neighbours: int = 12, contact_band_m: float = 0.004) -> np.ndarray:
        """(G,) force-closure mu of each grasp as it stands, on the observed points (inf:
        nothing to close on), with normals estimated on the points within the grasps' reach
        only (the analytic detector's test and defaults)."""
        if len(gg) == 0:
            return np.zeros(0)
        points = np.asarray(points, dtype=np.float64)
        near = np.unique(np.concatenate(tree.query_ball_point(gg.translations, reach_m(self.gripper))))
        near = near.astype(np.int64)   # (a float array when no point is near)
        normals = np.zeros_like(points)
        if len(near):
            normals[near] = estimate_normals(points[near], normal_neighbours)
        depths, which = np.unique(gg.depths.astype(float), return_inverse=True)
        mu, _, _ = run_kernel(points, normals, None, gg.translations, gg.rotation_matrices[:, None],
                              depths, self.neighbours, self.gripper, self.min_points,
                              per_origin=True, check_collision=False, tree=tree,
                              contact_band_m=contact_band_m)
        return mu[np.arange(len(gg)), 0, which]

    def __call__(self, gg: GraspGroup, points: np.ndarray, tree: cKDTree | None = None) -> GraspGroup:
        keep, centred = self.keep_mask(gg, points, tree)
        return centred[keep]
