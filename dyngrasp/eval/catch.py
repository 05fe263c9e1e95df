"""`dyngrasp eval catch`: the paper's fish-catching protocol in the simulated tank.

Lockstep: the camera runs at its rate (or, triggered, renders when perception is free, as in the
service), perception takes its latency (a frame arriving while it is busy is dropped, as the
newest-only subscriber of the service does), the gripper takes its
closing time. Ground truth is used here only to score and explain attempts (`referee.py`).
"""

from __future__ import annotations

import json
import sys
import time
from collections import deque
from pathlib import Path

import numpy as np
from scipy.stats import binomtest
from tqdm import tqdm

from dyngrasp.cell import Cell
from dyngrasp.config import CellConfig, parse_config
from dyngrasp.control.algorithm1 import Event
from dyngrasp.eval.referee import FAILURE_CAUSES, EpisodeResult, Referee
from dyngrasp.output import progress
from dyngrasp.perception.factory import make_perception
from sim_fish.tank import FishTank


class CatchEpisode:
    """One episode: the cell, the controller, and the truth-side referee."""

    def __init__(self, cfg: CellConfig, seed: int, time_limit_s: float, narrate: bool = False,
                 video: Path | None = None, rerun: Path | str | None = None):
        """video: an mp4 to film into; rerun: an .rrd to record to, or "spawn" for a viewer."""
        self.cfg, self.seed, self.time_limit_s = cfg, seed, time_limit_s
        self.tank = FishTank(cfg, seed=seed)
        self.perception = make_perception(cfg, self.tank.truth, seed=seed)
        self.events: deque[Event] = deque()
        self.cell = Cell(cfg, on_event=self.events.append)
        self.cell.reset(self.tank.arm.q)
        self.robot, self.controller = self.cell.robot, self.cell.controller
        self.compute_s: list[float] = []   # perception's own time per frame, on this machine
        self.referee = Referee(self.tank, narrate=progress if narrate else None)
        self.video = None
        if video is not None:
            from dyngrasp.eval.video import CatchVideo

            tank = cfg.sim.tank
            fps = 1.0 / max(cfg.controller.perception_latency_s, 1.0 / cfg.robot.camera.rate_hz)
            self.video = CatchVideo(video, self.tank.model, [*tank.center_xy, tank.water_z], fps)
        self.live = None
        if rerun is not None:
            from dyngrasp.eval.live_view import LiveView

            self.live = LiveView(None if rerun == "spawn" else Path(rerun))

    def run(self) -> EpisodeResult:
        tank, cell, referee = self.tank, self.cell, self.referee
        cam_period = 1.0 / self.cfg.robot.camera.rate_hz
        latency = self.cfg.controller.perception_latency_s
        free_run = self.cfg.robot.camera.trigger == "free"
        decimation = max(1, int(round(cell.servo.dt_s / tank.dt_s)))
        next_frame, busy_until = 0.0, 0.0
        pending: deque = deque()
        wall = time.perf_counter()
        # A bar over simulated seconds, on stderr and only on a terminal (logs stay clean).
        bar = tqdm(total=round(self.time_limit_s), unit="sim s", desc=f"seed {self.seed}", leave=False,
                   disable=None, file=sys.stderr)
        shown = 0
        while tank.time_s < self.time_limit_s and tank.fish_remaining() > 0:
            t = tank.time_s
            if int(t) > shown:
                bar.update(int(t) - shown)
                shown = int(t)
                bar.set_postfix(caught=len(referee.result.caught_fish), attempts=len(referee.result.attempts))
            if t >= next_frame and (free_run or t >= busy_until):
                # Triggered, the camera renders when perception is free, at most at its rate.
                next_frame = next_frame + cam_period if free_run else t + cam_period
                if t >= busy_until:  # the perception node takes only the newest frame when free
                    frame = tank.capture()
                    result = self.perception.detect(frame)
                    self.compute_s.append(result.compute_s)
                    if self.video is not None:
                        self._film(frame, result)
                    if self.live is not None:
                        self.live.frame(t, frame, result.grasps_in_base())
                    # Simulated latency, not this machine's compute time: a run replays exactly
                    # from its seed whatever else the machine is doing.
                    busy_until = t + latency
                    pending.append((busy_until, result))
            q = tank.arm.q
            while pending and pending[0][0] <= t:
                cell.perceive(pending.popleft()[1], t, q)
            cmd = cell.step(t, q, tank.gripper.width)
            if self.live is not None:
                self._show(t, self.robot.base_T_tcp(q), cmd.controller)
            while self.events:
                e = self.events.popleft()
                referee.on_event(e.kind, e.time_s, e.data)
            tank.gripper.command_width(cmd.gripper_width_m)   # as the robot process does
            tank.arm.command(cmd.q, cmd.qd)
            tank.step(decimation)
            referee.after_step()
        bar.close()
        result = referee.finish(time.perf_counter() - wall)
        if self.video is not None:
            self.video.close()
        if self.live is not None:
            self.live.close()
        tank.close()
        return result

    def _show(self, t: float, base_T_tcp: np.ndarray, out) -> None:
        tracking = out.target is not None
        self.live.controller(t, out.state.value, base_T_tcp[:3, 3],
                             out.target[:3, 3] if tracking else None,
                             out.prediction.position if tracking and out.prediction is not None else None,
                             out.goal.base_T_tcp[:3, 3] if tracking else None)

    def _film(self, frame, result) -> None:
        cam_T_base = np.linalg.inv(frame.base_T_cam)
        target = self.controller.target
        tracked = None if target is None else cam_T_base[:3, :3] @ target[:3, 3] + cam_T_base[:3, 3]
        self.video.add(self.tank.data, frame.rgb, frame.K, result.grasps.translations, tracked)


