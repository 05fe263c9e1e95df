"""`dyngrasp eval catch`: the paper's fish-catching protocol in the simulated tank.

Lockstep: the camera runs at its rate, perception takes its latency (a frame arriving while it
is busy is dropped, as the newest-only subscriber of the service does), the gripper takes its
closing time. Ground truth is used here only to score and explain attempts.
"""

from __future__ import annotations

import json
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dyngrasp.config import CellConfig, WorkspaceConfig, parse_config
from dyngrasp.control.algorithm1 import DynamicGraspController, Event, State
from dyngrasp.control.predictors import make_predictor
from dyngrasp.control.safety import ServoStatus, WorkspaceBox
from dyngrasp.control.servo import Servo
from dyngrasp.control.trackers import make_tracker
from dyngrasp.eval.reporting import progress
from dyngrasp.geometry import make_T, top_down_R
from robots.model import RobotModel
from sim_fish.tank import FishTank

FAILURE_CAUSES = ("slipped_away", "prediction_ahead", "prediction_behind", "poor_grasp_pushed",
                  "correspondence_switch", "unreachable", "lost_track", "timeout")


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
    closed_s: float | None = None
    offset_along_motion_m: float = 0.0
    caught: bool = False
    cause: str | None = None


@dataclass
class EpisodeResult:
    seed: int
    fish: int
    attempts: list[Attempt] = field(default_factory=list)
    caught_fish: list[int] = field(default_factory=list)
    lost_tracks: int = 0
    sim_s: float = 0.0
    wall_s: float = 0.0

    def summary(self) -> dict:
        ttg = [a.closed_s - a.track_started_s for a in self.attempts if a.closed_s is not None]
        causes = {c: 0 for c in FAILURE_CAUSES}
        for a in self.attempts:
            if not a.caught:
                causes[a.cause or "timeout"] += 1
        n = len(self.attempts)
        catches = sum(a.caught for a in self.attempts)
        return {"seed": self.seed, "fish": self.fish, "attempts": n, "catches": catches,
                "fish_caught": len(self.caught_fish),
                "attempt_success_rate": catches / n if n else 0.0,
                "object_success_rate": len(self.caught_fish) / self.fish if self.fish else 0.0,
                "time_to_grasp_s": ttg, "failures": causes, "lost_tracks": self.lost_tracks,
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
    return "prediction_behind" if a.offset_along_motion_m > 0 else "prediction_ahead"


def make_perception(name: str, tank: FishTank):
    if name == "oracle":
        from dyngrasp.perception.oracle import OraclePerception

        return OraclePerception(tank.truth, tank.cfg.sim.tank.water_z,
                                tank.cfg.robot.camera.min_range_m)
    if name == "analytic":
        from dyngrasp.perception.analytic_perception import AnalyticPerception

        return AnalyticPerception(tank.cfg.perception, tank.cfg.robot.camera, seed=tank.seed)
    raise NotImplementedError(
        f"perception {name!r} arrives with the learned geometry module; use --perception "
        "analytic or oracle")


def target_region(cfg: CellConfig) -> WorkspaceBox:
    """Where grasp targets may lie: the water volume of the tank, shrunk by a margin."""
    tank, m = cfg.sim.tank, cfg.controller.workspace_margin_m
    (cx, cy), (sx, sy) = tank.center_xy, tank.size_xy
    return WorkspaceBox(WorkspaceConfig(min_xyz=(cx - sx / 2 + m, cy - sy / 2 + m, tank.floor_z),
                                        max_xyz=(cx + sx / 2 - m, cy + sy / 2 - m, tank.water_z + 0.05)))


def drop_pose(cfg: CellConfig) -> np.ndarray:
    tank = cfg.sim.tank
    return make_T(top_down_R(0.0), [*tank.bin_center_xy, tank.water_z + 0.25])


class CatchEpisode:
    """One episode: the cell, the controller, and the truth-side scoring."""

    def __init__(self, cfg: CellConfig, seed: int, time_limit_s: float, narrate: bool = False):
        self.cfg, self.seed, self.time_limit_s = cfg, seed, time_limit_s
        self.narrate = narrate
        self.tank = FishTank(cfg, seed=seed)
        self.robot = RobotModel(cfg.robot)
        self.servo = Servo(self.robot, cfg.servo, cfg.ik)
        self.servo.reset(self.tank.arm.q)
        c = cfg.controller
        self.perception = make_perception(c.perception, self.tank)
        self.events: deque[Event] = deque()
        self.controller = DynamicGraspController(
            c, cfg.robot.gripper, make_tracker(c.tracker, c.nearest_max_jump_m),
            make_predictor(c.predictor, c.buffer_size, c.kalman), target_region(cfg),
            self.robot.base_T_tcp(self.robot.q_ready), drop_pose(cfg), cfg.sim.tank.water_z,
            on_event=self.events.append)
        self.result = EpisodeResult(seed, cfg.sim.fish.count)
        self._attempt: Attempt | None = None
        self._track_first_fish: int | None = None
        self._tcp = self.tank.data.site("tcp")

    def _fish_near(self, p: np.ndarray) -> int:
        fish = self.tank.truth.fish()
        return min(fish, key=lambda f: np.linalg.norm(f.world_T_fish[:3, 3] - p)).fish_id

    def _on_event(self, e: Event) -> None:
        ctrl = self.controller
        if self.narrate:
            detail = ", ".join(f"{k}={v}" for k, v in e.data.items()
                               if isinstance(v, (str, int)) or k == "width_m")
            progress(f"  t={e.time_s:6.2f} s  {e.kind:<15} {detail}")
        if e.kind == "lost":
            self.result.lost_tracks += 1
            self._track_first_fish = None
        elif e.kind == "attempt_started":
            fish = self._fish_near(ctrl.target[:3, 3])
            self._attempt = Attempt(e.time_s, e.data["track_started_s"],
                                    self._track_first_fish if self._track_first_fish is not None
                                    else fish, fish)
            self.result.attempts.append(self._attempt)
        elif e.kind == "gripper_closed" and self._attempt is not None:
            a = self._attempt
            a.closed_s = e.data["close_started_s"] + self.cfg.robot.gripper.closing_time_s
        elif e.kind in ("missed", "released") and self._attempt is not None:
            self._finish_attempt()

    def _finish_attempt(self) -> None:
        a, self._attempt, self._track_first_fish = self._attempt, None, None
        if not a.caught:
            a.cause = classify_failure(a)

    def _watch_attempt(self, cmd_status: ServoStatus) -> None:
        a, tank = self._attempt, self.tank
        left, right = tank.catches.touching()
        a.touched |= a.fish in left or a.fish in right
        state = self.controller.state
        # Held: both pads on it once the fingers have closed (brushing both while closing is not).
        a.held |= state in (State.LIFTING, State.TRANSPORT) and a.fish in left and a.fish in right
        if state is State.GRASPING:
            a.unreachable |= cmd_status in (ServoStatus.JOINT_BOUND, ServoStatus.WORKSPACE_CLAMP,
                                            ServoStatus.HALT_FOR_SINGULARITY)
            fish = tank.truth.fish()[a.fish]
            v = fish.velocity[:2]
            direction = v / np.linalg.norm(v) if np.linalg.norm(v) > 0.02 else fish.world_T_fish[:2, 0]
            # > 0: the fish is ahead of the fingers along its motion, the prediction lagged.
            a.offset_along_motion_m = float((fish.world_T_fish[:2, 3] - self._tcp.xpos[:2]) @ direction)

    def run(self) -> EpisodeResult:
        tank, ctrl, servo = self.tank, self.controller, self.servo
        cam_period = 1.0 / self.cfg.robot.camera.rate_hz
        latency = self.cfg.controller.perception_latency_s
        decimation = max(1, int(round(servo.dt_s / tank.dt_s)))
        next_frame, busy_until = 0.0, 0.0
        pending: deque = deque()
        wall = time.perf_counter()
        while tank.time_s < self.time_limit_s and tank.fish_remaining() > 0:
            t = tank.time_s
            if t >= next_frame:
                next_frame += cam_period
                if t >= busy_until:  # the perception node takes only the newest frame when free
                    result = self.perception.detect(tank.capture())
                    ready = t + max(latency, result.compute_s)
                    busy_until = ready
                    pending.append((ready, result))
            base_T_tcp = self.robot.base_T_tcp(tank.arm.q)
            while pending and pending[0][0] <= t:
                ctrl.on_perception(pending.popleft()[1], t, base_T_tcp)
                if ctrl.state is State.TRACKING and self._track_first_fish is None:
                    self._track_first_fish = self._fish_near(ctrl.target[:3, 3])
            goal = ctrl.step(t, base_T_tcp, tank.gripper.width)
            while self.events:
                self._on_event(self.events.popleft())
            if ctrl.gripper_action == "close":
                tank.gripper.close()
            elif ctrl.gripper_action == "open":
                tank.gripper.open()
            servo.set_target(goal.base_T_tcp, t, goal.twist)
            cmd = servo.tick(t)
            tank.arm.command(cmd.q, cmd.qd)
            caught_before = len(tank.caught_log)
            tank.step(decimation)
            if self._attempt is not None:
                self._watch_attempt(cmd.status)
            for _, fish in tank.caught_log[caught_before:]:
                self.result.caught_fish.append(fish)
                if self._attempt is not None:
                    self._attempt.caught = True
        if self._attempt is not None and not self._attempt.caught:
            self._attempt.cause = "timeout"
        self.result.sim_s = tank.time_s
        self.result.wall_s = time.perf_counter() - wall
        tank.close()
        return self.result


def with_overrides(cfg: CellConfig, **kw) -> CellConfig:
    """A copy of cfg with the harness flags applied, validated like a file."""
    d = cfg.model_dump()
    fish, ctrl = d["sim"]["fish"], d["controller"]
    for key in ("count", "speed_scale", "friction"):
        if kw.get(key) is not None:
            fish[key] = kw[key]
    for key in ("perception", "tracker", "predictor"):
        if kw.get(key) is not None:
            ctrl[key] = kw[key]
    return parse_config(d, source="command line")


def aggregate(episodes: list[dict], settings: dict) -> dict:
    attempts = sum(e["attempts"] for e in episodes)
    catches = sum(e["catches"] for e in episodes)
    fish = sum(e["fish"] for e in episodes)
    caught = sum(e["fish_caught"] for e in episodes)
    ttg = [t for e in episodes for t in e["time_to_grasp_s"]]
    failures = {c: sum(e["failures"][c] for e in episodes) for c in FAILURE_CAUSES}
    return {
        "episodes": len(episodes), "attempts": attempts, "catches": catches,
        "attempt_success_rate": catches / attempts if attempts else 0.0,
        "object_success_rate": caught / fish if fish else 0.0,
        "time_to_grasp_s_median": float(np.median(ttg)) if ttg else None,
        "time_to_grasp_s_p90": float(np.percentile(ttg, 90)) if ttg else None,
        "attempts_per_catch": attempts / catches if catches else None,
        "failures": failures,
        "lost_tracks": sum(e["lost_tracks"] for e in episodes),
        "realtime_factor": sum(e["sim_s"] for e in episodes) / max(sum(e["wall_s"] for e in episodes), 1e-9),
        "per_episode": episodes,
        **settings,
    }


def run_catch(cfg: CellConfig, episodes: int, seed: int, time_limit_s: float,
              out_dir: Path | None = None) -> dict:
    """Run seeded episodes; save each one's config so that --replay reruns it."""
    c = cfg.controller
    settings = {"seed": seed, "fish": cfg.sim.fish.count, "speed_scale": cfg.sim.fish.speed_scale,
                "friction": cfg.sim.fish.friction, "perception": c.perception,
                "tracker": c.tracker, "predictor": c.predictor, "time_limit_s": time_limit_s}
    results = []
    for k in range(episodes):
        ep_seed = seed + k
        if out_dir is not None:
            out_dir.mkdir(parents=True, exist_ok=True)
            (out_dir / f"episode_{k:03d}.json").write_text(json.dumps(
                {"seed": ep_seed, "time_limit_s": time_limit_s, "cell": cfg.model_dump()}, indent=1))
        ep = CatchEpisode(cfg, ep_seed, time_limit_s).run().summary()
        results.append(ep)
        progress(f"episode {k + 1}/{episodes} (seed {ep_seed}): caught {ep['fish_caught']}/{ep['fish']} "
                 f"fish, {ep['catches']}/{ep['attempts']} attempts, {ep['sim_s']:.0f} s simulated "
                 f"in {ep['wall_s']:.0f} s")
    return aggregate(results, settings)


def replay(path: Path) -> dict:
    """Rerun one saved episode from its config file."""
    d = json.loads(Path(path).read_text())
    cfg = parse_config(d["cell"], source=str(path))
    return run_catch(cfg, 1, int(d["seed"]), float(d["time_limit_s"]))
