"""The moment of the catch (`controller.strategy`): how far the jaws open while tracking,
whether line 18 may fire on a prediction, and whether a descent goes on (base frame).

`paper` is Algorithm 1 as printed: line 18's thresholds alone, the jaws closing from full
opening once the TCP is down. `intercept` pre-shapes the jaws to the tracked grasp's width plus
a margin, fires only when a capture is likely where the target is predicted at contact
(`capture.py`), and retreats from a descent that a new frame makes unlikely. `timed_close`
times the close to the descent: the pads meet the target soon after the TCP gets down, and the
TCP re-aims at the pre-grasp on each new frame until it has to leave.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dyngrasp.config import ControllerConfig, GripperConfig
from dyngrasp.control.capture import Body, Jaws, capture_probability
from dyngrasp.control.predictors import Prediction
from dyngrasp.geometry import tool_yaw

__all__ = ["CloseSchedule", "InterceptStrategy", "PaperStrategy", "TimedCloseStrategy", "make_strategy"]


@dataclass(frozen=True)
class CloseSchedule:
    """A timed close, in seconds after line 18: when the jaws start closing, when the TCP leaves
    the pre-grasp, and when the pads meet the target."""

    close_s: float
    descend_s: float
    contact_s: float


class PaperStrategy:
    """Line 18 on its thresholds, the jaws at full opening until they close."""

    watches_descent = False   # frames during the descent may abort it
    times_close = False       # the close is scheduled at line 18 (`schedule`), not on arrival

    def __init__(self, cfg: ControllerConfig, gripper: GripperConfig):
        self.cfg, self.gripper = cfg, gripper

    def contact_delay_s(self, opening_m: float, width_m: float) -> float:
        """Line 18 -> the pads meet a target width_m wide, from jaws open to opening_m."""
        return self.cfg.descend_time_s + self.gripper.contact_travel_s(opening_m, width_m)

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


class TimedCloseStrategy(PaperStrategy):
    """The close timed to the descent, from full opening: the jaws are `timed_close_margin_m`
    wider than the tracked grasp when the TCP reaches it (`descend_time_s` after it leaves the
    pre-grasp). The close starts at line 18 and the TCP hovers at the pre-grasp until it must
    leave, or, when that margin is more than the close travels during a descent, the descent
    starts at line 18 and the close waits. Frames until the descent re-aim the TCP: the last
    one is a descent and the margin's travel from contact, not the whole close after it."""

    times_close = True

    def schedule(self, opening_m: float, width_m: float) -> CloseSchedule:
        """For jaws open to opening_m and a target width_m wide, from line 18."""
        close_s = max(self.cfg.descend_time_s - self._to_arrival_s(opening_m, width_m), 0.0)
        return CloseSchedule(close_s, self.descend_at_s(close_s, opening_m, width_m),
                             close_s + self.gripper.contact_travel_s(opening_m, width_m))

    def descend_at_s(self, close_started_s: float, close_from_m: float, width_m: float) -> float:
        """When the TCP leaves the pre-grasp for a close started at close_started_s."""
        return close_started_s + self._to_arrival_s(close_from_m, width_m) - self.cfg.descend_time_s

    def _to_arrival_s(self, opening_m: float, width_m: float) -> float:
        """The close from opening_m until the jaws are the margin wider than width_m."""
        return self.gripper.contact_travel_s(opening_m, width_m + self.cfg.timed_close_margin_m)

    def contact_delay_s(self, opening_m: float, width_m: float) -> float:
        return self.schedule(opening_m, width_m).contact_s


def make_strategy(cfg: ControllerConfig, gripper: GripperConfig) -> PaperStrategy:
    return {"paper": PaperStrategy, "intercept": InterceptStrategy,
            "timed_close": TimedCloseStrategy}[cfg.strategy](cfg, gripper)
