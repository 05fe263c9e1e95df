"""Grasps found on a fish as the gripper comes down over it: what an approach needs from the
geometry module at each height (the wrist camera sees the fish from ~0.1 m at the trigger).

    .venv/bin/python scripts/fish_grasps_by_height.py [--detector learned] [--seeds 6] [--json]

Per height of the TCP above the water: the share of frames with at least one grasp on the
fish under the TCP, and the median count there. Truth only decides which fish a grasp is on.
"""

from __future__ import annotations

import argparse
import json

import dyngrasp  # noqa: F401  (before MuJoCo: it picks MuJoCo's GL backend)
import mujoco
import numpy as np

from dyngrasp.config import CellConfig, parse_config
from dyngrasp.presets import with_overrides
from dyngrasp.eval.fish_sequences import ArmHolder, fish_of
from dyngrasp.perception.factory import make_perception
from robots.model import RobotModel
from sim_fish.tank import FishTank

HEIGHTS_M = (0.05, 0.08, 0.12, 0.16, 0.2, 0.3, 0.45)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--detector", default="learned", choices=("learned", "analytic"))
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--weights", help="geometry weights (default: the config's)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cfg = with_overrides(CellConfig(), perception=args.detector)
    if args.weights:
        d = cfg.model_dump()
        d["perception"]["learned"]["weights"] = args.weights
        d["perception"]["learned"]["association_weights"] = None
        cfg = parse_config(d, source="--weights")
    robot = RobotModel(cfg.robot)
    rows = {h: [] for h in HEIGHTS_M}
    for seed in range(args.seeds):
        tank = FishTank(cfg, seed=seed)
        perception = make_perception(cfg, tank.truth, seed=seed)
        arm = ArmHolder(tank, robot, seed)
        tank.step(1)
        target = tank.truth.fish()[seed % cfg.sim.fish.count]
        xy, yaw = target.world_T_fish[:2, 3], np.arctan2(*target.world_T_fish[1::-1, 0])
        for h in HEIGHTS_M:
            arm.place(xy, h, yaw + np.pi / 2)   # fingers across the body
            mujoco.mj_forward(tank.model, tank.data)
            result = perception.detect(tank.capture())
            gg = result.grasps_in_base()
            on = fish_of(gg.translations, tank.truth.fish()) == target.fish_id
            rows[h].append(int(on.sum()))
        tank.close()
    out = {"detector": args.detector, "seeds": args.seeds, "heights": {
        f"{h:.2f}": {"found_rate": float(np.mean(np.array(r) > 0)), "median_grasps": float(np.median(r))}
        for h, r in rows.items()}}
    for h, v in out["heights"].items():
        print(f"TCP {h} m over the water: grasps on the fish in {v['found_rate']:.0%} of frames, "
              f"median {v['median_grasps']:.0f}")
    if args.json:
        print(json.dumps(out))


if __name__ == "__main__":
    main()
