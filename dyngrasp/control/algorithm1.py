"""The paper's Algorithm 1 as an explicit state machine: READY -> TRACKING -> GRASPING ->
LIFTING -> TRANSPORT -> READY. It sees perception results and robot state only.

Each perception result runs lines 6-25 (select or associate, buffer, predict, trigger or
pre-grasp target); `step` runs at the servo rate and returns the motion goal and gripper action.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from enum import Enum
from typing import Callable

import numpy as np

from dyngrasp.config import ControllerConfig, GripperConfig
from dyngrasp.control.centring import (lies_along, long_axis_yaw, mean_yaw, object_grasps,
                                      seen_end_speed)
from dyngrasp.control.predictors import Prediction, Predictor, unwrap_half_turn
from dyngrasp.control.safety import WorkspaceBox
from dyngrasp.control.trackers import Tracker
from dyngrasp.geometry import make_T, rot_z, rotation_angle, tool_yaw, top_down_R, wrap_angle
from dyngrasp.perception.base import PerceptionResult
from dyngrasp.perception.object_row import AXIS, CUT, EXTENT, OBJECT_DIM
from robots.gripper import base_T_tcp_from_grasp


class State(Enum):
    READY = "ready"
    TRACKING = "tracking"
    GRASPING = "grasping"
    LIFTING = "lifting"
    TRANSPORT = "transport"


@dataclass(frozen=True)
class Event:
    """Something the controller did, for logs, status and the evaluation harness."""

    kind: str  # track_started, lost, attempt_started, gripper_closed, missed, released, aborted
    time_s: float
    data: dict = field(default_factory=dict)


@dataclass(frozen=True)
class MotionGoal:
    """What the servo should follow now: TCP pose and twist (base frame)."""

    base_T_tcp: np.ndarray
    twist: np.ndarray


def pregrasp_pose(base_T_tcp_grasp: np.ndarray, distance_m: float) -> np.ndarray:
    """Pre-grasp TCP pose: `distance_m` back along the approach, rotation kept about z only."""
    yaw = tool_yaw(base_T_tcp_grasp[:3, :3])
    p = base_T_tcp_grasp[:3, 3] - base_T_tcp_grasp[:3, 2] * distance_m
    return make_T(top_down_R(yaw), p)


def level_grasp(base_T_grasp: np.ndarray) -> np.ndarray:
    """The grasp turned to approach straight down (base -z), its closing axis levelled: same
    grasp point, same yaw (graspnetAPI frame: x approach, y closing, z height)."""
    closing = base_T_grasp[:3, 1].copy()
    closing[2] = 0.0
    norm = float(np.linalg.norm(closing))
    if norm < 1e-6:   # closing straight up or down: no yaw to keep
        return base_T_grasp.copy()
    approach = np.array([0.0, 0.0, -1.0])
    closing /= norm
    level = base_T_grasp.copy()
    level[:3, :3] = np.column_stack([approach, closing, np.cross(approach, closing)])
    return level


def trigger_reached(base_T_tcp_pred: np.ndarray, base_T_tcp_now: np.ndarray,
                    cfg: ControllerConfig) -> bool:
    """Line 18: dt < delta_t, dxy < delta_t_xOy and dR < delta_R between prediction and TCP.

    dR is taken to the pre-grasp orientation of the prediction (top-down at its yaw), which is
    what the TCP servoes to before the trigger: a grasp tilted by more than delta_R would
    otherwise never trigger."""
    d = base_T_tcp_pred[:3, 3] - base_T_tcp_now[:3, 3]
    aim = pregrasp_pose(base_T_tcp_pred, 0.0)[:3, :3]
    return bool(np.linalg.norm(d) < cfg.trigger_distance_m
                and np.linalg.norm(d[:2]) < cfg.trigger_xy_distance_m
                and rotation_angle(aim, base_T_tcp_now[:3, :3]) < np.radians(cfg.trigger_angle_deg))


def wrist_yaw_goal(yaw: float, wrist_yaw: float, neutral_yaw: float, limit_rad: float,
                   max_step_rad: float = np.radians(60)) -> float:
    """The tool yaw to servo to for a grasp at `yaw` (rad, either half turn: the gripper is
    symmetric). The half turn nearer the wrist, unless that turns the wrist more than
    limit_rad from neutral (its joint would run into its stop): then the other one, reached
    through neutral at most max_step_rad per goal so the wrist cannot unwind the wrong way."""
    y = unwrap_half_turn(yaw, wrist_yaw)
    rel = float(wrap_angle(y - neutral_yaw))
    if abs(rel) <= limit_rad:
        return y
    target = rel - np.sign(rel) * np.pi                    # the other half turn, nearer neutral
    now = float(wrap_angle(wrist_yaw - neutral_yaw))
    return neutral_yaw + now + float(np.clip(target - now, -max_step_rad, max_step_rad))


class DynamicGraspController:
    """Algorithm 1. Call `on_perception` per perception result and `step` per servo tick."""

    def __init__(self, cfg: ControllerConfig, gripper: GripperConfig, tracker: Tracker,
                 predictor: Predictor, target_region: WorkspaceBox, base_T_ready: np.ndarray,
                 base_T_drop: np.ndarray, water_z: float,
                 on_event: Callable[[Event], None] | None = None):
        self.cfg, self.gripper_cfg = cfg, gripper
        self.tracker, self.predictor = tracker, predictor
        self.region, self.water_z = target_region, water_z
        self.base_T_ready, self.base_T_drop = base_T_ready, base_T_drop
        self.on_event = on_event or (lambda e: None)
        self.configure(cfg)
        self.state = State.READY
        self.goal = MotionGoal(base_T_ready.copy(), np.zeros(6))
        self.gripper_action: str | None = "open"
        self._reset_track()
        self._neutral_yaw = tool_yaw(base_T_ready[:3, :3])
        self._tcp_now = base_T_ready.copy()   # the latest TCP pose the controller was given
        self._state_since = 0.0
        self._closing = self._releasing = False
        self._close_started_s = self._release_started_s = 0.0
        # When the TCP got back to the ready pose after an attempt (None: not yet).
        self._ready_since_s: float | None = -np.inf

    # --- bookkeeping --------------------------------------------------------------------------

    def _reset_track(self) -> None:
        """Lines 1-2: empty buffer, no previous grasp."""
        self.tracker.reset()
        self.predictor.reset()
        self.target: np.ndarray | None = None     # last selected grasp, base frame
        self.target_depth = 0.02
        self.prediction: Prediction | None = None
        self.track_started_s: float | None = None
        self.last_seen_s = 0.0
        self._yaw_ref = 0.0
        self._coasting = False
        self._grasp_offset = np.zeros(3)   # tracked grasp minus its object's measured centre
        self._updates = 0                  # measurements of this track
        self._innovations: deque[float] = deque(maxlen=3)   # their horizontal prediction errors
        self._lengths: deque[float] = deque(maxlen=5)       # its object's length, uncut views
        self._segment: tuple[float, np.ndarray] | None = None   # (stamp, row) it was last measured on
        self._last_check_s = -np.inf
        self.base_T_tcp_pred: np.ndarray | None = None   # where line 18 last aimed

    def _enter(self, state: State, now_s: float) -> None:
        self.state = state
        self._state_since = now_s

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
        self._closing = self._releasing = False
        self._go_ready(now_s, reason)

    def configure(self, cfg: ControllerConfig) -> None:
        """Swap in validated parameters (the tracker and predictor keep theirs)."""
        self.cfg = cfg
        self.horizon_s = (self.gripper_cfg.closing_time_s + cfg.descend_time_s if cfg.lead_s is None
                          else cfg.lead_s)

    # --- perception (lines 6-25) ------------------------------------------------------------

    def _usable(self, result: PerceptionResult):
        """Grasps in the base frame that lie in the target region and approach from above, their
        feature rows and their objects (base frame; None when perception reports none)."""
        g, objects = result.grasps_in_base(), result.objects_in_base()
        if len(g) == 0:
            return g, result.features, objects
        approach_z = g.rotation_matrices[:, 2, 0]
        ok = approach_z <= -np.cos(np.radians(self.cfg.max_approach_tilt_deg))
        ok &= self.region.inside(g.translations)
        return g[ok], result.features[ok], None if objects is None else objects[ok]

    def on_perception(self, result: PerceptionResult, now_s: float,
                      base_T_tcp_now: np.ndarray) -> None:
        if self.state not in (State.READY, State.TRACKING, State.GRASPING):
            return
        grasps, features, objects = self._usable(result)
        stamp_s = result.stamp_ns * 1e-9
        self._tcp_now = base_T_tcp_now.copy()
        if self.state is State.GRASPING:
            if not self.cfg.refine_while_grasping:
                return
            # Keep refining the grasp target while the fingers close, if the track holds.
            expected = self.predictor.predict(stamp_s)
            idx = self._associate(grasps, features, expected)
            if idx is not None:
                self._add(grasps, idx, stamp_s, objects, expected)
                self._set_grasp_goal(now_s)
            return
        new_track = self.target is None
        expected = None   # where the predictor has the track at the frame's stamp
        if new_track:
            if len(grasps) == 0 or not self._observing(stamp_s):
                return
            idx = int(np.argmax(grasps.scores))          # line 12: best grasp, first frame
            self.tracker.start(features[idx])
            # The gripper is symmetric under a half turn: start the track on the yaw nearer the
            # wrist's, the predictor keeps it continuous from there.
            self._yaw_ref = tool_yaw(base_T_tcp_now[:3, :3])
            self.track_started_s = stamp_s
            self._enter(State.TRACKING, now_s)
        else:
            expected = self.predictor.predict(stamp_s)
            idx = self._associate(grasps, features, expected)  # line 14
            if idx is None:                              # lines 7-9, after a grace period
                coast_s = self.cfg.lost_after_s if self.tracker.coast_s is None \
                    else max(self.cfg.lost_after_s, self.tracker.coast_s)
                if stamp_s - self.last_seen_s > coast_s:
                    self._go_ready(now_s, "no grasps" if len(grasps) == 0 else "association lost")
                else:
                    self._coast(now_s)
                return
        self._add(grasps, idx, stamp_s, objects, expected)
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
        if not self._track_settled() or \
                not trigger_reached(self.base_T_tcp_pred, base_T_tcp_now, self.cfg):
            return False
        self._enter(State.GRASPING, now_s)
        self._emit("attempt_started", now_s, track_started_s=self.track_started_s,
                   target_xyz=self.target[:3, 3].tolist(),
                   tcp_goal_xyz=self.base_T_tcp_pred[:3, 3].tolist())
        self._set_grasp_goal(now_s)
        return True

    def _track_settled(self) -> bool:
        """Enough measurements, and the last ones where the predictor expected them: only then
        is a prediction a horizon ahead worth descending on (`trigger_min_updates`,
        `trigger_max_innovation_m`)."""
        cfg = self.cfg
        if self._updates < cfg.trigger_min_updates:
            return False
        limit = cfg.trigger_max_innovation_m
        return limit is None or not self._innovations or \
            sum(self._innovations) / len(self._innovations) <= limit

    def _coast(self, now_s: float) -> None:
        """Target briefly unseen: keep following its prediction, never trigger on it."""
        self._coasting = True
        self._set_pregrasp_goal(self._predicted_tcp(now_s + self.horizon_s))

    def _set_pregrasp_goal(self, base_T_tcp_pred: np.ndarray) -> None:
        goal = pregrasp_pose(base_T_tcp_pred, self.cfg.pregrasp_distance_m)
        # Within the trigger's reach in xy the TCP comes down to the plain pre-grasp.
        miss = max(float(np.linalg.norm(goal[:2, 3] - self._tcp_now[:2, 3]))
                   - self.cfg.trigger_xy_distance_m, 0.0)
        goal[2, 3] += min(self.cfg.approach_cone * miss, self.cfg.approach_cone_max_m)
        self.goal = MotionGoal(goal, self._prediction_twist())

    def _associate(self, grasps, features, expected: Prediction) -> int | None:
        """The tracker's pick among this frame's grasps. It is shown the tracked grasp where
        the predictor expects it at the frame's stamp (its object's predicted centre plus the
        grasp's place on it): after a gap the last sighting is stale."""
        base_T_expected = self.target.copy()
        base_T_expected[:3, 3] = expected.position + self._grasp_offset
        return self.tracker.select(grasps, features, base_T_expected)

    def _add(self, grasps, idx: int, stamp_s: float, objects: np.ndarray | None,
             expected: Prediction | None) -> None:
        """Line 16: buffer the selected grasp (the predictor owns the buffer), measured at its
        object's centre (`object_centre`); `expected` (None on a track's first frame) is where
        the predictor had it, for the innovation line 18 checks."""
        first = self.target is None
        self.target = grasps.poses()[idx]
        self.target_depth = float(grasps.depths[idx])
        self.last_seen_s = stamp_s
        self._coasting = False
        yaw = tool_yaw(base_T_tcp_from_grasp(self.target, self.target_depth)[:3, :3])
        if first:
            yaw = unwrap_half_turn(yaw, self._yaw_ref)
        position, speed = self.target[:3, 3], None
        if self.cfg.object_centre:   # the target stays the grasp picked; its object is measured
            position, axis, segment = self._object_of(grasps, idx, objects)
            self._grasp_offset = self.target[:3, 3] - position   # the grasp rides on its object
            yaw = unwrap_half_turn(axis, yaw)
            speed = self._segment_speed(stamp_s, segment)
        if expected is not None:
            self._innovations.append(float(np.hypot(*(expected.position[:2] - position[:2]))))
        self._updates += 1
        self.predictor.update(stamp_s, position, yaw, speed)

    def _segment_speed(self, stamp_s: float, segment: np.ndarray | None):
        """The object's speed along its axis from this segment and the last one it was measured
        on, when the frames are close enough in time to be the same object's (else None)."""
        last, self._segment = self._segment, None if segment is None else (stamp_s, segment)
        if segment is None or last is None or stamp_s - last[0] > self.cfg.speed_max_gap_s:
            return None
        return seen_end_speed(last[1], segment, stamp_s - last[0])

    def _object_of(self, grasps, idx: int, objects: np.ndarray | None
                   ) -> tuple[np.ndarray, float, np.ndarray | None]:
        """(centre, long-axis yaw, the elongated segment row that measured them or None) of
        grasp idx's object, base frame: its cloud segment's (at the grasp's height: the segment
        is the object's visible top), else the grasps connected to it. A segment centre farther
        than object_radius_m from the grasp is of objects touching each other (two fish side by
        side): the grasps measure it then."""
        g = grasps.translations[idx]
        segment = None
        if self.cfg.object_source == "cloud" and objects is not None \
                and np.isfinite(objects[idx, :3]).all() \
                and np.hypot(*(objects[idx, :2] - g[:2])) <= self.cfg.object_radius_m:
            segment = objects[idx]
            if lies_along(segment):
                axis = segment[AXIS]
                centre = self._seen_centre(segment)
                return np.array([*centre[:2], g[2]]), float(np.arctan2(axis[1], axis[0])), segment
        own = object_grasps(grasps.translations, idx, self.cfg.object_link_m,
                            self.cfg.object_radius_m)
        if segment is not None:   # a round segment: its centre, the grasps' yaw
            return np.array([*segment[:2], g[2]]), self._grasps_yaw(grasps, own), None
        axis = long_axis_yaw(grasps.translations[own])
        return grasps.translations[own].mean(axis=0), \
            self._grasps_yaw(grasps, own) if axis is None else axis, None

    def _seen_centre(self, segment: np.ndarray) -> np.ndarray:
        """An elongated segment's centre (base frame): its centroid, or, with one end cut by the
        edge of view, half the object's length (median of this track's uncut views, which this
        records) back from the end that is seen."""
        centre = segment[:3]
        if not self.cfg.object_seen_end or len(segment) < OBJECT_DIM:
            return centre
        (lo, hi), (cut_lo, cut_hi) = segment[EXTENT], segment[CUT] > 0.5
        if not cut_lo and not cut_hi:
            self._lengths.append(float(hi - lo))
            return centre
        if cut_lo == cut_hi or not self._lengths:
            return centre
        half = 0.5 * float(np.median(self._lengths))
        along = min(hi - half, 0.0) if cut_lo else max(lo + half, 0.0)
        return centre + along * segment[AXIS]

    @staticmethod
    def _grasps_yaw(grasps, own: np.ndarray) -> float:
        """The grasps' mean tool yaw modulo a half turn (TCP x is minus the grasp's height axis)."""
        R = grasps.rotation_matrices[own]
        return mean_yaw(np.arctan2(-R[:, 1, 2], -R[:, 0, 2]), grasps.scores[own])

    def _predicted_tcp(self, at_s: float) -> np.ndarray:
        self.prediction = pred = self.predictor.predict(at_s)
        grasp = level_grasp(self.target) if self.cfg.grasp_top_down else self.target.copy()
        grasp[:3, 3] = pred.position
        tcp = base_T_tcp_from_grasp(grasp, self.target_depth)
        # Keep the grasp's tilt (none when levelled), turn it to the predicted yaw, on the half
        # turn the wrist can reach (a restarted filter may hold either one).
        tcp_yaw = tool_yaw(tcp[:3, :3])
        yaw = wrist_yaw_goal(pred.yaw, tool_yaw(self._tcp_now[:3, :3]), self._neutral_yaw,
                             np.radians(self.cfg.wrist_yaw_limit_deg))
        tcp[:3, :3] = rot_z(yaw - tcp_yaw) @ tcp[:3, :3]
        return tcp

    def _prediction_twist(self) -> np.ndarray:
        p = self.prediction
        return np.array([*p.velocity, 0.0, 0.0, p.yaw_rate])

    def _set_grasp_goal(self, now_s: float) -> None:
        if self.cfg.lead_s is None:   # where the fingers will have closed
            remaining = max(self.gripper_cfg.closing_time_s - (now_s - self._state_since), 0.0)
            lead = remaining + 0.5 * self.cfg.descend_time_s
        else:
            lead = self.cfg.lead_s
        self._last_check_s = now_s
        tcp = self._predicted_tcp(now_s + lead)
        if self.cfg.perception != "oracle":
            tcp[:3, 3] += self.cfg.grasp_extra_depth_m * tcp[:3, 2]   # TCP z is the approach
        self.goal = MotionGoal(tcp, self._prediction_twist())

    # --- servo-rate step ---------------------------------------------------------------------

    def step(self, now_s: float, base_T_tcp_now: np.ndarray, gripper_width_m: float) -> MotionGoal:
        """Advance timed transitions; returns the goal the servo follows now."""
        cfg, since = self.cfg, now_s - self._state_since
        self.gripper_action = None
        self._tcp_now = base_T_tcp_now.copy()
        due = now_s - self._last_check_s >= cfg.trigger_check_period_s
        if self.state is State.READY and self._ready_since_s is None and \
                cfg.track_from_ready_m is not None and \
                np.linalg.norm(base_T_tcp_now[:3, 3] - self.base_T_ready[:3, 3]) < cfg.track_from_ready_m:
            self._ready_since_s = now_s
        if self.state is State.TRACKING and not self._coasting and due:
            # Between frames the prediction moves on: line 18 again, else the new pre-grasp.
            if not self._try_trigger(now_s, base_T_tcp_now):
                self._set_pregrasp_goal(self.base_T_tcp_pred)
            since = now_s - self._state_since
        elif self.state is State.GRASPING and due and cfg.lead_s is not None:
            # Moving with the fish: its pose at now + lead. (The paper's goal, where the fish
            # will be when the fingers have closed, stays put between frames: re-predicted here,
            # the oracle pushed 2 fish in 8 attempts, seeds 0-1, against 0 in 6.)
            self._set_grasp_goal(now_s)
        if self.state is State.GRASPING:
            near = np.linalg.norm(base_T_tcp_now[:3, 3] - self.goal.base_T_tcp[:3, 3]) \
                < cfg.close_distance_m
            if (near or since >= cfg.close_delay_s) and not self._closing:
                self._closing = True
                self.gripper_action = "close"
                self._close_started_s = now_s
            if self._closing and \
                    now_s - self._close_started_s >= self.gripper_cfg.closing_time_s + 0.1:
                self._closing = False
                self._emit("gripper_closed", now_s, width_m=gripper_width_m,
                           track_started_s=self.track_started_s,
                           close_started_s=self._close_started_s)
                self._enter(State.LIFTING, now_s)
                lift = base_T_tcp_now.copy()
                lift[2, 3] = self.water_z + cfg.lift_height_m
                self.goal = MotionGoal(lift, np.zeros(6))
        elif self.state is State.LIFTING:
            if gripper_width_m < cfg.empty_grasp_width_m:
                self._emit("missed", now_s, width_m=gripper_width_m)
                self.gripper_action = "open"
                self._go_ready(now_s, "missed")
            elif base_T_tcp_now[2, 3] > self.goal.base_T_tcp[2, 3] - 0.01 or since > 2.0:
                self._enter(State.TRANSPORT, now_s)
                # Any yaw drops a fish: keep the wrist's (modulo a half turn) and save the turn.
                drop = self.base_T_drop.copy()
                yaw = unwrap_half_turn(tool_yaw(drop[:3, :3]), tool_yaw(base_T_tcp_now[:3, :3]))
                drop[:3, :3] = top_down_R(yaw)
                self.goal = MotionGoal(drop, np.zeros(6))
        elif self.state is State.TRANSPORT:
            near = np.linalg.norm(base_T_tcp_now[:3, 3] - self.base_T_drop[:3, 3]) < 0.03
            if (near or since > 4.0) and not self._releasing:
                self._releasing = True
                self.gripper_action = "open"
                self._release_started_s = now_s
            if self._releasing and now_s - self._release_started_s > 0.4:
                self._releasing = False
                self._emit("released", now_s)
                self._go_ready(now_s, "released")
        return self.goal
