"""Trackers: the association step of Algorithm 1 (line 14): which of this frame's grasps is the
one we were tracking. Grasps arrive in the base frame with one feature row each."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from dyngrasp.config import AssociationTrackerConfig
from dyngrasp.exceptions import DyngraspError
from dyngrasp.geometry import grasp_angles
from dyngrasp.grasp import GraspGroup
from dyngrasp.perception.base import POSE_DIM



class Tracker(Protocol):
    name: str

    def reset(self) -> None: ...

    def start(self, feature: np.ndarray) -> None:
        """A track begins on the grasp with this feature row (line 12)."""

    def select(self, grasps_base: GraspGroup, features: np.ndarray,
               previous_base_T_grasp: np.ndarray) -> int | None:
        """Index of the grasp that continues the track, or None when it is lost."""


class NearestTracker:
    """The paper's heuristic baseline (Morrison et al. 2018): the grasp nearest to the previous
    target, if it is within max_jump_m. Near in pose: each half turn of difference in
    orientation counts as rotation_weight_m of distance, so the pick keeps its orientation
    among the many grasps around one point (0: position alone)."""

    name = "nearest"

    def __init__(self, max_jump_m: float = 0.06, rotation_weight_m: float = 0.1):
        self.max_jump_m, self.rotation_weight_m = max_jump_m, rotation_weight_m

    def reset(self) -> None:
        pass

    def start(self, feature: np.ndarray) -> None:
        pass

    def select(self, grasps_base: GraspGroup, features: np.ndarray,
               previous_base_T_grasp: np.ndarray) -> int | None:
        if len(grasps_base) == 0:
            return None
        d = np.linalg.norm(grasps_base.translations - previous_base_T_grasp[:3, 3], axis=1)
        cost = d
        if self.rotation_weight_m > 0:
            dR = grasp_angles(grasps_base.rotation_matrices, previous_base_T_grasp[None, :3, :3])[:, 0]
            cost = d + self.rotation_weight_m * dR / np.pi
        best = int(np.argmin(np.where(d <= self.max_jump_m, cost, np.inf)))
        return best if d[best] <= self.max_jump_m else None


class AssociationTracker:
    """The paper's temporal association: the grasp whose feature vector has the highest cosine
    correspondence with the target's in the last frame (the temporal buffer), which then
    replaces it. With `gate`, only grasps within gate_m of where the target is expected
    compete. Features: the association module's unit vectors, then the pose."""

    def __init__(self, cfg: AssociationTrackerConfig = AssociationTrackerConfig()):
        self.cfg = cfg
        self.name = "association+gating" if cfg.gate else "association"
        self.feature: np.ndarray | None = None
        self.last_similarity = float("nan")
        self.last_correspondence = np.zeros(0)   # every grasp's, on the last select

    def reset(self) -> None:
        self.feature = None

    def start(self, feature: np.ndarray) -> None:
        self.feature = _unit(_embedding(feature[None])[0])

    def correspondence(self, features: np.ndarray) -> np.ndarray:
        """(N,) cosine correspondence of each row with the buffered target feature."""
        return self._unit_rows(features) @ self.feature

    def _unit_rows(self, features: np.ndarray) -> np.ndarray:
        if self.feature is None:
            raise DyngraspError("AssociationTracker.select before start: no target feature")
        f = _embedding(features)
        if f.shape[1] != len(self.feature):
            raise DyngraspError(f"feature rows of {f.shape[1] + POSE_DIM} columns, the target's "
                                f"had {len(self.feature) + POSE_DIM}: perception changed mid-track")
        return f / np.maximum(np.linalg.norm(f, axis=1, keepdims=True), 1e-12)

    def select(self, grasps_base: GraspGroup, features: np.ndarray,
               previous_base_T_grasp: np.ndarray) -> int | None:
        if len(grasps_base) == 0:
            return None
        unit = self._unit_rows(features)
        s = score = self.last_correspondence = unit @ self.feature
        if self.cfg.gate:
            d = np.linalg.norm(grasps_base.translations - previous_base_T_grasp[:3, 3], axis=1)
            score = np.where(d > self.cfg.gate_m, -np.inf, s)
        best = int(np.argmax(score))
        # The floor on the pick's own similarity: choosing among the grasps above it instead
        # keeps a track alive on a look-alike, and switched more (64 tracking sequences).
        self.last_similarity = float(s[best]) if np.isfinite(score[best]) else -np.inf
        if not self.last_similarity >= self.cfg.min_similarity:
            return None
        self.feature = unit[best]
        return best



def _embedding(features: np.ndarray) -> np.ndarray:
    f = np.asarray(features, dtype=float)
    if f.ndim != 2 or f.shape[1] <= POSE_DIM:
        raise DyngraspError(f"association needs feature rows of C + {POSE_DIM} columns, got "
                            f"{f.shape}: use perception learned with its association weights")
    return f[:, :-POSE_DIM]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def make_tracker(name: str, max_jump_m: float,
                 association: AssociationTrackerConfig = AssociationTrackerConfig(),
                 rotation_weight_m: float = 0.1) -> Tracker:
    if name == "nearest":
        return NearestTracker(max_jump_m, rotation_weight_m)
    if name == "association":
        return AssociationTracker(association)
    raise ValueError(f"unknown tracker {name!r} (choose nearest or association)")
