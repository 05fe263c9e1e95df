"""Servo safety rules shaped like MoveIt Servo: status codes, singularity scaling, workspace box."""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from dyngrasp.config import ServoConfig, WorkspaceConfig


class ServoStatus(IntEnum):
    """Reported on every servo tick (MoveIt Servo's codes plus ours from 10 on)."""

    NO_WARNING = 0
    DECELERATE_FOR_APPROACHING_SINGULARITY = 1
    HALT_FOR_SINGULARITY = 2
    DECELERATE_FOR_LEAVING_SINGULARITY = 3
    JOINT_BOUND = 6
    NO_TARGET = 10
    STALE_TARGET = 11
    INVALID_TARGET = 12
    WORKSPACE_CLAMP = 13
    RUCKIG_RECOVERY = 14
    DEADBAND_HOLD = 15


def singularity_scale(cond: float, cond_prev: float, cfg: ServoConfig) -> tuple[float, ServoStatus]:
    """Velocity scale in [0, 1] from the Jacobian condition number.

    Linear from 1 at `singularity_slowdown_cond` to 0 at `singularity_halt_cond`; both thresholds
    are relaxed by `leaving_singularity_factor` while the condition number is falling.
    """
    leaving = cond < cond_prev
    factor = cfg.leaving_singularity_factor if leaving else 1.0
    lo, hi = cfg.singularity_slowdown_cond * factor, cfg.singularity_halt_cond * factor
    if not math.isfinite(cond) or cond >= hi:
        return 0.0, ServoStatus.HALT_FOR_SINGULARITY
    if cond <= lo:
        return 1.0, ServoStatus.NO_WARNING
    status = (ServoStatus.DECELERATE_FOR_LEAVING_SINGULARITY if leaving
              else ServoStatus.DECELERATE_FOR_APPROACHING_SINGULARITY)
    return (hi - cond) / (hi - lo), status


class WorkspaceBox:
    """Axis-aligned box in the base frame (m) that TCP targets are clamped into."""

    def __init__(self, cfg: WorkspaceConfig):
        self.lo = np.asarray(cfg.min_xyz, dtype=float)
        self.hi = np.asarray(cfg.max_xyz, dtype=float)

    def contains(self, p_base: np.ndarray) -> bool:
        return bool(self.inside(p_base))

    def inside(self, points_base: np.ndarray) -> np.ndarray:
        """True per point ((..., 3), base frame) inside the box."""
        return ((points_base >= self.lo) & (points_base <= self.hi)).all(axis=-1)