def success_ci95(successes: int, trials: int) -> list[float] | None:
    """Wilson 95% interval of a success rate ([low, high]; None without trials): 36 attempts
    leave about +-16 points, so two runs compare only where their intervals say so."""
    if trials == 0:
        return None
    ci = binomtest(successes, trials).proportion_ci(confidence_level=0.95, method="wilson")
    return [float(ci.low), float(ci.high)]


def estimate_error_summary(episodes: list[dict]) -> dict:
    """Median and p90 of the absolute estimate errors over every attempt (`Referee`): at line
    18 (centre along / across the body, yaw, speed, the frame's age) and at contact."""
    out = {}
    for when in ("at_trigger", "at_contact"):
        rows = [r for e in episodes for r in e.get("estimate_errors", {}).get(when, [])]
        keys = sorted({k for r in rows for k in r})
        out[when] = {k: {"p50": float(np.median(v)), "p90": float(np.percentile(v, 90))}
                     for k in keys if (v := [abs(r[k]) for r in rows if k in r])}
        out[when]["attempts"] = len(rows)
    return out


def aggregate(episodes: list[dict], settings: dict) -> dict:
    attempts = sum(e["attempts"] for e in episodes)
    catches = sum(e["catches"] for e in episodes)
    fish = sum(e["fish"] for e in episodes)
    caught = sum(e["fish_caught"] for e in episodes)
    ttg = [t for e in episodes for t in e["time_to_grasp_s"]]
    hunt = [t for e in episodes for t in e.get("hunt_time_s", [])]
    failures = {c: sum(e["failures"].get(c, 0) for e in episodes) for c in FAILURE_CAUSES}
    sim_s = sum(e["sim_s"] for e in episodes)
    return {
        "episodes": len(episodes), "attempts": attempts, "catches": catches,
        "attempt_success_rate": catches / attempts if attempts else 0.0,
        "attempt_success_rate_ci95": success_ci95(catches, attempts),
        "object_success_rate": caught / fish if fish else 0.0,
        # An episode ends when its tank is empty: a quicker cell catches more per minute.
        "fish_per_min": 60.0 * caught / sim_s if sim_s > 0 else 0.0,
        "aborted_descents": failures["descent_aborted"],
        "time_to_grasp_s_median": float(np.median(ttg)) if ttg else None,
        "time_to_grasp_s_p90": float(np.percentile(ttg, 90)) if ttg else None,
        "hunt_time_s_median": float(np.median(hunt)) if hunt else None,
        "attempts_per_catch": attempts / catches if catches else None,
        "failures": failures,
        "lost_tracks": sum(e["lost_tracks"] for e in episodes),
        "trigger_error": estimate_error_summary(episodes),
        "realtime_factor": sim_s / max(sum(e["wall_s"] for e in episodes), 1e-9),
        "per_episode": episodes,
        **settings,
    }


