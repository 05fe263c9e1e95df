"""`oracle` perception: grasps built from simulator truth for the fish the camera can see.

An upper bound that validates the controller and the harness. It reads ground truth, so it is
never a default of the product.
"""

from __future__ import annotations

import time

import numpy as np

from dyngrasp.geometry import inv_T, make_T
from dyngrasp.grasp import GraspGroup
from dyngrasp.perception.base import PerceptionResult
from dyngrasp.perception.frame import RGBDFrame
from sim_fish.scene import FISH_SHAPES
from sim_fish.truth import GroundTruth

FEATURE_DIM = len(FISH_SHAPES) + 12


class OraclePerception:
    """One top-down grasp across the middle of each visible, uncaught fish in the water.

    Scores fall from 0.9 at the image centre to 0.5 at its corners, as a detector's do for
    objects it sees whole rather than at the edge of view."""

    name = "oracle"

    def __init__(self, truth: GroundTruth, water_z: float, min_range_m: float = 0.1):
        self.truth, self.water_z, self.min_range_m = truth, water_z, min_range_m
        self._shape_index = {s.name: i for i, s in enumerate(FISH_SHAPES)}

    def detect(self, frame: RGBDFrame) -> PerceptionResult:
        start = time.perf_counter()
        cam_T_base = inv_T(frame.base_T_cam)
        h, w = frame.depth.shape
        poses, widths, depths, ids, feats, scores = [], [], [], [], [], []
        for fish in self.truth.fish():
            if fish.caught or fish.submerged < 0.5:
                continue
            a, b, c = fish.half_size
            T = fish.world_T_fish
            top = T[:3, 3] + np.array([0.0, 0.0, c])
            p_cam = cam_T_base[:3, :3] @ top + cam_T_base[:3, 3]
            if p_cam[2] < self.min_range_m:
                continue
            u = frame.K[0, 0] * p_cam[0] / p_cam[2] + frame.K[0, 2]
            v = frame.K[1, 1] * p_cam[1] / p_cam[2] + frame.K[1, 2]
            if not (0 <= u < w and 0 <= v < h):
                continue
            # Visible only if the sensor saw something near the fish's top there (not occluded).
            ui, vi = int(u), int(v)
            patch = frame.depth[max(vi - 2, 0):vi + 3, max(ui - 2, 0):ui + 3]
            patch = patch[patch > 0]
            if patch.size == 0 or np.min(np.abs(patch - p_cam[2])) > 0.03:
                continue
            heading = T[:3, 0]
            yaw = np.arctan2(heading[1], heading[0])
            side = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
            approach = np.array([0.0, 0.0, -1.0])
            R = np.column_stack([approach, side, np.cross(approach, side)])
            poses.append(make_T(R, top))
            widths.append(2 * b + 0.01)
            depths.append(c + 0.012)
            ids.append(fish.fish_id)
            off_centre = np.hypot((u - w / 2) / (w / 2), (v - h / 2) / (h / 2)) / np.sqrt(2)
            scores.append(0.9 - 0.4 * off_centre)
            onehot = np.zeros(len(FISH_SHAPES))
            onehot[self._shape_index[fish.shape]] = 1.0
            feats.append(np.concatenate([onehot, R.ravel(), top]))
        if poses:
            base = GraspGroup.from_poses(np.array(poses), scores, widths, depths, object_ids=ids)
            grasps = base.transform(cam_T_base)
            features = np.array(feats)
        else:
            grasps, features = GraspGroup(), np.zeros((0, FEATURE_DIM))
        return PerceptionResult(grasps, features, frame.stamp_ns, frame.base_T_cam.copy(),
                                time.perf_counter() - start)
