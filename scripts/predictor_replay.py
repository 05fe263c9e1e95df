"""Offline predictor tuning: log every input the controller gives its predictor in catch
episodes, with the tracked fish's truth, then replay Kalman variants on the same inputs and
score their predictions a horizon ahead (evaluation only: it reads ground truth).

    .venv/bin/python scripts/predictor_replay.py log --seeds 0 1 2 --out inputs.json
        [--fish 8] [--time-limit 60] [--config C]
    .venv/bin/python scripts/predictor_replay.py replay inputs.json
        [--variant "speed_noise_mps=null"] [--variant "accel_noise=1.0,position_noise_m=0.02"]
        [--horizon 0.4] [--json]

A variant overrides fields of the camera filter (`controller.kalman`). A catch run takes ten
minutes and its rate moves by +-8 points from run to run; a replay takes seconds. Each
replay line gives, along the fish's motion and across it, how far the predictions are from
where the fish then is. The closed loop does not always follow the replay's ranking
(`docs/history.md`), so a default still changes on catch episodes only.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import yaml

from dyngrasp.config import KalmanConfig, load_config
from dyngrasp.control.predictors import KalmanPredictor
from dyngrasp.eval.catch import CatchEpisode
from dyngrasp.presets import with_overrides


def logger(episode: CatchEpisode, log: list[dict]):
    """An observer of the controller that records each predictor update with the truth of the
    fish nearest the measurement at its stamp."""

    def observe(kind: str, d: dict) -> None:
        if kind != "measured":
            return
        now, stamp_s, position, speed = episode.tank.time_s, d["stamp_s"], d["position"], d["speed"]
        fish = episode.tank.truth.fish()
        at_stamp = [f.world_T_fish[:3, 3] + f.velocity * (stamp_s - now) for f in fish]
        k = int(np.argmin([np.linalg.norm(p[:2] - position[:2]) for p in at_stamp]))
        log.append({
            "track": d["track"], "stamp": stamp_s, "now": now, "position": np.asarray(position).tolist(),
            "yaw": float(d["yaw"]), "speed": None if speed is None else [speed[0], np.asarray(speed[1]).tolist()],
            "state": episode.controller.state.value, "fish": fish[k].fish_id})

    return observe


def log_episodes(args) -> None:
    cfg = with_overrides(load_config(args.config), count=args.fish)
    episodes = []
    for seed in args.seeds:
        ep = CatchEpisode(cfg, seed, args.time_limit)
        inputs: list[dict] = []
        ep.controller.observers.append(logger(ep, inputs))
        result = ep.run()
        episodes.append({"seed": seed, "inputs": inputs, "trace_t": result.trace.t,
                         "trace_fish_xy": result.trace.fish_xy})
        print(f"seed {seed}: {sum(a.caught for a in result.attempts)}/{len(result.attempts)} "
              f"attempts caught, {len(inputs)} predictor inputs", file=sys.stderr)
    Path(args.out).write_text(json.dumps({"kalman": cfg.controller.kalman.model_dump(), "episodes": episodes}))


def score(episodes: list[dict], kalman, horizon_s: float, min_updates: int = 5) -> dict:
    """Along / across errors (m) of predictions horizon_s after each tracking input (from the
    track's min_updates-th on, while it stays on its first fish), against the fish's trace."""
    along, across = [], []
    for ep in episodes:
        t = np.asarray(ep["trace_t"])
        xy = np.asarray(ep["trace_fish_xy"])
        tracks: dict[int, list[dict]] = {}
        for u in ep["inputs"]:
            tracks.setdefault(u["track"], []).append(u)
        for inputs in tracks.values():
            pred = KalmanPredictor(kalman)
            for k, u in enumerate(inputs):
                speed = None if u["speed"] is None else (u["speed"][0], np.asarray(u["speed"][1]))
                pred.update(u["stamp"], np.asarray(u["position"]), u["yaw"], speed)
                if u["fish"] != inputs[0]["fish"]:
                    break
                at = u["now"] + horizon_s
                if k + 1 < min_updates or u["state"] != "tracking" or at > t[-1]:
                    continue
                fish = [np.array([np.interp(s, t, xy[:, u["fish"], i]) for i in (0, 1)]) for s in (at - 0.05, at)]
                motion = fish[1] - fish[0]
                if np.linalg.norm(motion) < 1e-4:
                    continue
                m = motion / np.linalg.norm(motion)
                e = pred.predict(at).position[:2] - fish[1]
                along.append(float(e @ m))
                across.append(float(e @ np.array([-m[1], m[0]])))
    a, c = np.asarray(along), np.asarray(across)
    if len(a) == 0:
        return {"predictions": 0}
    return {"predictions": len(a), "along_median_m": float(np.median(a)),
            "along_abs_median_m": float(np.median(np.abs(a))),
            "along_over_2_5cm": float(np.mean(np.abs(a) > 0.025)),
            "across_abs_median_m": float(np.median(np.abs(c)))}


def parse_variant(text: str) -> dict:
    out = {}
    for item in filter(None, text.split(",")):
        key, _, value = item.partition("=")
        if not _:
            raise SystemExit(f"--variant {text!r}: expected field=value[,field=value]")
        out[key.strip()] = yaml.safe_load(value)
    return out


def replay(args) -> None:
    data = json.loads(Path(args.inputs).read_text())
    variants = {}
    for text in ["", *args.variant]:   # all checked before the first is scored
        try:
            variants[text] = KalmanConfig.model_validate({**data["kalman"], **parse_variant(text)})
        except ValueError as err:
            raise SystemExit(f"--variant {text!r}: {err}") from None
    rows = {}
    for text, kalman in variants.items():
        rows[text or "as logged"] = r = score(data["episodes"], kalman, args.horizon)
        if r["predictions"]:
            print(f"{text or 'as logged':50s} {r['predictions']} predictions, along median "
                  f"{100 * r['along_median_m']:+.2f} cm, |along| median {100 * r['along_abs_median_m']:.2f} cm, "
                  f"> 2.5 cm {100 * r['along_over_2_5cm']:.1f}%, |across| median {100 * r['across_abs_median_m']:.2f} cm")
        else:
            print(f"{text or 'as logged':50s} no predictions to score")
    if args.json:
        print(json.dumps({"horizon_s": args.horizon, "variants": rows}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    lg = sub.add_parser("log", help="run catch episodes and log the predictor's inputs")
    lg.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    lg.add_argument("--fish", type=int, default=8)
    lg.add_argument("--time-limit", type=float, default=60.0)
    lg.add_argument("--config", default=None, help="a cell YAML (default: the cell's defaults)")
    lg.add_argument("--out", required=True)
    rp = sub.add_parser("replay", help="score Kalman variants on logged inputs")
    rp.add_argument("inputs")
    rp.add_argument("--variant", action="append", default=[], help="field=value[,field=value] of controller.kalman")
    rp.add_argument("--horizon", type=float, default=0.4, help="seconds after the input is used (default 0.4)")
    rp.add_argument("--json", action="store_true")
    args = ap.parse_args()
    log_episodes(args) if args.command == "log" else replay(args)


if __name__ == "__main__":
    main()
