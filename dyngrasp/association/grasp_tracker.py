"""`GraspTracker`: the AnyGrasp SDK's tracker call on our modules.

    tracker = GraspTracker()
    target_gg, curr_gg, ids, corres = tracker.update(points, colors)        # first frame
    ids = [0]                                                               # pick from curr_gg
    target_gg, curr_gg, ids, corres = tracker.update(points, colors, ids)   # every next frame

Camera frame in and out, as `GraspDetector.get_grasp`. `ids` index the grasps of the frame
before (`curr_gg` of the last call); the answer's ids index this frame's `curr_gg`.
"""

from __future__ import annotations

import numpy as np

from dyngrasp.config import PerceptionConfig
from dyngrasp.exceptions import DyngraspError
from dyngrasp.grasp import GraspGroup
from dyngrasp.perception.detector import GraspDetector


class GraspTracker:
    """Dense grasps each frame, and for each tracked grasp of the frame before the one of
    this frame with the highest cosine correspondence (the paper's temporal association)."""

    def __init__(self, cfg: PerceptionConfig | None = None, seed: int = 0,
                 max_jump_m: float | None = None, min_similarity: float = 0.5):
        """max_jump_m: only grasps this near the tracked one compete (None: any);
        min_similarity: a best correspondence below it is a lost target (id -1)."""
        self.cfg = cfg or PerceptionConfig()
        if not self.cfg.learned.association_weights:
            raise DyngraspError("GraspTracker needs perception.learned.association_weights")
        self.detector = GraspDetector(self.cfg, "learned", seed)
        self.max_jump_m, self.min_similarity = max_jump_m, min_similarity
        self._gg, self._feats = GraspGroup(), np.zeros((0, 0))

    def update(self, points: np.ndarray, colors: np.ndarray | None = None, target_ids=None,
               lims=None, region_mask: np.ndarray | None = None,
               approach: np.ndarray | None = None, approach_thresh: float | None = None
               ) -> tuple[GraspGroup, GraspGroup, np.ndarray, np.ndarray]:
        """(target_gg, curr_gg, target_ids, corres): the tracked grasps in this frame, all of
        this frame's grasps, the tracked ones' indices into curr_gg (-1: lost) and their
        correspondence scores. With no target_ids: target_gg empty, curr_gg to choose from.
        lims, region_mask, approach, approach_thresh: as `GraspDetector.get_grasp`."""
        cloud, region = self.detector.prepare(points, colors, lims, region_mask)
        gg, feats = self.detector.detector.get_grasp(cloud.points, cloud.colors, approach,
                                                     approach_thresh, region)
        ids = np.asarray([] if target_ids is None else target_ids, dtype=int).reshape(-1)
        if len(ids) and (ids.min() < 0 or ids.max() >= len(self._gg)):
            raise DyngraspError(f"target_ids {ids.tolist()} outside the last frame's "
                                f"{len(self._gg)} grasps")
        out_ids, corres = np.full(len(ids), -1), np.zeros(len(ids))
        if len(ids) and len(gg):
            s = self._feats[ids] @ feats.T
            if self.max_jump_m is not None:
                far = np.linalg.norm(self._gg.translations[ids][:, None] - gg.translations[None],
                                     axis=2) > self.max_jump_m
                s = np.where(far, -np.inf, s)
            best = s.argmax(axis=1)
            corres = s[np.arange(len(ids)), best]
            out_ids = np.where(corres >= self.min_similarity, best, -1)
        self._gg, self._feats = gg, feats
        found = out_ids[out_ids >= 0]
        return gg[found], gg, out_ids, corres
