"""What Algorithm 1 tells its callers: its state, its events, and each step's output (base
frame)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from dyngrasp.control.predictors import Prediction

__all__ = ["ControllerOutput", "Event", "MotionGoal", "State"]


class State(Enum):
    READY = "ready"
    TRACKING = "tracking"
    GRASPING = "grasping"
    LIFTING = "lifting"
    TRANSPORT = "transport"


@dataclass(frozen=True)
class Event:
    """Something the controller did, for logs, status and the evaluation harness."""

    kind: str  # track_started, lost, attempt_started, descent_aborted, gripper_closed, missed,
    # released, aborted
    time_s: float
    data: dict = field(default_factory=dict)


@dataclass(frozen=True)
class MotionGoal:
    """What the servo should follow now: TCP pose and twist (base frame)."""

    base_T_tcp: np.ndarray
    twist: np.ndarray


@dataclass(frozen=True)
class ControllerOutput:
    """What one `step` decided (base frame): the goal to servo to, the gripper command on the
    tick it changes ("close", "open", else None), the state, the tracked grasp and where the
    predictor has it (None when not tracking), and the opening the jaws are commanded to (m)."""

    goal: MotionGoal
    gripper_action: str | None
    state: State
    target: np.ndarray | None
    prediction: Prediction | None
    gripper_width_m: float
