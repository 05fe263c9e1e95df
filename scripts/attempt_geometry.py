"""Where the fish was, in the TCP frame, when each attempt triggered and when the fingers began
to close: what a failure cause alone does not say (evaluation only: it reads ground truth).

    .venv/bin/python scripts/attempt_geometry.py [--perception analytic] [--fish 3]
        [--tracker nearest] [--seeds 0 1 2 3] [--time-limit 30] [--json]

Per attempt: the fish centre in the TCP frame (x along the jaw, y the closing axis, z the
approach, cm), the fish's long axis against the TCP's x (deg, modulo a half turn), its speed
and how far it was ahead of the TCP along its motion (cm, > 0: the TCP lags), and how far
the nearest other fish was (cm, "nb").
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from dyngrasp.config import CellConfig
from dyngrasp.eval.catch import CatchEpisode
from dyngrasp.presets import with_overrides


def fish_in_tcp(episode: CatchEpisode, fish_id: int) -> dict:
    tank = episode.tank
    site = tank.data.site("tcp")
    world_T_tcp = np.eye(4)
    world_T_tcp[:3, :3] = site.xmat.reshape(3, 3)
    world_T_tcp[:3, 3] = site.xpos
    fish = tank.truth.fish()[fish_id]
    p = np.linalg.inv(world_T_tcp) @ fish.world_T_fish[:, 3]
    fx, tx = fish.world_T_fish[:3, 0], world_T_tcp[:3, 0]
    yaw = (np.degrees(np.arctan2(fx[1], fx[0]) - np.arctan2(tx[1], tx[0])) + 90) % 180 - 90
    v = fish.velocity[:2]
    speed = float(np.linalg.norm(v))
    heading = v / speed if speed > 0.02 else fish.world_T_fish[:2, 0]
    ahead = float((fish.world_T_fish[:2, 3] - site.xpos[:2]) @ heading)
    others = [np.linalg.norm(f.world_T_fish[:2, 3] - fish.world_T_fish[:2, 3])
              for f in tank.truth.fish() if f.fish_id != fish_id]
    return {"t_s": tank.time_s, "xyz_cm": (p[:3] * 100).round(1).tolist(), "yaw_deg": round(float(yaw), 1),
            "speed_cm_s": round(speed * 100, 1), "ahead_cm": round(ahead * 100, 1),
            "neighbour_cm": round(100 * float(min(others)), 1) if others else None}


def run(cfg: CellConfig, seed: int, time_limit_s: float) -> list[dict]:
    episode = CatchEpisode(cfg, seed, time_limit_s)
    referee, gripper = episode.referee, episode.tank.gripper
    seen: dict[int, dict] = {}

    on_event = referee.on_event

    def watch_event(kind, time_s, data):
        on_event(kind, time_s, data)
        if kind == "attempt_started":
            a = referee.attempt
            seen[id(a)] = {"trigger": fish_in_tcp(episode, a.fish)}

    close = gripper.close

    def watch_close():
        a = referee.attempt
        if a is not None and "close" not in seen.get(id(a), {"close": 1}):
            seen[id(a)]["close"] = fish_in_tcp(episode, a.fish)
        close()

    referee.on_event, gripper.close = watch_event, watch_close
    result = episode.run()
    return [{"seed": seed, "caught": a.caught, "cause": a.cause, **seen.get(id(a), {})}
            for a in result.attempts]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--perception", default="analytic", choices=("oracle", "analytic", "learned"))
    ap.add_argument("--tracker", default="nearest", choices=("nearest", "association"))
    ap.add_argument("--fish", type=int, default=3)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cfg = with_overrides(CellConfig(), count=args.fish, perception=args.perception, tracker=args.tracker)
    rows = [r for s in args.seeds for r in run(cfg, s, args.time_limit)]
    for r in rows:
        parts = [f"seed {r['seed']}", "CAUGHT" if r["caught"] else f"{r['cause']:<21}"]
        for when in ("trigger", "close"):
            g = r.get(when)
            parts.append(f"{when}: -" if g is None else
                         f"{when}: fish ({g['xyz_cm'][0]:5.1f},{g['xyz_cm'][1]:5.1f},{g['xyz_cm'][2]:5.1f}) cm "
                         f"yaw {g['yaw_deg']:6.1f} ahead {g['ahead_cm']:5.1f} "
                         f"nb {g['neighbour_cm'] or 0:4.1f}")
        print(" | ".join(parts))
    closes = [r for r in rows if "close" in r]
    summary = {"attempts": len(rows), "catches": sum(r["caught"] for r in rows)}
    for name, sel in (("all", closes), ("caught", [r for r in closes if r["caught"]])):
        if sel:
            a = np.array([[abs(r["close"]["xyz_cm"][0]), abs(r["close"]["xyz_cm"][1]),
                           abs(r["close"]["yaw_deg"]), r["close"]["ahead_cm"]] for r in sel])
            med = np.median(a, axis=0)
            summary[f"at_close_{name}"] = {"abs_x_cm": med[0], "abs_y_cm": med[1], "abs_yaw_deg": med[2],
                                           "ahead_cm": med[3]}
            print(f"at close ({name}, median of {len(sel)}): |x| {med[0]:.1f} cm, |y| {med[1]:.1f} cm, "
                  f"|yaw| {med[2]:.0f} deg, fish ahead {med[3]:+.1f} cm")
    print(f"{summary['catches']}/{summary['attempts']} attempts caught")
    if args.json:
        print(json.dumps({"perception": args.perception, "fish": args.fish, "seeds": args.seeds,
                          "time_limit_s": args.time_limit, "per_attempt": rows, **summary}))


if __name__ == "__main__":
    main()
