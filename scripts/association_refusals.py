"""Why association loses tracks in catch episodes: every pick it is asked for while tracking,
and for each it refuses, what the tracked fish offered (evaluation only: it reads ground truth).

    .venv/bin/python scripts/association_refusals.py [--seeds 0 1 2 3] [--fish 8]
        [--time-limit 60] [--config C] [--json]

A refusal is put in the first of these that holds: the prediction it was shown lies more than
5 cm from every fish; no grasp lies within 6 cm of the fish nearest the prediction; no grasp
lies in the gate; the best grasp in the gate is below the similarity floor.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter

import numpy as np

from dyngrasp.config import load_config
from dyngrasp.control.trackers import AssociationTracker
from dyngrasp.eval.catch import CatchEpisode
from dyngrasp.presets import with_overrides

OFF_FISH_M = 0.05    # a prediction this far from every fish is off
ON_FISH_M = 0.06     # a grasp this near a fish's centre is on it


def recorder(episode: CatchEpisode, rows: list[dict]):
    """An observer of the controller that records each association pick with the similarities
    and distances it was chosen from, and the truth of the fish nearest the position it was
    shown."""
    tracker: AssociationTracker = episode.controller.tracker

    def observe(kind: str, d: dict) -> None:
        grasps = d.get("grasps")
        if kind != "associated" or grasps is None or len(grasps) == 0:
            return
        similarity = tracker.last_correspondence
        expected, idx = d["expected"][:3, 3], d["picked"]
        fish = np.array([f.world_T_fish[:3, 3] for f in episode.tank.truth.fish()])
        off = np.linalg.norm(fish[:, :2] - expected[:2], axis=1)
        k = int(np.argmin(off))
        dist = np.linalg.norm(grasps.translations - expected, axis=1)
        on_fish = np.linalg.norm(grasps.translations[:, :2] - fish[k, :2], axis=1) < ON_FISH_M
        in_gate = dist <= tracker.cfg.gate_m
        rows.append({"seed": episode.seed, "t": episode.tank.time_s, "picked": idx is not None,
                     "off_fish_m": float(off[k]), "on_fish": int(on_fish.sum()), "in_gate": int(in_gate.sum()),
                     "similarity_pick": None if idx is None else float(similarity[idx]),
                     "similarity_gate": float(similarity[in_gate].max()) if in_gate.any() else None,
                     "on_fish_similarity": float(similarity[on_fish].max()) if on_fish.any() else None,
                     "on_fish_distance_m": float(dist[on_fish].min()) if on_fish.any() else None})

    return observe


def cause(row: dict, floor: float) -> str:
    if row["off_fish_m"] > OFF_FISH_M:
        return "prediction off every fish"
    if row["on_fish"] == 0:
        return "no grasp on the fish"
    if row["in_gate"] == 0:
        return "none in the gate"
    return "below the floor" if row["similarity_gate"] < floor else "other"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    ap.add_argument("--fish", type=int, default=8)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--config", default=None, help="a cell YAML (default: the cell's defaults)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cfg = with_overrides(load_config(args.config), count=args.fish, perception="learned",
                         tracker="association")
    rows: list[dict] = []
    for seed in args.seeds:
        ep = CatchEpisode(cfg, seed, args.time_limit)
        ep.controller.observers.append(recorder(ep, rows))
        result = ep.run()
        print(f"seed {seed}: {sum(a.caught for a in result.attempts)}/{len(result.attempts)} "
              f"attempts caught, {result.lost_tracks} lost tracks", file=sys.stderr)
    floor = cfg.controller.association.min_similarity
    refused = [r for r in rows if not r["picked"]]
    below = [r for r in refused if cause(r, floor) == "below the floor"]
    summary = {
        "seeds": args.seeds, "calls": len(rows), "refused": len(refused),
        "causes": dict(Counter(cause(r, floor) for r in refused)),
        "pick_similarity_p5_p50": np.percentile([r["similarity_pick"] for r in rows if r["picked"]], [5, 50]).tolist()
        if len(refused) < len(rows) else None,
        "below_floor_fish_similarity_median": float(np.median([r["on_fish_similarity"] for r in below])) if below else None,
        "below_floor_fish_distance_median_m": float(np.median([r["on_fish_distance_m"] for r in below])) if below else None,
    }
    print(f"{summary['refused']} of {summary['calls']} picks refused while tracking: "
          + ", ".join(f"{k} {v}" for k, v in summary["causes"].items()))
    if below:
        print(f"below the floor: the fish's most similar grasp {summary['below_floor_fish_similarity_median']:.2f} "
              f"(median), {100 * summary['below_floor_fish_distance_median_m']:.1f} cm from where it was expected")
    if args.json:
        print(json.dumps(summary))


if __name__ == "__main__":
    main()
