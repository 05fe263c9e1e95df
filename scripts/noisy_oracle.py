"""The oracle with a camera's errors put back, one at a time: which of them costs the catches
(evaluation only: it reads ground truth).

    .venv/bin/python scripts/noisy_oracle.py [--along-cm 3] [--across-cm 2] [--yaw-deg 2]
        [--compute-s 0.134] [--camera-filter] [--fish 3] [--seeds 0 1 2 3 4 5]
        [--time-limit 30] [--json]

Each frame, each oracle grasp moves by white noise along its fish's body, across it and in
yaw (standard deviations); --compute-s sets perception's time per frame (the frame rate and
the latency); --camera-filter gives the oracle the camera perceptions' Kalman settings.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import numpy as np

from dyngrasp.config import CellConfig
from dyngrasp.eval.catch import CatchEpisode, aggregate
from dyngrasp.presets import with_overrides
from dyngrasp.geometry import inv_T, rot_z
from dyngrasp.grasp import GraspGroup


def noisy(perception, rng: np.random.Generator, along_m: float, across_m: float, yaw_rad: float,
          compute_s: float):
    detect = perception.detect

    def detect_noisy(frame):
        r = detect(frame)
        g = r.grasps_in_base()
        if len(g):
            poses = g.poses()
            n = len(g)
            R = poses[:, :3, :3]
            # Oracle grasps: column 1 is across the fish, column 2 along its heading.
            poses[:, :3, 3] += R[:, :, 2] * rng.normal(0, along_m, (n, 1)) \
                + R[:, :, 1] * rng.normal(0, across_m, (n, 1))
            for k, dyaw in enumerate(rng.normal(0, yaw_rad, n)):
                poses[k, :3, :3] = rot_z(dyaw) @ poses[k, :3, :3]
            g = GraspGroup.from_poses(poses, g.scores, g.widths, g.depths, object_ids=g.object_ids)
            r = replace(r, grasps=g.transform(inv_T(r.base_T_cam)))
        return replace(r, compute_s=max(r.compute_s, compute_s))

    perception.detect = detect_noisy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--along-cm", type=float, default=0.0)
    ap.add_argument("--across-cm", type=float, default=0.0)
    ap.add_argument("--yaw-deg", type=float, default=0.0)
    ap.add_argument("--compute-s", type=float, default=0.0)
    ap.add_argument("--camera-filter", action="store_true")
    ap.add_argument("--fish", type=int, default=3)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5])
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cfg = with_overrides(CellConfig(), count=args.fish, perception="oracle")
    if args.camera_filter:
        cfg = cfg.model_copy(update={"controller": cfg.controller.model_copy(
            update={"kalman": CellConfig().controller.kalman})})
    episodes = []
    for seed in args.seeds:
        episode = CatchEpisode(cfg, seed, args.time_limit)
        noisy(episode.perception, np.random.default_rng(seed), args.along_cm / 100,
              args.across_cm / 100, np.radians(args.yaw_deg), args.compute_s)
        ep = episode.run().summary()
        episodes.append(ep)
        print(f"seed {seed}: {ep['catches']}/{ep['attempts']} attempts, "
              f"{ep['fish_caught']}/{ep['fish']} fish", flush=True)
    s = aggregate(episodes, {k: v for k, v in vars(args).items() if k != "json"})
    print(f"{s['catches']}/{s['attempts']} attempts ({s['attempt_success_rate']:.1%}), "
          f"failures {s['failures']}")
    if args.json:
        s.pop("per_episode")
        print(json.dumps(s))


if __name__ == "__main__":
    main()
