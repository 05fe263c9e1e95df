"""The learned detector: GeometryNet's dense grasps from one single-view cloud, decoded into a
GraspGroup and passed through the paper's post-processing. Camera frame in and out, like the
AnyGrasp SDK's `get_grasp`; the same call shape as `AnalyticDetector`."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
from scipy.spatial import cKDTree

from dyngrasp.association.embedder import Embedder
from dyngrasp.association.inputs import AssociationInputs, color_groups, pose_rows
from dyngrasp.config import GripperGeometryConfig, LabelConfig, LearnedDetectorConfig
from dyngrasp.exceptions import CheckpointError, PerceptionInputError
from dyngrasp.geometry import grasp_rotations
from dyngrasp.grasp import GraspGroup
from dyngrasp.learned.checkpoint import load_weights
from dyngrasp.learned.network import GeometryNet
from dyngrasp.learned.pipeline import encode, grasp_head, templates
from dyngrasp.learned.raster import VirtualCamera
from dyngrasp.learned.sampling import farthest_points
from dyngrasp.perception.cloud import checked_cloud
from dyngrasp.perception.postprocess import PostProcessor

MIN_POINTS = 16
POSTPROCESS_NEIGHBOURS = 1024   # cloud points within reach the post-processing looks at (as analytic's)
COLOR_POINTS = 16   # the paper's K: points of each grasp's colour group
# Half a turn about the optical axis (camera frame): the raster maps onto itself (its principal
# point is the image centre) and every grasp's angle keeps its index (`grasp_rotations`).
HALF_TURN = np.array([-1.0, -1.0, 1.0])


def decode(scores: np.ndarray, widths: np.ndarray, stable: np.ndarray, approaches: np.ndarray,
           origins: np.ndarray, depths: np.ndarray, height: float, max_width: float,
           min_score: float) -> tuple[GraspGroup, np.ndarray]:
    """One grasp per seed, its best (angle, depth) by score x (1 - stable) (the paper's
    inference score); scores (M, A, D), widths (M, A, D), stable (M, A) in [0, 1],
    approaches and origins (M, 3). Returns the grasps (unsorted) and the seeds they came from."""
    M, A, D = scores.shape
    final = np.clip(scores, 0, 1) * (1 - np.clip(stable, 0, 1))[:, :, None]
    best = final.reshape(M, -1).argmax(axis=1)
    a, d = best // D, best % D
    m = np.arange(M)
    s = final[m, a, d]
    keep = s > min_score
    R = grasp_rotations(approaches, A)[m, a]
    rows = np.column_stack([s, np.clip(widths[m, a, d], 0, max_width), np.full(M, height),
                            depths[d], R.reshape(M, 9), origins, np.full(M, -1.0)])
    return GraspGroup(rows[keep]), np.flatnonzero(keep)


class LearnedDetector:
    """`get_grasp` on a camera-frame cloud with the trained network."""

    def __init__(self, cfg: LearnedDetectorConfig | None = None,
                 gripper: GripperGeometryConfig | None = None, seed: int = 0,
                 net: GeometryNet | None = None, embedder: Embedder | None = None):
        """embedder: the association network; with it, `get_grasp`'s features are its
        feature vectors."""
        self.cfg = cfg or LearnedDetectorConfig()
        self.gripper = gripper or GripperGeometryConfig()
        net_given = net is not None
        if net is None:
            net, self.meta = load_weights(self.cfg.weights)
        else:
            self.meta = {}
        self.net = net.for_inference()   # a copy: a network handed in by training stays as it is
        self.embedder = embedder
        self.grasp_features = self.net.grasp[-1].in_features
        if embedder is not None and (embedder.shape.seed_features, embedder.shape.grasp_features) \
                != (self.net.shape.point_features, self.grasp_features):
            raise CheckpointError(f"{self.cfg.association_weights}: association weights for "
                                  f"{embedder.shape.seed_features} + {embedder.shape.grasp_features} "
                                  f"features, the geometry module gives {self.net.shape.point_features}"
                                  f" + {self.grasp_features}")
        trained_on = (embedder.meta.get("recipe") or {}).get("geometry_weights") if embedder else None
        if trained_on and not net_given and Path(trained_on).name != Path(self.cfg.weights).name:
            # Same shapes, other features: the association network would compare noise.
            raise CheckpointError(
                f"{self.cfg.association_weights}: trained on the features of {trained_on}, but "
                f"perception.learned.weights is {self.cfg.weights}; set "
                f"perception.learned.association_weights: null, or train the association module "
                f"on these weights (dyngrasp train association)")
        # A network handed in without a card uses the label recipe's depths.
        self.depths = np.asarray(self.meta.get("depths_m", LabelConfig().depths_m), float)
        if len(self.depths) != self.net.shape.depths:
            raise CheckpointError(f"{self.cfg.weights}: {len(self.depths)} depths in its meta, "
                                  f"{self.net.shape.depths} in the network")
        self.templates = templates(self.net.shape.views)
        self.camera = VirtualCamera()
        self.rng = np.random.default_rng(seed)
        self.postprocess = PostProcessor(self.gripper, POSTPROCESS_NEIGHBOURS)
        self.last_timing_ms: dict[str, float] = {}
        self.last_candidates = 0   # grasps decoded before NMS, last call
        torch.set_num_threads(self.cfg.threads)

    def get_grasp(self, points: np.ndarray, colors: np.ndarray | None = None,
                  approach: np.ndarray | None = None, approach_thresh: float | None = None,
                  region_mask: np.ndarray | None = None, collision_detection: bool = True,
                  max_grasps: int | None = -1) -> tuple[GraspGroup, np.ndarray]:
        """Grasps (camera frame, best first, NMS'd, centred, collision-checked) and one feature
        row each: the association module's (C = 256) when the detector has an embedder, else
        the seed feature. Arguments as `AnalyticDetector.get_grasp`: the approach cone limits
        the views a seed may pick."""
        gg, inputs = self.detect(points, colors, approach, approach_thresh, region_mask,
                                 collision_detection, max_grasps)
        if self.embedder is None:
            return gg, inputs.seed
        t0 = time.perf_counter()
        feats = self.embedder(inputs)
        # Colour grouping (in detect) and the network: what association adds to a frame.
        self.last_timing_ms["association"] = self.last_timing_ms.get("association", 0.0) \
            + 1e3 * (time.perf_counter() - t0)
        return gg, feats

    def detect(self, points: np.ndarray, colors: np.ndarray | None = None,
               approach: np.ndarray | None = None, approach_thresh: float | None = None,
               region_mask: np.ndarray | None = None, collision_detection: bool = True,
               max_grasps: int | None = -1, dense_grasp: bool = False
               ) -> tuple[GraspGroup, AssociationInputs]:
        """As `get_grasp`, with what the association network reads per grasp. dense_grasp:
        every seed's best grasp, no NMS (the SDK's flag; what association trains on)."""
        points = checked_cloud(points, region_mask, np.float32)
        if len(points) and points[:, 2].min() <= 0:
            raise PerceptionInputError("points must lie in front of the camera (z > 0, camera frame)")
        colors = np.zeros_like(points) if colors is None else np.asarray(colors, np.float32)
        cfg = self.cfg
        F, k = self.net.shape.point_features, COLOR_POINTS
        empty = AssociationInputs.empty(F, self.grasp_features, k)
        self.last_timing_ms, self.last_candidates = {}, 0
        if len(points) < MIN_POINTS:
            return GraspGroup(), empty
        seen = np.zeros_like(colors) if cfg.geometry_only else colors   # what the network reads
        t0 = time.perf_counter()
        with torch.no_grad():
            enc = encode(self.net, self.camera, points, seen)
            obj = torch.softmax(enc.objectness, 1)[:, 1].numpy()
            gness = enc.graspness.numpy()
            ok = (obj > cfg.objectness_thresh) & (gness > cfg.graspness_thresh)
            if region_mask is not None:
                ok &= np.asarray(region_mask, bool)
            cand = np.flatnonzero(ok)
            t1 = time.perf_counter()
            self.last_timing_ms = {"network": 1e3 * (t1 - t0), "views_grasps": 0.0, "nms": 0.0,
                                   "collision_centering": 0.0}
            if len(cand) == 0:
                return GraspGroup(), empty
            seeds = cand[farthest_points(points[cand], cfg.seeds, self.rng)]
            seed_feats = enc.feats[torch.from_numpy(seeds)]
            views = self.net.views(seed_feats).numpy()
            if approach is not None and approach_thresh is not None:
                pref = np.asarray(approach, float) / np.linalg.norm(approach)
                inside = -self.templates @ pref >= np.cos(approach_thresh)
                if not inside.any():
                    return GraspGroup(), empty
                views[:, ~inside] = -np.inf
            approaches = -self.templates[views.argmax(axis=1)]
            scores, widths, stable, _, hidden = grasp_head(self.net, enc, seeds, approaches)
            turn_s = 0.0   # the second pass counts as network time
            if cfg.half_turn_average:
                # The 2D backbone is not equivariant to the turn: the second pass is a second
                # opinion on the same grasps, and the mean of the two ranked bins better.
                tt = time.perf_counter()
                turned = encode(self.net, self.camera, points * HALF_TURN.astype(points.dtype), seen)
                s2, w2, st2, _, _ = grasp_head(self.net, turned, seeds, approaches * HALF_TURN)
                scores, widths, stable = (scores + s2) / 2, (widths + w2) / 2, (stable + st2) / 2
                turn_s = time.perf_counter() - tt
                self.last_timing_ms["network"] += 1e3 * turn_s
        stable = torch.sigmoid(stable).numpy() if cfg.stable_score else np.zeros(stable.shape)
        gg, which = decode(scores.numpy(), widths.numpy(), stable, approaches,
                           points[seeds].astype(float), self.depths, self.gripper.height_m,
                           self.gripper.max_width_m, cfg.min_score)
        seed_rows, grasp_rows = seed_feats.numpy()[which], hidden.numpy()[which]
        self.last_candidates = len(gg)
        t2 = time.perf_counter()
        self.last_timing_ms["views_grasps"] = 1e3 * (t2 - t1 - turn_s)
        order = np.argsort(-gg.scores, kind="stable") if dense_grasp else \
            gg.nms_indices(max_keep=cfg.top_k if max_grasps == -1 else max_grasps)   # best first
        gg, seed_rows, grasp_rows = gg[order], seed_rows[order], grasp_rows[order]
        t3 = time.perf_counter()
        self.last_timing_ms["nms"] = 1e3 * (t3 - t2)
        tree, cloud = cKDTree(points), points.astype(np.float64)
        ok, gg = self.postprocess.keep_mask(gg, cloud, tree, collision_detection)
        if cfg.shadow_check and collision_detection:
            ok &= ~self.postprocess.fingers_in_shadow(gg, cloud)
        gg, seed_rows, grasp_rows = gg[ok], seed_rows[ok], grasp_rows[ok]
        t4 = time.perf_counter()
        self.last_timing_ms["collision_centering"] = 1e3 * (t4 - t3)
        color = color_groups(points, colors, enc.group_idx, gg, k)
        self.last_timing_ms["association"] = 1e3 * (time.perf_counter() - t4)
        return gg, AssociationInputs(seed_rows, grasp_rows, color, pose_rows(gg))
