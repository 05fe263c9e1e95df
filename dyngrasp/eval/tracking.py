"""`dyngrasp eval tracking`: trackers on the same learned perception over seeded sequences of
swimming fish: approaches (the gripper going down over the school) and two identical fish
crossing close under the camera.

Each tracker runs inside Algorithm 1's own controller (told the TCP is a metre higher than it
is, so it never triggers; the sequence moves the arm): the track starts on the best grasp and
continues through `Tracker.select` with the predictor's expected position, as in a catch.
Truth scores it (never shown to the trackers):

- accuracy: of the frames a tracker picked a grasp, the share on the fish the track started on
  and within `tolerance` of the starting grasp, in that fish's frame (same_fish: on that fish);
- switches: a picked grasp on another fish (or none) than the frame before, per minute;
- track length: track start to lost (or the sequence's end), mean in seconds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from dyngrasp.config import CellConfig
from dyngrasp.control.algorithm1 import DynamicGraspController, Event, State
from dyngrasp.cell import make_controller
from dyngrasp.presets import with_overrides
from dyngrasp.eval.fish_sequences import SequenceSpec, fish_of, fish_sequence, fish_T_points
from dyngrasp.geometry import inv_T, rotation_angle, rot_x
from dyngrasp.perception.frame_perception import FramePerception
from robots.model import RobotModel

TRACKERS = ("association", "association+gating", "nearest")
APPROACH_END_M = 0.05
NO_TRIGGER_M = 1.0
TOLERANCE_M = 0.03
TOLERANCE_DEG = 45.0


@dataclass
class TrackerScore:
    picked: int = 0
    correct: int = 0
    same_fish: int = 0
    switches: int = 0
    crossing_switches: int = 0
    crossing_picked: int = 0
    crossing_correct: int = 0
    track_lengths: list[float] = field(default_factory=list)

    def summary(self, minutes: float, crossing_minutes: float) -> dict:
        return {"accuracy": self.correct / self.picked if self.picked else 0.0,
                "same_fish": self.same_fish / self.picked if self.picked else 0.0,
                "switches_per_min": self.switches / minutes if minutes else 0.0,
                "mean_track_length_s": float(np.mean(self.track_lengths)) if self.track_lengths else 0.0,
                "crossing_accuracy": self.crossing_correct / self.crossing_picked if self.crossing_picked else 0.0,
                "crossing_switches_per_min": self.crossing_switches / crossing_minutes if crossing_minutes else 0.0,
                "picked_frames": self.picked, "switches": self.switches,
                "tracks": len(self.track_lengths)}


def _cell_for(cfg: CellConfig, tracker: str) -> CellConfig:
    name = "association" if tracker.startswith("association") else tracker
    cell = with_overrides(cfg, perception="learned", tracker=name)
    assoc = cell.controller.association.model_copy(update={"gate": tracker == "association+gating"})
    return cell.model_copy(update={"controller": cell.controller.model_copy(update={"association": assoc})})


class _Scorer:
    """One tracker's controller on one sequence, scored frame by frame."""

    def __init__(self, cell: CellConfig, robot: RobotModel, score: TrackerScore, crossing: bool):
        self.events: list[Event] = []
        self.ctrl: DynamicGraspController = make_controller(cell, robot, self.events.append)
        self.score, self.crossing = score, crossing
        self.started_s: float | None = None
        self.start_fish, self.start_pose, self.prev_fish = -1, np.eye(4), None

    def frame(self, result, fish, base_T_tcp: np.ndarray) -> None:
        stamp = result.stamp_ns * 1e-9
        c = self.ctrl
        c.on_perception(result, stamp, base_T_tcp)
        for e in self.events:
            if e.kind == "lost" and self.started_s is not None:
                self.score.track_lengths.append(e.time_s - self.started_s)
                self.started_s = None
        self.events.clear()
        if c.state is not State.TRACKING or c.track.last_seen_s != stamp:
            return
        fid = int(fish_of(c.target[None, :3, 3], fish)[0])
        pose = fish_T_points(c.target[None], np.array([fid]), fish)[0]
        if c.track.started_s == stamp:   # a new track
            self.started_s, self.start_fish, self.start_pose, self.prev_fish = stamp, fid, pose, fid
        ok = fid >= 0 and fid == self.start_fish and _near(pose, self.start_pose)
        s = self.score
        s.picked += 1
        s.correct += ok
        s.same_fish += fid >= 0 and fid == self.start_fish
        switched = fid != self.prev_fish
        s.switches += switched
        if self.crossing:
            s.crossing_picked += 1
            s.crossing_correct += ok
            s.crossing_switches += switched
        self.prev_fish = fid

    def end(self, now_s: float) -> None:
        if self.started_s is not None:
            self.score.track_lengths.append(now_s - self.started_s)


