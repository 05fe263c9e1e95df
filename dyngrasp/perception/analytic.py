"""The analytic grasp detector: antipodal candidates from surface normals of a single-view cloud,
scored by force closure on the observed points, collision-checked and centred.

A baseline and a fallback for the learned geometry module; needs no training. Frames: the
input cloud and the returned grasps are in the camera frame (OpenCV), like AnyGrasp's.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial import cKDTree

from dyngrasp.config import AnalyticDetectorConfig, GripperGeometryConfig
from dyngrasp.geometry import grasp_rotations
from dyngrasp.grasp import GraspGroup
from dyngrasp.labels.object_labels import run_kernel
from dyngrasp.perception.cloud import checked_cloud
from dyngrasp.perception.normals import estimate_normals
from dyngrasp.perception.objects import cluster
from dyngrasp.perception.postprocess import PostProcessor


def stable_score(centroid: np.ndarray, t: np.ndarray, R: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """The paper's stable score: distance from the object's centre of gravity (uniform density,
    here the centroid of its observed points) to the gripper plane (x, y through t), divided by
    the largest such distance on the same object. 0 = through the centre, 1 = the worst."""
    dist = np.abs(np.einsum("gi,gi->g", R[:, :, 2], centroid - t))
    worst = np.zeros(labels.max() + 1)
    np.maximum.at(worst, labels, dist)
    return dist / np.maximum(worst[labels], 1e-9)


class AnalyticDetector:
    """`get_grasp` shaped like the AnyGrasp SDK's, on a camera-frame cloud."""

    def __init__(self, cfg: AnalyticDetectorConfig | None = None,
                 gripper: GripperGeometryConfig | None = None, seed: int = 0):
        self.cfg = cfg or AnalyticDetectorConfig()
        self.gripper = gripper or GripperGeometryConfig()
        self.rng = np.random.default_rng(seed)
        self.last_timing_ms: dict[str, float] = {}
        self.last_candidates = 0   # grasps found before NMS, last call
        self.postprocess = PostProcessor(self.gripper, self.cfg.neighbours)

    def get_grasp(self, points: np.ndarray, colors: np.ndarray | None = None,
                  approach: np.ndarray | None = None, approach_thresh: float | None = None,
                  region_mask: np.ndarray | None = None, collision_detection: bool = True,
                  max_grasps: int | None = -1) -> tuple[GraspGroup, np.ndarray]:
        """Grasps (camera frame, best first, NMS'd, centred and collision-checked) and, per
        grasp, the mean colour of the 8 observed points nearest its centre.

        approach: preferred approach direction (camera frame); with approach_thresh (rad) only
        grasps within that cone are kept. region_mask: bool per point, grasp seeds only there.
        collision_detection=False skips the 3-box collision test. max_grasps: how many NMS
        keeps (-1: the config's top_k, None: all).
        """
        points = checked_cloud(points, region_mask)
        colors = np.zeros_like(points) if colors is None else np.asarray(colors, np.float64)
        self.last_timing_ms, self.last_candidates = {}, 0
        if len(points) < self.cfg.min_points:
            return GraspGroup(), np.zeros((0, 3))
        cfg, g = self.cfg, self.gripper
        t0 = time.perf_counter()
        tree = cKDTree(points)
        normals = estimate_normals(points, cfg.normal_neighbours, tree)
        if region_mask is None:
            labels = cluster(points, tree, cfg.cluster_radius_m)
        else:
            # Objects are what lies in the region: the floor under them is not part of them
            # (it would pull their centres of mass down); outside points get labels of their own.
            inside = np.flatnonzero(region_mask)
            labels = np.arange(len(points)) + len(points)
            if len(inside):
                labels[inside] = cluster(points[inside], cKDTree(points[inside]), cfg.cluster_radius_m)
            labels = np.unique(labels, return_inverse=True)[1]
        centroids = np.zeros((labels.max() + 1, 3))
        np.add.at(centroids, labels, points)
        centroids /= np.bincount(labels)[:, None]
        t1 = time.perf_counter()
        candidates = np.flatnonzero(region_mask) if region_mask is not None else np.arange(len(points))
        if len(candidates) == 0:
            return GraspGroup(), np.zeros((0, 3))
        seeds = self.rng.choice(candidates, size=min(cfg.seeds, len(candidates)), replace=False)
        # Approach into the surface; with a preferred direction, also along it.
        approaches = [-normals[seeds]] if approach is None else \
            [-normals[seeds], np.broadcast_to(np.asarray(approach, float), (len(seeds), 3))]
        R = np.stack([grasp_rotations(a, cfg.angles) for a in approaches], axis=1)   # (S, V, A, 3, 3)
        R = R.reshape(len(seeds), -1, 3, 3)
        depths = np.asarray(cfg.depths_m, dtype=float)
        # Collisions are checked after NMS on the top grasps only (the paper's post-processing).
        mu, width, shift = run_kernel(points, normals, None, points[seeds], R, depths,
                                      cfg.neighbours, g, cfg.min_points, per_origin=True,
                                      check_collision=False, tree=tree,
                                      contact_band_m=cfg.contact_band_m)
        ok = np.isfinite(mu) & (mu <= cfg.max_friction)
        if approach is not None and approach_thresh is not None:
            pref = np.asarray(approach, float) / np.linalg.norm(approach)
            ok &= (R[:, :, :, 0] @ pref >= np.cos(approach_thresh))[:, :, None]
        own, rot, dep = np.nonzero(ok)
        self.last_candidates = len(own)
        t2 = time.perf_counter()
        self.last_timing_ms = {"normals_clusters": 1e3 * (t1 - t0), "candidates": 1e3 * (t2 - t1),
                               "nms": 0.0, "collision_centering": 0.0}
        if len(own) == 0:
            return GraspGroup(), np.zeros((0, 3))
        Rg = R[own, rot]
        d = depths[dep]
        w = width[own, rot, dep].astype(float)
        t = points[seeds][own] + Rg[:, :, 1] * shift[own, rot, dep][:, None]
        obj = labels[seeds][own]
        # Inference score of the paper: grasp score x (1 - stable score).
        score = (1.1 - mu[own, rot, dep]) * (1.0 - stable_score(centroids[obj], t, Rg, obj))
        # Deepest first among equals: NMS keeps the first, and a deeper grasp closes nearer
        # the middle of the object.
        order = np.lexsort((-d, -score))
        rows = np.column_stack([score, w, np.full(len(own), g.height_m), d,
                                Rg.reshape(-1, 9), t, obj.astype(float)])[order]
        # Colour of the grasp: the mean of the observed points nearest its centre.
        _, near = tree.query(rows[:, 13:16], k=min(8, len(points)))
        feats = colors[near.reshape(len(rows), -1)].mean(axis=1)
        gg = GraspGroup(rows)
        keep = gg.nms_indices(max_keep=cfg.top_k if max_grasps == -1 else max_grasps)
        gg, feats = gg[keep], feats[keep]
        t3 = time.perf_counter()
        self.last_timing_ms["nms"] = 1e3 * (t3 - t2)
        ok, gg = self.postprocess.keep_mask(gg, points, tree, collision_detection)
        self.last_timing_ms["collision_centering"] = 1e3 * (time.perf_counter() - t3)
        return gg[ok], feats[ok]
