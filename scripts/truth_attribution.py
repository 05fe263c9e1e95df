"""Evaluation only: how much of the product path's misses its measurement of the target explains.
Catch episodes run as `dyngrasp eval catch` runs them, except that each frame's measurement of
the tracked object (`control/target_estimate.py`: its centre, axis yaw and, where it is
measured, its speed along that axis) has the parts named by
--truth replaced by the truth of the nearest fish at the frame's capture. Everything else is the
product's: the learned perception and its grasps, association, the camera filter, the strategy.

    .venv/bin/python scripts/truth_attribution.py --truth centre,yaw --seed 0 --episodes 20 --json
        [--fish 4] [--time-limit 40] [--config C] [--speed-noise S]

--truth takes any of `centre` (x, y), `along` (the centre moved along the fish's axis only),
`yaw`, `speed` (on the frames that measure one: both segments' ends seen) and `speed_all` (on
every frame, along the measured axis where the frame measures none). --speed-noise adds Gaussian
noise of that sigma (m/s, seeded) to a true speed. Prints a line per episode on stderr; with
--json the last stdout line is the summary `eval catch` prints, with the parts replaced.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from dyngrasp.config import load_config
from dyngrasp.control.target_estimate import ObjectMeasurement
from dyngrasp.eval.catch import CatchEpisode, aggregate
from dyngrasp.output import jsonable, progress
from dyngrasp.presets import with_overrides

PARTS = ("centre", "along", "yaw", "speed", "speed_all")
NEAREST_M = 0.05   # a measurement farther than this from every fish is left as it is


def with_truth(episode: CatchEpisode, parts: set[str], speed_noise_mps: float = 0.0) -> None:
    """Replace `parts` of the episode controller's object measurements by the truth."""
    rng = np.random.default_rng(episode.seed)
    tank, estimator = episode.tank, episode.controller.track.estimator
    at_capture: dict[float, list] = {}   # capture time (s) -> each fish's (world_T_fish, velocity)
    capture, measure = tank.capture, estimator.measure

    def capture_with_truth():
        frame = capture()
        at_capture[tank.time_s] = [(f.world_T_fish.copy(), f.velocity.copy()) for f in tank.truth.fish()]
        return frame

    def measure_with_truth(grasps, idx, objects, stamp_s, *args, **kwargs):
        m = measure(grasps, idx, objects, stamp_s, *args, **kwargs)
        fish = at_capture[min(at_capture, key=lambda t: abs(t - stamp_s))]
        k = int(np.argmin([np.linalg.norm(T[:2, 3] - m.centre[:2]) for T, _ in fish]))
        T, velocity = fish[k]
        if np.linalg.norm(T[:2, 3] - m.centre[:2]) > NEAREST_M:
            return m
        axis = T[:2, 0] / np.linalg.norm(T[:2, 0])
        centre, yaw, speed = m.centre.copy(), m.yaw, m.speed
        if "centre" in parts:
            centre[:2] = T[:2, 3]
        elif "along" in parts:
            centre[:2] += ((T[:2, 3] - centre[:2]) @ axis) * axis
        if "yaw" in parts:
            yaw = float(np.arctan2(axis[1], axis[0]))
        if "speed_all" in parts and speed is None:
            speed = (0.0, np.array([np.cos(m.yaw), np.sin(m.yaw)]))
        if ("speed" in parts or "speed_all" in parts) and speed is not None:
            noise = float(rng.normal(0.0, speed_noise_mps)) if speed_noise_mps else 0.0
            speed = (float(velocity[:2] @ speed[1]) + noise, speed[1])
        return ObjectMeasurement(centre, yaw, speed)

    tank.capture = capture_with_truth
    estimator.measure = measure_with_truth


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--truth", required=True, help=f"comma-separated, of {', '.join(PARTS)}")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--fish", type=int, default=4)
    ap.add_argument("--time-limit", type=float, default=40.0)
    ap.add_argument("--config", default=None, help="a cell YAML (default: the cell's defaults)")
    ap.add_argument("--speed-noise", type=float, default=0.0, help="sigma (m/s) added to a true speed")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    parts = set(filter(None, args.truth.split(",")))
    if not parts or parts - set(PARTS):
        ap.error(f"--truth: choose among {', '.join(PARTS)} (got {args.truth!r})")
    if args.speed_noise < 0 or (args.speed_noise and not parts & {"speed", "speed_all"}):
        ap.error("--speed-noise: a sigma >= 0 (m/s), with --truth speed or speed_all")
    cfg = with_overrides(load_config(args.config), count=args.fish)
    episodes = []
    for k in range(args.episodes):
        ep = CatchEpisode(cfg, args.seed + k, args.time_limit)
        with_truth(ep, parts, args.speed_noise)
        result = ep.run().summary()
        episodes.append(result)
        progress(f"seed {args.seed + k}: {result['catches']}/{result['attempts']} attempts caught, "
                 f"{result['failures']['poor_grasp_pushed']} pushed")
    summary = aggregate(episodes, {"seed": args.seed, "fish": args.fish, "time_limit_s": args.time_limit,
                                   "truth": sorted(parts), "speed_noise_mps": args.speed_noise,
                                   "config": args.config})
    print(f"{summary['catches']}/{summary['attempts']} attempts caught "
          f"({100 * summary['attempt_success_rate']:.1f}%), {summary['failures']['poor_grasp_pushed']} pushed")
    if args.json:
        print(json.dumps(summary, default=jsonable))


if __name__ == "__main__":
    sys.exit(main())