def _near(a: np.ndarray, b: np.ndarray) -> bool:
    """Within the tolerance in the fish frame; a half turn about the approach is the same grasp."""
    if np.linalg.norm(a[:3, 3] - b[:3, 3]) > TOLERANCE_M:
        return False
    turn = min(rotation_angle(a[:3, :3], b[:3, :3]), rotation_angle(a[:3, :3], b[:3, :3] @ rot_x(np.pi)))
    return turn <= np.radians(TOLERANCE_DEG)


def run_tracking(cfg: CellConfig, sequences: int, seed: int, duration_s: float,
                 trackers: tuple[str, ...] = TRACKERS, progress: bool = True) -> dict:
    """Every tracker on the same perception results of `sequences` sequences (odd ones
    crossing); sequence k uses seed * 1000 + k."""
    robot = RobotModel(cfg.robot)
    perception = FramePerception(cfg.perception, cfg.robot.camera, robot.tcp_T_cam, seed=seed,
                                 detector="learned")
    cells = {t: _cell_for(cfg, t) for t in trackers}
    scores = {t: TrackerScore() for t in trackers}
    assoc_ms, frames, minutes, crossing_minutes = [], 0, 0.0, 0.0
    t0 = time.perf_counter()
    bar = tqdm(total=sequences, desc="tracking sequences", unit="seq", disable=not progress)
    for k in range(sequences):
        crossing = bool(k % 2)
        # The others: an approach, the gripper going down from 30 to 5 cm above the water.
        spec = SequenceSpec(seed * 1000 + k, crossing=crossing, duration_s=duration_s,
                            end_height_m=None if crossing else APPROACH_END_M,
                            others_idle=crossing)
        scorers = {t: _Scorer(cells[t], robot, scores[t], spec.crossing) for t in trackers}
        stamp = 0.0
        for sf in fish_sequence(cfg, spec):
            result = perception.detect(sf.frame)
            assoc_ms.append(perception.detector.last_timing_ms.get("association", 0.0))
            base_T_tcp = sf.frame.base_T_cam @ inv_T(robot.tcp_T_cam)
            base_T_tcp[2, 3] += NO_TRIGGER_M   # the controller never sees the TCP near a grasp
            for s in scorers.values():
                s.frame(result, sf.fish, base_T_tcp)
            stamp, frames = result.stamp_ns * 1e-9, frames + 1
        for s in scorers.values():
            s.end(stamp)
        minutes += spec.duration_s / 60
        crossing_minutes += spec.duration_s / 60 if spec.crossing else 0.0
        bar.update(1)
    bar.close()
    out = {t: scores[t].summary(minutes, crossing_minutes) for t in trackers}
    nearest = out.get("nearest", {}).get("crossing_switches_per_min")
    return {"trackers": out, "sequences": sequences, "seed": seed, "duration_s": duration_s,
            "frames": frames, "association_ms_median": float(np.median(assoc_ms)) if assoc_ms else 0.0,
            "association_ms_p95": float(np.percentile(assoc_ms, 95)) if assoc_ms else 0.0,
            "crossing_switch_ratio_vs_nearest": {
                t: (out[t]["crossing_switches_per_min"] / nearest if nearest else None)
                for t in trackers if t != "nearest"},
            "tolerance": {"translation_m": TOLERANCE_M, "rotation_deg": TOLERANCE_DEG},
            "wall_s": time.perf_counter() - t0}
