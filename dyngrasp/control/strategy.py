"""The moment of the catch (`controller.strategy`): how far the jaws open while tracking,
whether line 18 may fire on a prediction, and whether a descent goes on (base frame).

`paper` is Algorithm 1 as printed: line 18's thresholds alone, the jaws closing from full
opening. `intercept` pre-shapes the jaws to the tracked grasp's width plus a margin, fires only
when a capture is likely where the target is predicted at contact (`capture.py`), and retreats
from a descent that a new frame makes unlikely.
"""

from __future__ import annotations

import numpy as np

from dyngrasp.config import ControllerConfig, GripperConfig
from dyngrasp.control.capture import Body, Jaws, capture_probability
from dyngrasp.control.predictors import Prediction
from dyngrasp.geometry import tool_yaw

__all__ = ["InterceptStrategy", "PaperStrategy", "make_strategy"]


class PaperStrategy:
    """Line 18 on its thresholds, the jaws at full opening until they close."""

    watches_descent = False   # frames during the descent may abort it

    def __init__(self, cfg: ControllerConfig, gripper: GripperConfig):
        self.cfg, self.gripper = cfg, gripper

    def opening_m(self, grasp_width_m: float | None) -> float:
        """The opening while tracking a grasp this wide (None: none tracked)."""
        return self.gripper.max_width_m

    def capture_p(self, base_T_tcp: np.ndarray, pred: Prediction, grasp_width_m: float,
                  length_m: float | None) -> float | None:
        """The chance that jaws at base_T_tcp capture the target at `pred`; None: not asked."""
        return None

    def fires(self, capture_p: float | None) -> bool:
        return True

    def aborts(self, capture_p: float | None) -> bool:
        return False


class InterceptStrategy(PaperStrategy):
    """Pre-shaped jaws, a capture-aware line 18 and a descent that may retreat."""

    watches_descent = True

    def opening_m(self, grasp_width_m: float | None) -> float:
        full = self.gripper.max_width_m
        if grasp_width_m is None:
            return full
        return min(grasp_width_m + self.cfg.preshape_margin_m, full)

    def capture_p(self, base_T_tcp: np.ndarray, pred: Prediction, grasp_width_m: float,
                  length_m: float | None) -> float:
        """With the measured spread of such predictions (`capture_sigma_*`), not the filter's
        covariance: its process noise is set for a quick response, not a true spread."""
        cfg = self.cfg
        u = np.array([np.cos(pred.yaw), np.sin(pred.yaw)])
        body_R_base = np.column_stack([u, [-u[1], u[0]]])
        cov = np.zeros((3, 3))
        cov[:2, :2] = body_R_base @ np.diag([cfg.capture_sigma_along_m ** 2,
                                             cfg.capture_sigma_across_m ** 2]) @ body_R_base.T
        cov[2, 2] = np.radians(cfg.capture_sigma_yaw_deg) ** 2
        jaws = Jaws(base_T_tcp[:2, 3], tool_yaw(base_T_tcp[:3, :3]) + np.pi / 2,
                    self.opening_m(grasp_width_m), self.gripper.pad_length_m)
        body = Body(pred.position[:2], pred.yaw, cov, length_m or cfg.body_length_m, grasp_width_m)
        return capture_probability(jaws, body, cfg.capture_middle_fraction)

    def fires(self, capture_p: float | None) -> bool:
        return capture_p is not None and capture_p >= self.cfg.capture_fire_p

    def aborts(self, capture_p: float | None) -> bool:
        return capture_p is not None and capture_p < self.cfg.capture_abort_p


def make_strategy(cfg: ControllerConfig, gripper: GripperConfig) -> PaperStrategy:
    return {"paper": PaperStrategy, "intercept": InterceptStrategy}[cfg.strategy](cfg, gripper)
