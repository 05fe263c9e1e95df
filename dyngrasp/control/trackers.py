"""Trackers: the association step of Algorithm 1 (line 14): which of this frame's grasps is the
one we were tracking."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from dyngrasp.grasp import GraspGroup


class Tracker(Protocol):
    name: str

    def reset(self) -> None: ...

    def select(self, grasps_base: GraspGroup, features: np.ndarray,
               previous_base_T_grasp: np.ndarray) -> int | None:
        """Index of the grasp that continues the track, or None when it is lost."""


class NearestTracker:
    """The paper's heuristic baseline (Morrison et al. 2018): the grasp nearest to the previous
    target, if it is within max_jump_m."""

    name = "nearest"

    def __init__(self, max_jump_m: float = 0.06):
        self.max_jump_m = max_jump_m

    def reset(self) -> None:
        pass

    def select(self, grasps_base: GraspGroup, features: np.ndarray,
               previous_base_T_grasp: np.ndarray) -> int | None:
        if len(grasps_base) == 0:
            return None
        d = np.linalg.norm(grasps_base.translations - previous_base_T_grasp[:3, 3], axis=1)
        best = int(np.argmin(d))
        return best if d[best] <= self.max_jump_m else None


def make_tracker(name: str, max_jump_m: float) -> Tracker:
    if name == "nearest":
        return NearestTracker(max_jump_m)
    if name == "association":
        raise NotImplementedError(
            "the learned association tracker arrives with the temporal association module; "
            "use --tracker nearest for now")
    raise ValueError(f"unknown tracker {name!r} (choose nearest or association)")
