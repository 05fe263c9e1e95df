"""The `dyngrasp` command line."""

from __future__ import annotations

import argparse
import sys

from dyngrasp.config import load_config
from dyngrasp.exceptions import DyngraspError

EPILOG = """examples:
  dyngrasp bench motion --json
  dyngrasp demo --seed 3
"""


def _bench_motion(args: argparse.Namespace) -> int:
    from dyngrasp.eval import bench_motion
    from dyngrasp.eval.reporting import emit

    cfg = load_config(args.config)
    result = bench_motion.run(cfg, ticks=args.ticks, ik_targets=args.ik_targets,
                              track_s=args.track_s, rtf_s=args.rtf_s, seed=args.seed)
    emit(result, args.json, "dyngrasp bench motion")
    return 0


def _bench_perception(args: argparse.Namespace) -> int:
    from dyngrasp.eval import bench_perception
    from dyngrasp.eval.reporting import emit

    result = bench_perception.run(load_config(args.config), args.detector, args.frames, args.seed)
    emit(result, args.json, "dyngrasp bench perception")
    return 0


def _eval_catch(args: argparse.Namespace) -> int:
    from pathlib import Path

    from dyngrasp.eval import catch
    from dyngrasp.eval.reporting import emit

    if args.replay:
        result = catch.replay(Path(args.replay))
    else:
        cfg = catch.with_overrides(load_config(args.config), count=args.fish,
                                   speed_scale=args.speed_scale, friction=args.friction,
                                   perception=args.perception, tracker=args.tracker,
                                   predictor=args.predictor)
        out = Path(args.out) if args.out else None
        result = catch.run_catch(cfg, args.episodes, args.seed, args.time_limit, out)
    if not args.json:
        result = {k: v for k, v in result.items() if k != "per_episode"}
    emit(result, args.json, "dyngrasp eval catch")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from dyngrasp.demo import run_demo

    return run_demo(load_config(args.config), seed=args.seed, duration_s=args.duration,
                    fish=args.fish)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dyngrasp", description=__doc__, epilog=EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)

    bench = sub.add_parser("bench", help="speed and quality benchmarks")
    bench_sub = bench.add_subparsers(dest="bench", required=True)
    motion = bench_sub.add_parser(
        "motion", help="servo tick, IK, tracking error, limit violations, sim real-time factor",
        epilog="example:\n  dyngrasp bench motion --json --ticks 20000",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    motion.add_argument("--config", help="cell config YAML (defaults: the paper's numbers)")
    motion.add_argument("--json", action="store_true", help="print one JSON object last")
    motion.add_argument("--seed", type=int, default=0)
    motion.add_argument("--ticks", type=int, default=10_000, help="servo ticks to time")
    motion.add_argument("--ik-targets", type=int, default=500)
    motion.add_argument("--track-s", type=float, default=12.0, help="simulated seconds of tracking")
    motion.add_argument("--rtf-s", type=float, default=10.0, help="simulated seconds for the RTF")
    motion.set_defaults(func=_bench_motion)
    perc = bench_sub.add_parser(
        "perception", help="ms per frame and per stage of the grasp detector on tank frames",
        epilog="example:\n  dyngrasp bench perception --detector analytic --json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    perc.add_argument("--config", help="cell config YAML")
    perc.add_argument("--detector", choices=["analytic"], default="analytic")
    perc.add_argument("--frames", type=int, default=60)
    perc.add_argument("--seed", type=int, default=0)
    perc.add_argument("--json", action="store_true", help="print one JSON object last")
    perc.set_defaults(func=_bench_perception)

    ev = sub.add_parser("eval", help="evaluation harnesses")
    ev_sub = ev.add_subparsers(dest="eval", required=True)
    c = ev_sub.add_parser(
        "catch", help="the paper's fish-catching protocol in the simulated tank",
        epilog="examples:\n  dyngrasp eval catch --episodes 5 --seed 0 --fish 8 --json\n"
               "  dyngrasp eval catch --predictor momentum --speed-scale 1.5\n"
               "  dyngrasp eval catch --replay runs/catch/episode_000.json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    c.add_argument("--config", help="cell config YAML")
    c.add_argument("--episodes", type=int, default=5)
    c.add_argument("--seed", type=int, default=0, help="episode k uses seed + k")
    c.add_argument("--fish", type=int, default=None, help="fish in the tank (config: 8)")
    c.add_argument("--speed-scale", type=float, default=None)
    c.add_argument("--friction", type=float, default=None)
    c.add_argument("--perception", choices=["oracle", "analytic", "learned"], default=None)
    c.add_argument("--tracker", choices=["nearest", "association"], default=None)
    c.add_argument("--predictor", choices=["momentum", "kalman"], default=None)
    c.add_argument("--time-limit", type=float, default=180.0, help="simulated seconds per episode")
    c.add_argument("--out", default="runs/catch", help="where each episode's config is saved")
    c.add_argument("--replay", help="rerun one saved episode config")
    c.add_argument("--json", action="store_true", help="print one JSON object last")
    c.set_defaults(func=_eval_catch)

    demo = sub.add_parser("demo", help="the main job: fish catching in the simulated cell",
                          epilog="example:\n  dyngrasp demo --seed 3",
                          formatter_class=argparse.RawDescriptionHelpFormatter)
    demo.add_argument("--config")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--duration", type=float, default=60.0, help="simulated seconds at most")
    demo.add_argument("--fish", type=int, default=3, help="fish in the tank")
    demo.set_defaults(func=_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except DyngraspError as err:
        print(f"dyngrasp: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
