"""The paper's Algorithm 1 as an explicit state machine: READY -> TRACKING -> GRASPING ->
LIFTING -> TRANSPORT -> READY. It sees perception results and robot state only.

Each perception result runs lines 6-25 (select or associate, buffer, predict, trigger or
pre-grasp target); `step` runs at the servo rate and returns a `ControllerOutput`. What is
tracked and predicted lives in `target_track.py`, the poses and line 18's test in
`grasp_poses.py`, the moment of the catch (`timed_close`, `paper` or `intercept`) in
`strategy.py`, the jaws' timing in `jaws.py`; `dyngrasp/cell.py` wires it to the servo.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from dyngrasp.config import ControllerConfig, GripperConfig
from dyngrasp.control.grasp_poses import (approach_pose, drop_pose, pregrasp_pose, trigger_reached,
                                          usable_grasps)
from dyngrasp.control.jaws import JawsCommand
from dyngrasp.control.outputs import ControllerOutput, Event, MotionGoal, State
from dyngrasp.control.predictors import Prediction, Predictor
from dyngrasp.control.safety import WorkspaceBox
from dyngrasp.control.strategy import make_strategy
from dyngrasp.control.target_track import Observer, TargetTrack
from dyngrasp.control.trackers import Tracker
from dyngrasp.geometry import tool_yaw
from dyngrasp.perception.base import PerceptionResult

__all__ = ["ControllerOutput", "DynamicGraspController", "Event", "MotionGoal", "Observer", "State"]


class DynamicGraspController:
    """Algorithm 1. Call `on_perception` per perception result and `step` per servo tick."""

    def __init__(self, cfg: ControllerConfig, gripper: GripperConfig, tracker: Tracker,
                 predictor: Predictor, target_region: WorkspaceBox, base_T_ready: np.ndarray,
                 base_T_drop: np.ndarray, surface_z: float,
                 on_event: Callable[[Event], None] | None = None):
        self.cfg, self.gripper_cfg = cfg, gripper
        self.tracker, self.predictor = tracker, predictor
        self.observers: list[Observer] = []   # see `target_track.Observer`
        self.track = TargetTrack(cfg, tracker, predictor, self.observers)
        self.region, self.surface_z = target_region, surface_z
        self.base_T_ready, self.base_T_drop = base_T_ready, base_T_drop
        self.on_event = on_event or (lambda e: None)
        self.state = State.READY
        self.configure(cfg)
        self.goal = MotionGoal(base_T_ready.copy(), np.zeros(6))
        self.gripper_action: str | None = "open"
        self.jaws = JawsCommand(gripper)
        self.capture_p: float | None = None    # the last capture chance the strategy worked out
        self._reset_track()
        self._neutral_yaw = tool_yaw(base_T_ready[:3, :3])
        self._tcp_now = base_T_ready.copy()   # the latest TCP pose the controller was given
        self._state_since = 0.0
        # When the TCP got back to the ready pose after an attempt (None: not yet).
        self._ready_since_s: float | None = -np.inf

    # --- bookkeeping --------------------------------------------------------------------------

    @property
    def target(self) -> np.ndarray | None:
        """The grasp tracked (base frame), None when not tracking."""
        return self.track.target

    @property
    def prediction(self) -> Prediction | None:
        return self.track.prediction

    def _reset_track(self) -> None:
        self.track.reset()
        self._last_check_s = -np.inf
        self.base_T_tcp_pred: np.ndarray | None = None   # where line 18 last aimed
        # A timed close: when the jaws close and the TCP leaves the pre-grasp (controller clock).
        self._fired_s, self._close_at_s, self._descend_at_s = 0.0, np.inf, np.inf
        self._descending = False

    def _enter(self, state: State, now_s: float) -> None:
        self.state = state
        self._state_since = now_s
        if state is not State.GRASPING:
            self.strategy = self._next_strategy

    def _emit(self, kind: str, now_s: float, **data) -> None:
        self.on_event(Event(kind, now_s, data))

    def _go_ready(self, now_s: float, reason: str) -> None:
        if self.state is State.TRACKING:
            self._emit("lost", now_s, reason=reason)
        else:   # after an attempt: look again from the ready pose
            self._ready_since_s = None
        self._reset_track()
        self._enter(State.READY, now_s)
        self.goal = MotionGoal(self.base_T_ready.copy(), np.zeros(6))

    def abort(self, now_s: float, reason: str) -> None:
        """Give up whatever is under way and servo back to ready (the gripper is left as it is).

        For the service: perception gone stale, robot restarted, `home` or `deactivate`."""
        if self.state in (State.GRASPING, State.LIFTING, State.TRANSPORT):
            self._emit("aborted", now_s, reason=reason, state=self.state.value)
        self.jaws.stop()
        self._go_ready(now_s, reason)

    def configure(self, cfg: ControllerConfig) -> None:
        """Swap in validated parameters (the tracker and predictor keep theirs). A grasp under
        way finishes on the strategy it started with."""
        self.cfg = cfg
        self.track.cfg = self.track.estimator.cfg = cfg
        self._next_strategy = make_strategy(cfg, self.gripper_cfg)
        if self.state is not State.GRASPING:
            self.strategy = self._next_strategy

    @property
    def horizon_s(self) -> float:
        """Line 18 looks where the target will be when the pads meet it: when the jaws start
        closing (the strategy's), then their travel from the opening commanded to the tracked
        grasp's width."""
        return self.strategy.contact_delay_s(self._tracking_opening(), self.track.width)

    def _tracking_opening(self) -> float:
        return self.strategy.opening_m(None if self.target is None else self.track.width)

    # --- perception (lines 6-25) ------------------------------------------------------------

    def on_perception(self, result: PerceptionResult, now_s: float,
                      base_T_tcp_now: np.ndarray) -> None:
        if self.state not in (State.READY, State.TRACKING, State.GRASPING):
            return
        grasps, features, objects = usable_grasps(result, self.region, self.cfg.max_approach_tilt_deg)
        stamp_s = result.stamp_ns * 1e-9
        self._tcp_now = base_T_tcp_now.copy()
        if self.state is State.GRASPING:
            if self.strategy.times_close and not self._descending:
                # Hovering: measure on and re-aim the pre-grasp at where the pads will meet it.
                idx, expected = self.track.associate(grasps, features, stamp_s)
                if idx is not None:
                    self.track.add(grasps, idx, stamp_s, objects, expected)
                    self._time_close()          # for the width now measured
                    self._set_hover_goal(now_s)
                return
            if self.strategy.watches_descent and not self.jaws.closing:
                self._check_descent(grasps, features, objects, stamp_s, now_s)
                return
            if not self.cfg.refine_while_grasping:
                return
            # Keep refining the grasp target while the fingers close, if the track holds.
            idx, expected = self.track.associate(grasps, features, stamp_s)
            if idx is not None:
                self.track.add(grasps, idx, stamp_s, objects, expected)
                self._set_grasp_goal(now_s)
            return
        new_track = self.target is None
        expected = None   # where the predictor has the track at the frame's stamp
        if new_track:
            if len(grasps) == 0 or not self._observing(stamp_s):
                return
            idx = int(np.argmax(grasps.scores))          # line 12: best grasp, first frame
            self.track.start(features[idx], stamp_s, tool_yaw(base_T_tcp_now[:3, :3]))
            self._enter(State.TRACKING, now_s)
        else:
            idx, expected = self.track.associate(grasps, features, stamp_s)   # line 14
            if idx is None:                              # lines 7-9, after a grace period
                if stamp_s - self.track.last_seen_s > self.cfg.lost_after_s:
                    self._go_ready(now_s, "no grasps" if len(grasps) == 0 else "association lost")
                else:
                    self._coast(now_s)
                return
        self.track.add(grasps, idx, stamp_s, objects, expected)          # line 16
        if new_track:
            self._emit("track_started", now_s, stamp_s=stamp_s, target_xyz=self.target[:3, 3].tolist())
        if not self._try_trigger(now_s, base_T_tcp_now):
            self._set_pregrasp_goal(self.base_T_tcp_pred)                 # line 24

    def _observing(self, stamp_s: float) -> bool:
        """Whether a frame captured at stamp_s may start a track: taken from the ready pose."""
        return self.cfg.track_from_ready_m is None or \
            (self._ready_since_s is not None and stamp_s >= self._ready_since_s)

    def _try_trigger(self, now_s: float, base_T_tcp_now: np.ndarray) -> bool:
        """Line 18 on the prediction for now + horizon: start the grasp when the TCP is there.
        Also checked between frames (`step`): the TCP reaches the pre-grasp after a frame."""
        self._last_check_s = now_s
        self.base_T_tcp_pred = self._predicted_tcp(now_s + self.horizon_s)
        if not self.track.settled() or \
                not trigger_reached(self.base_T_tcp_pred, base_T_tcp_now, self.cfg):
            return False
        self.capture_p = self._capture_p(self.base_T_tcp_pred, self.prediction)
        if not self.strategy.fires(self.capture_p):
            return False
        self._enter(State.GRASPING, now_s)
        if self.strategy.times_close:
            self._fired_s, self._descending = now_s, False
            self._time_close()
            self._set_hover_goal(now_s)
            grasp = self._grasp_goal(now_s)   # hovering first: where it will descend to
        else:
            self._set_grasp_goal(now_s)
            grasp = self.goal
        # What the controller believes, for the harness to score against the truth.
        grasp_xyz = grasp.base_T_tcp[:3, 3]
        self._emit("attempt_started", now_s, tcp_goal_xyz=grasp_xyz.tolist(), capture_p=self.capture_p,
                   **self.track.belief(now_s, now_s + self._contact_delay_s(now_s)))
        return True

    def _capture_p(self, base_T_tcp: np.ndarray, pred: Prediction) -> float | None:
        return self.strategy.capture_p(base_T_tcp, pred, self.track.width, self.track.estimator.length_m)

    def _check_descent(self, grasps, features, objects, stamp_s: float, now_s: float) -> None:
        """Descending, for a strategy that watches it: measure on, and retreat to the
        pre-grasp without closing when the committed jaws would no longer capture the target."""
        idx, expected = self.track.associate(grasps, features, stamp_s)
        if idx is None:
            return
        self.track.add(grasps, idx, stamp_s, objects, expected)
        pred = self.predictor.predict(now_s + self._contact_delay_s(now_s))
        self.capture_p = self._capture_p(self.goal.base_T_tcp, pred)
        if not self.strategy.aborts(self.capture_p):
            return
        self._emit("descent_aborted", now_s, capture_p=self.capture_p)
        self._enter(State.TRACKING, now_s)
        self._set_pregrasp_goal(self._predicted_tcp(now_s + self.horizon_s))

    def _contact_delay_s(self, now_s: float) -> float:
        """From now until the pads meet the target, in a grasp: the rest of the descent, then
        the jaws' travel (or what is left of it once closing)."""
        jaws, width = self.jaws, self.track.width
        if jaws.closing:
            return max(jaws.contact_s(width) - now_s, 0.0)
        travel_s = self.gripper_cfg.contact_travel_s(jaws.opening_m, width)
        if self.strategy.times_close:
            return max(self._close_at_s - now_s, 0.0) + travel_s
        # As if the jaws closed from the grasp's entry, half the descent on (the paper's lead).
        since = now_s - self._state_since if self.state is State.GRASPING else 0.0
        return max(travel_s - since, 0.0) + 0.5 * self.cfg.descend_time_s

    def _coast(self, now_s: float) -> None:
        """Target briefly unseen: keep following its prediction, never trigger on it."""
        self.track.coasting = True
        self._set_pregrasp_goal(self._predicted_tcp(now_s + self.horizon_s))

    def _time_close(self) -> None:
        """A timed close: when the jaws close (unless closing) and the TCP leaves the pre-grasp,
        for the tracked width, from line 18 or from the close under way."""
        jaws, width = self.jaws, self.track.width
        if jaws.closing:
            self._descend_at_s = self.strategy.descend_at_s(jaws.close_started_s, jaws.close_from_m,
                                                            width)
            return
        plan = self.strategy.schedule(jaws.opening_m, width)
        self._close_at_s = self._fired_s + plan.close_s
        self._descend_at_s = self._fired_s + plan.descend_s

    def _set_hover_goal(self, now_s: float) -> None:
        """A timed close before its descent: the pre-grasp, held still (no cone, no twist: the
        contact's moment is fixed), over where the pads meet the target."""
        self._last_check_s = now_s
        tcp = self._predicted_tcp(now_s + self._contact_delay_s(now_s))
        self.goal = MotionGoal(pregrasp_pose(tcp, self.cfg.pregrasp_distance_m), np.zeros(6))

    def _set_pregrasp_goal(self, base_T_tcp_pred: np.ndarray) -> None:
        self.goal = MotionGoal(approach_pose(base_T_tcp_pred, self._tcp_now, self.cfg), self.track.twist())

    def _predicted_tcp(self, at_s: float) -> np.ndarray:
        return self.track.predicted_tcp(at_s, self._tcp_now, self._neutral_yaw)

    def _set_grasp_goal(self, now_s: float) -> None:
        self._last_check_s = now_s
        self.goal = self._grasp_goal(now_s)

    def _grasp_goal(self, now_s: float) -> MotionGoal:
        """Where the pads will meet the target. A timed close holds it still like the hover
        (no twist): the target swims into the jaws at the moment fixed for it, and a twist fed
        forward to a still goal would rest the TCP twist / gain ahead of it."""
        tcp = self._predicted_tcp(now_s + self._contact_delay_s(now_s))
        tcp[:3, 3] += self.cfg.grasp_extra_depth_m * tcp[:3, 2]   # TCP z is the approach
        return MotionGoal(tcp, np.zeros(6) if self.strategy.times_close else self.track.twist())

    # --- servo-rate step ---------------------------------------------------------------------

    def step(self, now_s: float, base_T_tcp_now: np.ndarray, gripper_width_m: float) -> ControllerOutput:
        """Advance timed transitions; returns what the servo and gripper do now."""
        cfg, since = self.cfg, now_s - self._state_since
        self.gripper_action = None
        self._tcp_now = base_T_tcp_now.copy()
        due = now_s - self._last_check_s >= cfg.trigger_check_period_s
        if self.state is State.READY and self._ready_since_s is None and \
                cfg.track_from_ready_m is not None and \
                np.linalg.norm(base_T_tcp_now[:3, 3] - self.base_T_ready[:3, 3]) < cfg.track_from_ready_m:
            self._ready_since_s = now_s
        if self.state is State.TRACKING and not self.track.coasting and due:
            # Between frames the prediction moves on: line 18 again, else the new pre-grasp.
            if not self._try_trigger(now_s, base_T_tcp_now):
                self._set_pregrasp_goal(self.base_T_tcp_pred)
            since = now_s - self._state_since
        if self.state is State.GRASPING:
            if self.strategy.times_close:
                if not self._descending and now_s >= self._descend_at_s:
                    self._descending = True
                    self._set_grasp_goal(now_s)
                due_close = now_s >= self._close_at_s
            else:
                near = np.linalg.norm(base_T_tcp_now[:3, 3] - self.goal.base_T_tcp[:3, 3]) \
                    < cfg.close_distance_m
                due_close = near or since >= cfg.close_delay_s
            if due_close and not self.jaws.closing:
                self.jaws.close(now_s)
                self.gripper_action = "close"
                if self.strategy.times_close and not self._descending:
                    self._time_close()     # from the tick it really started on
            if self.jaws.close_done(now_s):
                self.jaws.stop()
                self._emit("gripper_closed", now_s, width_m=gripper_width_m,
                           track_started_s=self.track.started_s,
                           close_started_s=self.jaws.close_started_s,
                           contact_s=self.jaws.contact_s(self.track.width))
                self._enter(State.LIFTING, now_s)
                lift = base_T_tcp_now.copy()
                lift[2, 3] = self.surface_z + cfg.lift_height_m
                self.goal = MotionGoal(lift, np.zeros(6))
        elif self.state is State.LIFTING:
            if gripper_width_m < cfg.empty_grasp_width_m:
                self._emit("missed", now_s, width_m=gripper_width_m)
                self.gripper_action = "open"
                self._go_ready(now_s, "missed")
            elif base_T_tcp_now[2, 3] > self.goal.base_T_tcp[2, 3] - 0.01 or since > 2.0:
                self._enter(State.TRANSPORT, now_s)
                self.goal = MotionGoal(drop_pose(self.base_T_drop, base_T_tcp_now), np.zeros(6))
        elif self.state is State.TRANSPORT:
            near = np.linalg.norm(base_T_tcp_now[:3, 3] - self.base_T_drop[:3, 3]) < 0.03
            if (near or since > 4.0) and not self.jaws.releasing:
                self.jaws.release(now_s)
                self.gripper_action = "open"
            if self.jaws.release_done(now_s):
                self.jaws.stop()
                self._emit("released", now_s)
                self._go_ready(now_s, "released")
        shaping = self.state is State.TRACKING or (self.state is State.GRASPING and not self.jaws.closing)
        self.jaws.commanded(self.gripper_action,
                            self._tracking_opening() if shaping else self.jaws.opening_m)
        return ControllerOutput(self.goal, self.gripper_action, self.state, self.target,
                                self.prediction if self.target is not None else None, self.jaws.opening_m)