def run_catch(cfg: CellConfig, episodes: int, seed: int, time_limit_s: float,
              out_dir: Path | None = None, report_dir: Path | None = None,
              video: Path | None = None, rerun: str | None = None) -> dict:
    """Run seeded episodes; save each one's config so that --replay reruns it; with report_dir
    write an HTML report there."""
    c = cfg.controller
    settings = {"seed": seed, "fish": cfg.sim.fish.count, "speed_scale": cfg.sim.fish.speed_scale,
                "friction": cfg.sim.fish.friction, "perception": c.perception,
                "tracker": c.tracker, "predictor": c.predictor, "time_limit_s": time_limit_s}
    results, runs, compute_ms, no_grasp = [], [], [], 0
    for k in range(episodes):
        ep_seed = seed + k
        if out_dir is not None:
            out_dir.mkdir(parents=True, exist_ok=True)
            (out_dir / f"episode_{k:03d}.json").write_text(json.dumps(
                {"seed": ep_seed, "time_limit_s": time_limit_s, "cell": cfg.model_dump()}, indent=1))
        film = None if video is None else \
            video if episodes == 1 else video.with_name(f"{video.stem}_{k:03d}{video.suffix}")
        live = None if rerun is None or rerun == "spawn" or episodes == 1 else \
            str(Path(rerun).with_name(f"{Path(rerun).stem}_{k:03d}{Path(rerun).suffix}"))
        episode = CatchEpisode(cfg, ep_seed, time_limit_s, video=film,
                               rerun=rerun if live is None else live)
        run = episode.run()
        runs.append(run)
        compute_ms += [1e3 * c for c in episode.compute_s]
        no_grasp += getattr(episode.perception, "no_grasp_frames", 0)
        ep = run.summary()
        results.append(ep)
        progress(f"episode {k + 1}/{episodes} (seed {ep_seed}): caught {ep['fish_caught']}/{ep['fish']} "
                 f"fish, {ep['catches']}/{ep['attempts']} attempts, {ep['sim_s']:.0f} s simulated "
                 f"in {ep['wall_s']:.0f} s")
    summary = aggregate(results, settings)
    # The harness waits perception_latency_s per frame; this is what perception took here.
    summary["perception_compute_ms_median"] = float(np.median(compute_ms)) if compute_ms else None
    summary["perception_latency_s"] = c.perception_latency_s
    summary["no_grasp_frames"] = no_grasp   # frames with something in view and no grasp out
    if compute_ms and np.median(compute_ms) > 1e3 * c.perception_latency_s:
        progress(f"note: perception took {np.median(compute_ms):.0f} ms a frame (median) on this "
                 f"machine, more than the {1e3 * c.perception_latency_s:.0f} ms latency simulated")
    if report_dir is not None:
        from dyngrasp.eval.report import write_catch_report

        progress(f"report: {write_catch_report(report_dir, summary, runs)}")
    return summary


def replay(path: Path) -> dict:
    """Rerun one saved episode from its config file."""
    d = json.loads(Path(path).read_text())
    cfg = parse_config(d["cell"], source=str(path))
    return run_catch(cfg, 1, int(d["seed"]), float(d["time_limit_s"]))
