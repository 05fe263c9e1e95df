"""The target Algorithm 1 follows (base frame): lines 1-2 (a fresh track), 12-14 (start on a
grasp, then associate), 16 (buffer the measurement for the predictor) and the prediction line
18 aims at, turned into the TCP pose that grasps it.

The state machine (`algorithm1.py`) decides when; this module keeps what is tracked.
"""

from __future__ import annotations

from collections import deque
from typing import Any, Callable

import numpy as np

from dyngrasp.config import ControllerConfig
from dyngrasp.control.grasp_poses import level_grasp, wrist_yaw_goal
from dyngrasp.control.predictors import Prediction, Predictor, unwrap_half_turn
from dyngrasp.control.target_estimate import TargetEstimator
from dyngrasp.control.trackers import Tracker
from dyngrasp.geometry import rot_z, tool_yaw
from robots.gripper import base_T_tcp_from_grasp

# An observer is called with what the controller measured or picked: ("measured", {stamp_s,
# position, yaw, speed, track}) per predictor update, ("associated", {grasps, features,
# expected, picked}) per tracker pick. For scripts and logs; it must not change anything.
Observer = Callable[[str, dict[str, Any]], None]


class TargetTrack:
    """One grasp followed frame to frame, its object measured, the predictor fed."""

    def __init__(self, cfg: ControllerConfig, tracker: Tracker, predictor: Predictor,
                 observers: list[Observer]):
        self.cfg, self.tracker, self.predictor = cfg, tracker, predictor
        self.estimator = TargetEstimator(cfg)
        self.observers = observers
        self.number = 0   # resets so far: which track an observer's row belongs to
        self._clear()

    def reset(self) -> None:
        """Lines 1-2: empty buffer, no previous grasp."""
        self.tracker.reset()
        self.predictor.reset()
        self.estimator.reset()
        self.number += 1
        self._clear()

    def _clear(self) -> None:
        self.target: np.ndarray | None = None     # last selected grasp, base frame
        self.depth = 0.02
        self.width = 0.0                          # its opening (m)
        self.prediction: Prediction | None = None
        self.started_s: float | None = None
        self.last_seen_s = 0.0
        self.coasting = False
        self._yaw_ref = 0.0
        self._grasp_offset = np.zeros(3)   # tracked grasp minus its object's measured centre
        self._updates = 0                  # measurements of this track
        self._innovations: deque[float] = deque(maxlen=3)   # their horizontal prediction errors

    def start(self, feature: np.ndarray, stamp_s: float, wrist_yaw: float) -> None:
        """Line 12: a track begins on the grasp with this feature row. The gripper is
        symmetric under a half turn: the track starts on the yaw nearer the wrist's, the
        predictor keeps it continuous from there."""
        self.tracker.start(feature)
        self._yaw_ref = wrist_yaw
        self.started_s = stamp_s

    def associate(self, grasps, features, stamp_s: float) -> tuple[int | None, Prediction]:
        """Line 14: the tracker's pick among this frame's grasps, and where the predictor had
        the track at the frame's stamp. The tracker is shown the tracked grasp there (its
        object's predicted centre plus the grasp's place on it): after a gap the last
        sighting is stale."""
        expected = self.predictor.predict(stamp_s)
        base_T_expected = self.target.copy()
        base_T_expected[:3, 3] = expected.position + self._grasp_offset
        idx = self.tracker.select(grasps, features, base_T_expected)
        self._observe("associated", grasps=grasps, features=features, expected=base_T_expected, picked=idx)
        return idx, expected

    def add(self, grasps, idx: int, stamp_s: float, objects: np.ndarray | None,
            expected: Prediction | None) -> None:
        """Line 16: buffer the selected grasp (the predictor owns the buffer), measured at its
        object's centre (`object_centre`); `expected` (None on a track's first frame) is where
        the predictor had it, for the innovation line 18 checks."""
        first = self.target is None
        self.target = grasps.poses()[idx]
        self.depth = float(grasps.depths[idx])
        self.width = float(grasps.widths[idx])
        self.last_seen_s = stamp_s
        self.coasting = False
        yaw = tool_yaw(base_T_tcp_from_grasp(self.target, self.depth)[:3, :3])
        if first:
            yaw = unwrap_half_turn(yaw, self._yaw_ref)
        position, speed = self.target[:3, 3], None
        if self.cfg.object_centre:   # the target stays the grasp picked; its object is measured
            m = self.estimator.measure(grasps, idx, objects, stamp_s)
            position, speed = m.centre, m.speed
            self._grasp_offset = self.target[:3, 3] - position   # the grasp rides on its object
            yaw = unwrap_half_turn(m.yaw, yaw)
        if expected is not None:
            self._innovations.append(float(np.hypot(*(expected.position[:2] - position[:2]))))
        self._updates += 1
        self._observe("measured", stamp_s=stamp_s, position=position, yaw=yaw, speed=speed,
                      track=self.number)
        self.predictor.update(stamp_s, position, yaw, speed)

    def settled(self) -> bool:
        """Enough measurements, and the last ones where the predictor expected them: only then
        is a prediction a horizon ahead worth descending on (`trigger_min_updates`,
        `trigger_max_innovation_m`)."""
        cfg = self.cfg
        if self._updates < cfg.trigger_min_updates:
            return False
        limit = cfg.trigger_max_innovation_m
        return limit is None or not self._innovations or \
            sum(self._innovations) / len(self._innovations) <= limit

    def predicted_tcp(self, at_s: float, base_T_tcp_now: np.ndarray, neutral_yaw: float) -> np.ndarray:
        """The TCP pose that grasps the target where the predictor has it at at_s."""
        self.prediction = pred = self.predictor.predict(at_s)
        grasp = level_grasp(self.target) if self.cfg.grasp_top_down else self.target.copy()
        grasp[:3, 3] = pred.position
        tcp = base_T_tcp_from_grasp(grasp, self.depth)
        # Keep the grasp's tilt (none when levelled), turn it to the predicted yaw, on the half
        # turn the wrist can reach (a restarted filter may hold either one).
        tcp_yaw = tool_yaw(tcp[:3, :3])
        yaw = wrist_yaw_goal(pred.yaw, tool_yaw(base_T_tcp_now[:3, :3]), neutral_yaw,
                             np.radians(self.cfg.wrist_yaw_limit_deg))
        tcp[:3, :3] = rot_z(yaw - tcp_yaw) @ tcp[:3, :3]
        return tcp

    def belief(self, now_s: float, contact_s: float) -> dict[str, Any]:
        """What the track holds now and the last prediction (for contact_s), as plain data: the
        harness scores it against the truth."""
        now, at_contact = self.predictor.predict(now_s), self.prediction
        return {"track_started_s": self.started_s, "target_xyz": self.target[:3, 3].tolist(),
                "estimate": {"xy": now.position[:2].tolist(), "yaw": now.yaw,
                             "velocity_xy": now.velocity[:2].tolist(), "seen_s": self.last_seen_s},
                "contact": {"xy": at_contact.position[:2].tolist(), "yaw": at_contact.yaw,
                            "at_s": contact_s}}

    def twist(self) -> np.ndarray:
        """The last prediction's TCP twist (base frame): what the servo feeds forward."""
        p = self.prediction
        return np.array([*p.velocity, 0.0, 0.0, p.yaw_rate])

    def _observe(self, kind: str, **data) -> None:
        for observer in self.observers:
            observer(kind, data)
