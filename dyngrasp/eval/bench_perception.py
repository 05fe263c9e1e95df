"""`dyngrasp bench perception`: ms per frame, per stage, on wrist-camera frames of the tank."""

from __future__ import annotations

import numpy as np

from dyngrasp.config import CellConfig
from dyngrasp.output import progress


class _FrameStats:
    """Per-frame figures of a run, and their summary under the benchmark's JSON keys."""

    def __init__(self):
        self.totals, self.grasps, self.points, self.raw, self.candidates = [], [], [], [], []
        self.stages: dict[str, list[float]] = {}

    def add(self, total_ms: float, grasps: int, points: float, raw: float,
            stages_ms: dict[str, float], candidates: int) -> None:
        self.totals.append(total_ms)
        self.candidates.append(candidates)
        self.grasps.append(grasps)
        self.points.append(points)
        self.raw.append(raw)
        for name, ms in stages_ms.items():
            self.stages.setdefault(name, []).append(ms)

    def summary(self) -> dict:
        return {"total_ms_median": float(np.median(self.totals)),
                "total_ms_p95": float(np.percentile(self.totals, 95)),
                "stages_ms": {k: float(np.median(v)) for k, v in self.stages.items()},
                "grasps_per_frame": float(np.mean(self.grasps)),
                "grasps_before_nms_per_frame": float(np.mean(self.candidates)),
                "points_per_frame": float(np.mean(self.points)),
                "raw_points_per_frame": float(np.mean(self.raw))}


def run_bin(cfg: CellConfig, detector: str = "analytic", frames: int = 30, seed: int = 0) -> dict:
    """Frames into bins of 6 held-out objects, from both observing views, each through the
    detector with the bin's calibrated walls (as `eval grasps` runs it)."""
    from dyngrasp.eval.grasps import BinScene
    from dyngrasp.eval.objects import procedural_objects

    stats = _FrameStats()
    scene = None
    for k in range(frames + 1):
        if k % 6 == 0:
            if scene is not None:
                scene.world.close()
            scene = BinScene(cfg, procedural_objects(6, seed * 1000 + k), k, seed, detector)
            scene.settle()
        _, frame = scene.look(k % 2)
        gg = scene.perception.detect(frame)
        if k == 0:
            continue   # warm-up: first-call allocations are not the cost
        st = scene.perception.last_stats
        stats.add(st["total_ms"], len(gg), st["points"], st["raw_points"], st["stages_ms"],
                  scene.perception.detector.detector.last_candidates)
    scene.world.close()
    return {**stats.summary(), "frames": frames, "scene": "bin", "detector": detector, "seed": seed}


def run_sizes(cfg: CellConfig, sizes: list[tuple[int, int]], detector: str = "analytic",
              frames: int = 60, seed: int = 0) -> dict:
    """`run` with the wrist camera at each (width, height); the first size's figures at the
    top level, every size's under `sizes` ("WxH": its summary)."""
    out: dict = {}
    for w, h in sizes:
        progress(f"bench perception: {w}x{h} frames")
        cam = cfg.robot.camera.model_copy(update={"width_px": w, "height_px": h})
        sized = cfg.model_copy(update={"robot": cfg.robot.model_copy(update={"camera": cam})})
        out[f"{w}x{h}"] = run(sized, detector, frames, seed)
    first = out[f"{sizes[0][0]}x{sizes[0][1]}"]
    return {**first, "sizes": {k: {m: v[m] for m in ("total_ms_median", "total_ms_p95", "stages_ms",
                                                      "raw_points_per_frame", "points_per_frame",
                                                      "grasps_per_frame", "no_grasp_frames")}
                               for k, v in out.items()}}


def run(cfg: CellConfig, detector: str = "analytic", frames: int = 60, seed: int = 0) -> dict:
    """Frames from the ready pose over 8 swimming fish (30 Hz), each through the detector."""
    from dyngrasp.perception.frame_perception import FramePerception
    from dyngrasp.perception.postprocess import PostProcessor
    from robots.model import RobotModel
    from sim_fish.tank import FishTank

    tank = FishTank(cfg, seed=seed)
    perception = FramePerception(cfg.perception, cfg.robot.camera, RobotModel(cfg.robot).tcp_T_cam,
                                 seed=seed, detector=detector)
    steps = max(1, int(round(1.0 / (cfg.robot.camera.rate_hz * tank.dt_s))))
    stats, post100 = _FrameStats(), []
    post = PostProcessor(cfg.perception.gripper, cfg.perception.analytic.neighbours)
    rng = np.random.default_rng(seed)
    perception.detect(tank.capture())   # warm-up: first-call allocations are not the cost
    for k in range(frames):
        tank.step(steps)
        result = perception.detect(tank.capture())
        timing = {"cloud": perception.last_stats["cloud_ms"], **perception.detector.last_timing_ms}
        stats.add(result.compute_s * 1e3, len(result.grasps), perception.last_stats["points"],
                  perception.last_stats["raw_points"], timing, perception.detector.last_candidates)
        if len(result.grasps):
            # The paper's post-processing figure is for 100 grasps: time exactly 100 of them.
            hundred = result.grasps[rng.integers(len(result.grasps), size=100)]
            post.keep_mask(hundred, perception.last_cloud)
            post100.append(post.last_timing_ms)
        if (k + 1) % 20 == 0:
            progress(f"frame {k + 1}/{frames}: {np.median(stats.totals):.1f} ms median so far")
    tank.close()
    return {**stats.summary(),
            "no_grasp_frames": perception.no_grasp_frames,
            "postprocess_100_ms_median": float(np.median(post100)) if post100 else None,
            "frames": frames, "scene": "tank", "detector": detector, "seed": seed}
