"""The truth-side scorer of fish catching: attempts, catches and why attempts failed.

It sees the controller only through its events (as dicts: kind, time_s, data), so the same
referee scores the in-process harness and the cell running over Zenoh. Evaluation only: it
reads simulator truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sim_fish.tank import FishTank

FAILURE_CAUSES = ("slipped_away", "prediction_ahead", "prediction_behind", "poor_grasp_pushed",
                  "correspondence_switch", "unreachable", "descent_aborted", "lost_track", "timeout")
LIMITED_SERVO = ("joint_bound", "workspace_clamp", "halt_for_singularity")


@dataclass
class Attempt:
    """One closing of the gripper on a tracked fish, scored from ground truth."""

    started_s: float
    track_started_s: float
    first_fish: int
    fish: int
    touched: bool = False
    held: bool = False
    unreachable: bool = False
    aborted: bool = False      # the controller called the descent off before closing
    closed_s: float | None = None
    offset_along_motion_m: float = 0.0
    caught: bool = False
    cause: str | None = None
    trigger_tcp_xy: tuple[float, float] | None = None   # where the TCP was at the trigger
    goal_xy: tuple[float, float] | None = None          # the predicted grasp it went for
    hunt_started_s: float | None = None  # the first track since the arm was last free
    trigger_error: dict | None = None    # the controller's estimate at line 18 against the truth
    contact_error: dict | None = None    # its prediction for contact against the truth then
    contact: dict | None = None          # that prediction (xy, yaw, at_s), until scored


@dataclass
class EpisodeResult:
    seed: int
    fish: int
    attempts: list[Attempt] = field(default_factory=list)
    caught_fish: list[int] = field(default_factory=list)
    lost_tracks: int = 0
    sim_s: float = 0.0
    wall_s: float = 0.0
    trace: "Trace | None" = None

    def summary(self) -> dict:
        closed = [a for a in self.attempts if a.closed_s is not None]
        ttg = [a.closed_s - a.track_started_s for a in closed]
        # Across lost tracks: a tracker that drops and restarts tracks restarts ttg's clock.
        hunt = [a.closed_s - a.hunt_started_s for a in closed if a.hunt_started_s is not None]
        causes = {c: 0 for c in FAILURE_CAUSES}
        for a in self.attempts:
            if not a.caught:
                causes[a.cause or "timeout"] += 1
        n = len(self.attempts)
        catches = sum(a.caught for a in self.attempts)
        errors = {"at_trigger": [a.trigger_error for a in self.attempts if a.trigger_error],
                  "at_contact": [a.contact_error for a in self.attempts if a.contact_error]}
        return {"seed": self.seed, "fish": self.fish, "attempts": n, "catches": catches,
                "fish_caught": len(self.caught_fish),
                "attempt_success_rate": catches / n if n else 0.0,
                "object_success_rate": len(self.caught_fish) / self.fish if self.fish else 0.0,
                "time_to_grasp_s": ttg, "hunt_time_s": hunt, "failures": causes, "lost_tracks": self.lost_tracks,
                "estimate_errors": errors,
                "attempt_log": [{"started_s": a.started_s, "caught": a.caught,
                                 "cause": None if a.caught else a.cause or "timeout",
                                 "trigger_error": a.trigger_error, "contact_error": a.contact_error}
                                for a in self.attempts],
                "sim_s": self.sim_s, "wall_s": self.wall_s}


def classify_failure(a: Attempt) -> str:
    """The cause of a failed attempt, from what ground truth saw during it (first match wins)."""
    if a.fish != a.first_fish:
        return "correspondence_switch"   # the track ended on another fish than it began on
    if a.held:
        return "slipped_away"            # both pads touched it, it still got away
    if a.touched:
        return "poor_grasp_pushed"       # one finger hit it and pushed it off
    if a.unreachable:
        return "unreachable"             # the servo clamped or halted during the grasp
    if a.aborted:
        return "descent_aborted"         # called off before closing, the fish untouched
    return "prediction_behind" if a.offset_along_motion_m > 0 else "prediction_ahead"


TRACE_PERIOD_S = 0.05


@dataclass
class Trace:
    """Top-down history of the episode at 20 Hz, for reports: TCP and every fish (base x, y)."""

    t: list[float] = field(default_factory=list)
    tcp_xy: list[tuple[float, float]] = field(default_factory=list)
    fish_xy: list[list[tuple[float, float]]] = field(default_factory=list)

    def window(self, t0: float, t1: float):
        """(t, tcp_xy (T, 2), fish_xy (T, F, 2)) between t0 and t1."""
        t = np.asarray(self.t)
        sel = (t >= t0) & (t <= t1)
        return t[sel], np.asarray(self.tcp_xy)[sel], np.asarray(self.fish_xy)[sel]


class Referee:
    """Feed it the controller's events and call `after_step` after every physics advance."""

    def __init__(self, tank: FishTank, narrate=None, clock_offset_s: float = 0.0):
        """clock_offset_s: the controller's clock minus the tank's (events carry the former)."""
        self.tank, self.narrate = tank, narrate
        self._clock = lambda t: t + clock_offset_s
        self.result = EpisodeResult(tank.seed, tank.cfg.sim.fish.count)
        self.attempt: Attempt | None = None
        self._phase = "ready"             # ready | grasping | holding, from the events
        self._track_first_fish: int | None = None
        self._hunt_started_s: float | None = None
        self._tcp = tank.data.site("tcp")
        self._caught_seen = 0
        self.result.trace = Trace()
        self._next_trace_s = 0.0

    def _fish_near(self, p) -> int:
        fish = self.tank.truth.fish()
        p = np.asarray(p, dtype=float)
        return min(fish, key=lambda f: np.linalg.norm(f.world_T_fish[:3, 3] - p)).fish_id

    def on_event(self, kind: str, time_s: float, data: dict) -> None:
        if kind == "servo_limited":   # the arm could not follow during a grasp
            self.on_servo_status(str(data.get("status", "")))
            return
        if self.narrate is not None:
            detail = ", ".join(f"{k}={v}" for k, v in data.items()
                               if isinstance(v, (str, int)) or k == "width_m")
            self.narrate(f"  t={time_s:6.2f} s  {kind:<15} {detail}")
        if kind == "lost":
            self.result.lost_tracks += 1
            self._track_first_fish = None
        elif kind == "track_started":
            self._track_first_fish = self._fish_near(data["target_xyz"])
            if self._hunt_started_s is None:
                self._hunt_started_s = data.get("stamp_s", time_s)
        elif kind == "attempt_started":
            fish = self._fish_near(data["target_xyz"])
            first = self._track_first_fish if self._track_first_fish is not None else fish
            self.attempt = Attempt(time_s, data["track_started_s"], first, fish,
                                   trigger_tcp_xy=tuple(self._tcp.xpos[:2].tolist()),
                                   goal_xy=tuple(data["tcp_goal_xyz"][:2]) if "tcp_goal_xyz" in data else None,
                                   hunt_started_s=self._hunt_started_s, contact=data.get("contact"))
            if "estimate" in data:
                self.attempt.trigger_error = self._estimate_error(fish, data["estimate"], time_s)
            self.result.attempts.append(self.attempt)
            self._phase = "grasping"
        elif kind == "gripper_closed":
            self._phase = "holding"
            if self.attempt is not None:
                self.attempt.closed_s = data.get("contact_s", data["close_started_s"])
        elif kind == "descent_aborted":
            # Called off before closing: still an attempt (no rate may rise by attempting less).
            self._phase = "ready"
            if self.attempt is not None:
                a, self.attempt = self.attempt, None
                a.aborted = True
                a.cause = classify_failure(a)   # a pad that touched it on the way down pushed it
        elif kind in ("missed", "released", "aborted"):
            self._phase, self._hunt_started_s = "ready", None
            if self.attempt is not None:
                self._finish_attempt()

    def on_servo_status(self, status: str) -> None:
        """The servo's status this tick (ServoStatus name, lower case); limits in a grasp count."""
        if self.attempt is not None and self._phase == "grasping" and status in LIMITED_SERVO:
            self.attempt.unreachable = True

    def _finish_attempt(self) -> None:
        a, self.attempt, self._track_first_fish = self.attempt, None, None
        if not a.caught:
            a.cause = classify_failure(a)

    def after_step(self) -> None:
        """Watch the running attempt and collect fish the success detector has caught."""
        tank = self.tank
        if tank.time_s >= self._next_trace_s:
            self._next_trace_s = tank.time_s + TRACE_PERIOD_S
            tr = self.result.trace
            tr.t.append(self._clock(tank.time_s))
            tr.tcp_xy.append(tuple(self._tcp.xpos[:2].tolist()))
            tr.fish_xy.append([tuple(f.world_T_fish[:2, 3].tolist()) for f in tank.truth.fish()])
        if self.attempt is not None:
            self._watch(self.attempt)
            c = self.attempt.contact
            if c is not None and self._clock(tank.time_s) >= c["at_s"]:
                self.attempt.contact_error = self._estimate_error(self.attempt.fish, c)
                self.attempt.contact = None
        log = self.tank.caught_log
        for _, fish in log[self._caught_seen:]:
            self.result.caught_fish.append(fish)
            if self.attempt is not None:
                self.attempt.caught = True
        self._caught_seen = len(log)

    def _estimate_error(self, fish_id: int, estimate: dict, now_s: float | None = None) -> dict:
        """An estimate of a fish (xy, yaw; optionally velocity_xy and seen_s, the stamp of the
        frame it last used) against the truth now: the centre's error along and across the
        body (m), yaw modulo a half turn (deg), speed (m/s) and the frame's age (s)."""
        f = self.tank.truth.fish()[fish_id]
        axis = f.world_T_fish[:2, 0] / max(np.linalg.norm(f.world_T_fish[:2, 0]), 1e-9)
        e = np.asarray(estimate["xy"]) - f.world_T_fish[:2, 3]
        yaw = float(np.arctan2(axis[1], axis[0]))
        out = {"along_m": float(e @ axis), "across_m": float(e @ [-axis[1], axis[0]]),
               "yaw_deg": float(np.degrees((estimate["yaw"] - yaw + np.pi / 2) % np.pi - np.pi / 2))}
        if "velocity_xy" in estimate:
            out["speed_mps"] = float(np.linalg.norm(estimate["velocity_xy"]) - np.linalg.norm(f.velocity[:2]))
        if "seen_s" in estimate and now_s is not None:
            out["latency_s"] = float(now_s - estimate["seen_s"])
        return out

    def _watch(self, a: Attempt) -> None:
        left, right = self.tank.catches.touching()
        a.touched |= a.fish in left or a.fish in right
        # Held: both pads on it once the fingers have closed (brushing both while closing is not).
        a.held |= self._phase == "holding" and a.fish in left and a.fish in right
        if self._phase == "grasping":
            fish = self.tank.truth.fish()[a.fish]
            v = fish.velocity[:2]
            direction = v / np.linalg.norm(v) if np.linalg.norm(v) > 0.02 else fish.world_T_fish[:2, 0]
            # > 0: the fish is ahead of the fingers along its motion, the prediction lagged.
            a.offset_along_motion_m = float((fish.world_T_fish[:2, 3] - self._tcp.xpos[:2]) @ direction)

    def finish(self, wall_s: float) -> EpisodeResult:
        if self.attempt is not None and not self.attempt.caught:
            self.attempt.cause = "timeout"
        self.result.sim_s = self.tank.time_s
        self.result.wall_s = wall_s
        return self.result
