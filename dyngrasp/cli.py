"""The `dyngrasp` command line."""

from __future__ import annotations

import argparse
import signal
import sys

from dyngrasp.config import load_config, parse_config
from dyngrasp.exceptions import DyngraspError

EPILOG = """examples:
  dyngrasp demo                      # the cell as three processes over Zenoh
  dyngrasp eval catch --episodes 5 --fish 8 --json
  dyngrasp eval tracking --sequences 8 --json
  dyngrasp status                    # of a running cell
  dyngrasp call controller/cmd/stop
"""


def _bench_motion(args: argparse.Namespace) -> int:
    from dyngrasp.eval import bench_motion
    from dyngrasp.output import emit

    cfg = load_config(args.config)
    result = bench_motion.run(cfg, ticks=args.ticks, ik_targets=args.ik_targets,
                              track_s=args.track_s, rtf_s=args.rtf_s, seed=args.seed)
    emit(result, args.json, "dyngrasp bench motion")
    return 0


def _bench_perception(args: argparse.Namespace) -> int:
    from dyngrasp.eval import bench_perception
    from dyngrasp.output import emit

    cfg = load_config(args.config)
    if args.sizes:
        if args.scene == "bin":
            raise SystemExit("dyngrasp bench perception: --sizes is for the tank's frames")
        try:
            sizes = [tuple(int(v) for v in s.lower().split("x")) for s in args.sizes.split(",")]
            if any(len(s) != 2 for s in sizes):
                raise ValueError
        except ValueError:
            raise SystemExit(f"dyngrasp bench perception: --sizes {args.sizes!r}: "
                             "comma-separated WxH, e.g. 320x240,640x480") from None
        result = bench_perception.run_sizes(cfg, sizes, args.detector, args.frames, args.seed)
    else:
        run = bench_perception.run_bin if args.scene == "bin" else bench_perception.run
        result = run(cfg, args.detector, args.frames, args.seed)
    emit(result, args.json, "dyngrasp bench perception")
    return 0


def _bench_labels(args: argparse.Namespace) -> int:
    from dyngrasp.eval import bench_labels
    from dyngrasp.output import emit

    emit(bench_labels.run(load_config(args.config), args.object, args.seed), args.json,
         "dyngrasp bench labels")
    return 0


def _data_generate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from dyngrasp.config import DataConfig
    from dyngrasp.data.generate import default_data_dir, generate
    from dyngrasp.output import emit

    data = load_config(args.data_config, DataConfig)
    overrides = {k: v for k, v in (("scenes", args.scenes), ("pool_objects", args.pool),
                                   ("views_per_scene", args.views), ("seed", args.seed),
                                   ("label_points", args.label_points),
                                   ("mesh_objects", args.meshes),
                                   ("appearance", args.appearance)) if v is not None}
    data = parse_config({**data.model_dump(), **overrides}, DataConfig, "data generate flags")
    out = Path(args.out) if args.out else default_data_dir()
    manifest = generate(load_config(args.config), data, out, progress=True)
    result = {k: manifest[k] for k in ("scenes", "frames", "points", "size_mb", "label_s", "total_s")}
    emit({**result, "out": str(out)}, args.json, "dyngrasp data generate")
    return 0


def _recipe(args: argparse.Namespace, model, flags: tuple[str, ...], command: str):
    """A `train` command's recipe: its --config file with the flags given (same names as the
    fields) laid over it, validated once."""
    cfg = load_config(args.config, model)
    overrides = {k: getattr(args, k) for k in flags if getattr(args, k) is not None}
    return parse_config({**cfg.model_dump(), **overrides}, model, f"{command} flags")


def _export(args: argparse.Namespace):
    from pathlib import Path

    return Path(args.export) if args.export else None


def _train_geometry(args: argparse.Namespace) -> int:
    from dyngrasp.config import GeometryTrainConfig
    from dyngrasp.learned.train import train
    from dyngrasp.output import emit

    cfg = _recipe(args, GeometryTrainConfig, ("data", "init", "out", "steps"), "train geometry")
    emit(train(cfg, progress=True, export=_export(args)), args.json, "dyngrasp train geometry")
    return 0


def _train_distill(args: argparse.Namespace) -> int:
    from dyngrasp.config import DistillTrainConfig
    from dyngrasp.learned.distill import distill
    from dyngrasp.output import emit

    cfg = _recipe(args, DistillTrainConfig, ("init", "out", "steps"), "train distill")
    emit(distill(cfg, progress=True, export=_export(args)), args.json, "dyngrasp train distill")
    return 0


def _train_soup(args: argparse.Namespace) -> int:
    from pathlib import Path

    from dyngrasp.learned.soup import soup
    from dyngrasp.output import emit

    emit(soup(args.weights, Path(args.export)), args.json, "dyngrasp train soup")
    return 0


def _train_association(args: argparse.Namespace) -> int:
    from dyngrasp.association.train import train
    from dyngrasp.config import AssociationTrainConfig
    from dyngrasp.output import emit

    cfg = _recipe(args, AssociationTrainConfig, ("data", "out", "steps", "fish_sequences"),
                  "train association")
    metrics = train(cfg, load_config(args.cell_config), progress=True, export=_export(args))
    emit(metrics, args.json, "dyngrasp train association")
    return 0


def _eval_tracking(args: argparse.Namespace) -> int:
    from dyngrasp.output import emit
    from dyngrasp.eval.tracking import TRACKERS, run_tracking

    trackers = tuple(args.trackers.split(",")) if args.trackers else TRACKERS
    unknown = [t for t in trackers if t not in TRACKERS]
    if unknown:
        raise DyngraspError(f"--trackers: unknown {unknown}; choose from {', '.join(TRACKERS)}")
    result = run_tracking(load_config(args.config), args.sequences, args.seed, args.duration,
                          trackers)
    emit(result, args.json, "dyngrasp eval tracking")
    return 0


def _bench_service(args: argparse.Namespace) -> int:
    from dyngrasp.eval import bench_service
    from dyngrasp.output import emit

    result = bench_service.run(load_config(args.config), args.duration, args.frames, args.flood_hz,
                               args.seed, args.endpoint)
    emit(result, args.json, "dyngrasp bench service")
    return 0


def _docs_config(args: argparse.Namespace) -> int:
    from dyngrasp.config_reference import render

    sys.stdout.write(render())
    return 0


def _eval_grasps(args: argparse.Namespace) -> int:
    from pathlib import Path

    from dyngrasp.eval.grasps import run_grasps
    from dyngrasp.output import emit, progress
    from dyngrasp.paths import resolve

    config = args.config or resolve("configs/bin_picking.yaml")
    if args.config is None:
        progress("eval grasps: the bin-picking preset, configs/bin_picking.yaml (--config "
                 "configs/cell.yaml: the cell's defaults)")
    result = run_grasps(load_config(config), args.objects, args.scenes, args.seed,
                        args.detector, args.per_scene, args.scale, clear=not args.top1_only,
                        in_water=args.in_water,
                        report_dir=Path(args.report) if args.report else None,
                        protocol=args.protocol, colors=args.colors, rank=args.rank)
    result["config"] = str(config)
    if not args.json:
        result = {k: v for k, v in result.items() if k != "attempt_log"}
    emit(result, args.json, "dyngrasp eval grasps")
    return 0


def _eval_catch(args: argparse.Namespace) -> int:
    from pathlib import Path

    from dyngrasp.eval import catch
    from dyngrasp.output import emit
    from dyngrasp.presets import with_overrides

    if args.replay:
        result = catch.replay(Path(args.replay))
    else:
        cfg = with_overrides(load_config(args.config), count=args.fish,
                             speed_scale=args.speed_scale, friction=args.friction,
                             perception=args.perception, tracker=args.tracker,
                             predictor=args.predictor, strategy=args.strategy)
        out = Path(args.out) if args.out else None
        result = catch.run_catch(cfg, args.episodes, args.seed, args.time_limit, out,
                                 Path(args.report) if args.report else None,
                                 Path(args.video) if args.video else None, args.rerun)
    if not args.json:
        result = {k: v for k, v in result.items() if k != "per_episode"}
    emit(result, args.json, "dyngrasp eval catch")
    return 0


def _cell(args: argparse.Namespace):
    from dyngrasp.presets import with_overrides

    return with_overrides(load_config(args.config), endpoint=getattr(args, "endpoint", None),
                          count=getattr(args, "fish", None),
                          perception=getattr(args, "perception", None),
                          tracker=getattr(args, "tracker", None),
                          predictor=getattr(args, "predictor", None),
                          strategy=getattr(args, "strategy", None))


def _demo(args: argparse.Namespace) -> int:
    from pathlib import Path

    from dyngrasp.output import emit
    from dyngrasp.service.demo import run_demo

    result = run_demo(_cell(args), args.episodes, args.seed, args.time_limit, Path(args.out),
                      realtime=not args.no_realtime, cpu_hogs=args.cpu_hog)
    if not args.json:
        result = {k: v for k, v in result.items() if k != "per_episode"}
    emit(result, args.json, "dyngrasp demo")
    return 0


def _sim(args: argparse.Namespace) -> int:
    from pathlib import Path

    from dyngrasp.service.runner import serve
    from dyngrasp.service.sim_node import SimNode

    cfg = _cell(args)
    if args.no_realtime:
        # A loop that never sleeps must not hold a CPU at real-time priority.
        cpu = cfg.service.cpu.model_copy(update={"realtime_priority": None})
        cfg = cfg.model_copy(update={"service": cfg.service.model_copy(update={"cpu": cpu})})

    def run(node: SimNode):
        if args.wait_for:
            node.wait_for(args.wait_for.split(","), timeout_s=120)
        node.run(args.episodes, args.seed, args.time_limit, Path(args.report) if args.report else None,
                 Path(args.html) if args.html else None)
        return 0

    return serve(cfg, "sim", lambda s: SimNode(cfg, s, realtime=not args.no_realtime, viewer=args.viewer),
                 run, listen=cfg.service.rendezvous == "robot", user="robot")


def _perceive(args: argparse.Namespace) -> int:
    from dyngrasp.service.perceive_node import PerceiveNode
    from dyngrasp.service.runner import serve

    cfg = _cell(args)
    return serve(cfg, "perceive", lambda s: PerceiveNode(cfg, s), lambda n: n.run() or 0)


def _control(args: argparse.Namespace) -> int:
    from dyngrasp.service.control_node import ControlNode
    from dyngrasp.service.runner import serve

    cfg = _cell(args)
    return serve(cfg, "control", lambda s: ControlNode(cfg, s), lambda n: n.run() or 0,
                 listen=cfg.service.rendezvous == "control")


def _router(args: argparse.Namespace) -> int:
    import threading

    import zenoh

    from dyngrasp.output import progress
    from dyngrasp.service.session import router_config

    cfg = _cell(args)
    if cfg.service.auth.users_file is not None:
        raise DyngraspError("router: not with service.auth yet: the access rules match the user of "
                            "the link a message came over, and through a router that is the router")
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    session = zenoh.open(router_config(cfg.service, args.listen, args.connect or []))
    progress(f"router: listening on {', '.join(args.listen)}")
    try:
        stop.wait()
    finally:
        session.close()
    return 0


def _client(args: argparse.Namespace):
    from dyngrasp.service.client import CellClient

    cfg = _cell(args)
    return CellClient(cfg.service, cfg.name, user=args.user, password=args.password)


def _echo(args: argparse.Namespace) -> int:
    from dyngrasp.service.client import describe

    with _client(args) as cell:
        n = 0
        for payload in cell.samples(args.key, args.count, args.timeout):
            print(describe(payload), flush=True)
            n += 1
    if n == 0:
        raise DyngraspError(f"nothing published on {args.key} within {args.timeout} s")
    return 0


def _status(args: argparse.Namespace) -> int:
    import json

    with _client(args) as cell:
        print(json.dumps(cell.status(args.timeout), indent=None if args.json else 1))
    return 0


def _call(args: argparse.Namespace) -> int:
    import json

    payload = json.loads(args.payload) if args.payload else None
    with _client(args) as cell:
        print(json.dumps(cell.call(args.key, payload, args.timeout)))
    return 0


def _run_flags(p: argparse.ArgumentParser) -> None:
    """The flags every `train` command takes beside its recipe's own."""
    p.add_argument("--out", help="run folder (overrides the recipe's)")
    p.add_argument("--steps", type=int)
    p.add_argument("--export", help="write the inference weights here when done")
    p.add_argument("--json", action="store_true", help="print one JSON object last")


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
        "perception", help="ms per frame and per stage of the grasp detector on tank or bin frames",
        epilog="example:\n  dyngrasp bench perception --detector analytic --json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    perc.add_argument("--config", help="cell config YAML")
    perc.add_argument("--detector", choices=["analytic", "learned"], default="analytic")
    perc.add_argument("--frames", type=int, default=60)
    perc.add_argument("--sizes", help="tank frames at each camera size, e.g. "
                                      "320x240,640x480,1280x720 (figures per size under `sizes`)")
    perc.add_argument("--scene", choices=["tank", "bin"], default="tank",
                      help="tank: the wrist view over 8 fish; bin: bins of held-out objects")
    perc.add_argument("--seed", type=int, default=0)
    perc.add_argument("--json", action="store_true", help="print one JSON object last")
    perc.set_defaults(func=_bench_perception)

    lab = bench_sub.add_parser(
        "labels", help="seconds to label one object (points x views x angles x depths)",
        epilog="example:\n  dyngrasp bench labels --object fish --json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    lab.add_argument("--config", help="cell config YAML (perception.labels sets the recipe)")
    lab.add_argument("--object", default="fish", help="procedural kind: box, cylinder, capsule, "
                                                     "ellipsoid, hull, fish")
    lab.add_argument("--seed", type=int, default=0)
    lab.add_argument("--json", action="store_true", help="print one JSON object last")
    lab.set_defaults(func=_bench_labels)

    svc = bench_sub.add_parser(
        "service", help="Zenoh transport overhead, command latency, servo deadline misses (with a flood)",
        epilog="example:\n  dyngrasp bench service --json --duration 10",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    svc.add_argument("--config", help="cell config YAML")
    svc.add_argument("--endpoint", default="tcp/127.0.0.1:7457", help="loopback endpoint for the bench")
    svc.add_argument("--duration", type=float, default=10.0, help="seconds of robot states, each phase")
    svc.add_argument("--frames", type=int, default=30, help="wrist frames through perception")
    svc.add_argument("--flood-hz", type=float, default=1000.0, help="garbage messages per second")
    svc.add_argument("--seed", type=int, default=0)
    svc.add_argument("--json", action="store_true", help="print one JSON object last")
    svc.set_defaults(func=_bench_service)

    data = sub.add_parser("data", help="synthetic training data")
    data_sub = data.add_subparsers(dest="data", required=True)
    gen = data_sub.add_parser(
        "generate", help="bin scenes of training shapes: wrist views, clouds and grasp labels",
        epilog="example:\n  dyngrasp data generate --scenes 60 --out ~/data/geometry --json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    gen.add_argument("--config", help="cell config YAML (camera, noise, gripper, labels)")
    gen.add_argument("--data-config", help="DataConfig YAML (defaults: the documented recipe)")
    gen.add_argument("--out", help="output folder (default: $DYNGRASP_CACHE/data/geometry)")
    gen.add_argument("--scenes", type=int)
    gen.add_argument("--pool", type=int, help="procedural training shapes in the pool")
    gen.add_argument("--meshes", type=int,
                     help="random_urdfs training meshes (000-599) in the pool, beside the shapes")
    gen.add_argument("--appearance", choices=("random", "palette"),
                     help="colours and light drawn per scene (default) or the fixed palette")
    gen.add_argument("--views", type=int, help="views per scene (in adjacent pairs)")
    gen.add_argument("--label-points", type=int, help="labelled surface points per shape")
    gen.add_argument("--seed", type=int)
    gen.add_argument("--json", action="store_true", help="print one JSON object last")
    gen.set_defaults(func=_data_generate)

    tr = sub.add_parser("train", help="train the learned modules (by hand, not in CI)")
    tr_sub = tr.add_subparsers(dest="train", required=True)
    geo = tr_sub.add_parser(
        "geometry", help="the geometry module on `data generate` output; resumes from OUT/last.pt",
        epilog="example:\n  dyngrasp train geometry --config configs/geometry_cpu.yaml "
               "--export weights/geometry_v1.pt",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    geo.add_argument("--config", required=True, help="GeometryTrainConfig YAML (the recipe)")
    geo.add_argument("--data", nargs="+", help="data folder(s) (override the recipe's)")
    geo.add_argument("--init", help="geometry weights to start from (fine-tuning; overrides)")
    _run_flags(geo)
    geo.set_defaults(func=_train_geometry)

    dis = tr_sub.add_parser(
        "distill", help="a geometry module that reads no colours, taught by frozen geometry "
                        "modules on views without labels; resumes from OUT/last.pt",
        epilog="example:\n  dyngrasp train distill --config configs/geometry_v5.yaml "
               "--export weights/geometry_v5.pt",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    dis.add_argument("--config", required=True, help="DistillTrainConfig YAML (teachers and recipe)")
    dis.add_argument("--init", help="geometry weights the student starts from (overrides)")
    _run_flags(dis)
    dis.set_defaults(func=_train_distill)

    sp = tr_sub.add_parser(
        "soup", help="geometry weights averaged parameter by parameter (students of one start)",
        epilog="example:\n  dyngrasp train soup weights/geometry_v5.pt runs/geometry_v6a.pt "
               "--export weights/geometry_v6.pt",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sp.add_argument("weights", nargs="+", help="two or more geometry weights files of one network shape")
    sp.add_argument("--export", required=True, help="where the averaged weights go")
    sp.add_argument("--json", action="store_true", help="print one JSON object last")
    sp.set_defaults(func=_train_soup)

    asc = tr_sub.add_parser(
        "association", help="the temporal association module on the frozen geometry module's "
                            "grasps (static view pairs + swimming fish); resumes from OUT/last.pt",
        epilog="example:\n  dyngrasp train association --config configs/association_cpu.yaml "
               "--export weights/association_v1.pt",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    asc.add_argument("--config", required=True, help="AssociationTrainConfig YAML (the recipe)")
    asc.add_argument("--cell-config", help="cell config YAML (tank, camera, perception)")
    asc.add_argument("--data", nargs="+", help="`data generate` folder(s) (override the recipe's)")
    asc.add_argument("--fish-sequences", type=int, help="swimming-fish sequences (overrides)")
    _run_flags(asc)
    asc.set_defaults(func=_train_association)

    docs = sub.add_parser("docs", help="generated documentation")
    docs_sub = docs.add_subparsers(dest="docs", required=True)
    docs_cfg = docs_sub.add_parser("config", help="the config reference, from the typed configs",
                                   epilog="example:\n  dyngrasp docs config > docs/config-reference.md",
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    docs_cfg.set_defaults(func=_docs_config)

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
    c.add_argument("--predictor", choices=["momentum", "kalman", "imm"], default=None)
    c.add_argument("--strategy", choices=["paper", "intercept", "timed_close"], default=None, help=(
        "the moment of the catch (controller.strategy); paper also lays configs/paper.yaml"))
    c.add_argument("--time-limit", type=float, default=180.0, help="simulated seconds per episode")
    c.add_argument("--out", default="runs/catch", help="where each episode's config is saved")
    c.add_argument("--replay", help="rerun one saved episode config")
    c.add_argument("--report", help="write an HTML report with plots into this folder")
    c.add_argument("--rerun", nargs="?", const="spawn", metavar="FILE.rrd",
                   help="log the episode to Rerun: record to FILE.rrd, or without a file spawn a viewer "
                        "(needs the rerun extra)")
    c.add_argument("--video", help="write FILE.mp4: the tank and the wrist view with grasps "
                                   "(one file per episode: FILE_000.mp4, ...)")
    c.add_argument("--json", action="store_true", help="print one JSON object last")
    c.set_defaults(func=_eval_catch)
    trk = ev_sub.add_parser(
        "tracking", help="grasp trackers on swimming fish and crossing identical pairs: "
                         "accuracy, switches per minute, track length",
        epilog="example:\n  dyngrasp eval tracking --sequences 8 --seed 0 --json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    trk.add_argument("--config", help="cell config YAML")
    trk.add_argument("--sequences", type=int, default=8, help="odd ones are crossing pairs")
    trk.add_argument("--seed", type=int, default=0, help="sequence k uses seed * 1000 + k")
    trk.add_argument("--duration", type=float, default=6.0, help="simulated seconds per sequence")
    trk.add_argument("--trackers", help="comma-separated (default: association,association+gating,nearest)")
    trk.add_argument("--json", action="store_true", help="print one JSON object last")
    trk.set_defaults(func=_eval_tracking)
    gr = ev_sub.add_parser(
        "grasps", help="bin picking with the arm's gripper, judged by physics and analytic labels",
        epilog="examples:\n  dyngrasp eval grasps --objects procedural --scenes 10 --seed 0 --json\n"
               "  dyngrasp eval grasps --objects random_urdfs --per-scene 3 --scenes 40 --top1-only\n"
               "  dyngrasp eval grasps --objects ~/meshes --scale 0.001 --scenes 5",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    gr.add_argument("--config", help="cell config YAML (default: configs/bin_picking.yaml, the "
                    "bin-picking preset; configs/cell.yaml is the cell's defaults)")
    gr.add_argument("--objects", default="procedural",
                    help="'procedural' (held-out shapes), 'random_urdfs' (pybullet's validation "
                         "meshes, folders 600-699, never trained on) or a folder searched for "
                         ".obj/.stl meshes (with --scale)")
    gr.add_argument("--colors", choices=["random", "palette", "none"], default="random",
                    help="objects, bin and table in random colours (default), in the first "
                         "training palette, or random and not given to the detector (geometry only)")
    gr.add_argument("--scenes", type=int, default=10)
    gr.add_argument("--seed", type=int, default=0)
    gr.add_argument("--detector", choices=["analytic", "learned"], default="learned")
    gr.add_argument("--per-scene", type=int, default=6, help="objects dropped into each bin")
    gr.add_argument("--scale", type=float, default=1.0, help="mesh units to metres (0.001 for mm)")
    gr.add_argument("--in-water", action="store_true",
                    help="the bin holds 6 cm of water: drag, suspended and sinking objects, "
                         "the camera's underwater dropout")
    gr.add_argument("--report", help="write an HTML report with plots into this folder")
    gr.add_argument("--top1-only", action="store_true",
                    help="one grasp per scene instead of clearing the bin")
    gr.add_argument("--protocol", choices=["bin", "paper"], default="bin",
                    help="bin: no help, the bin ends at 3 failures in a row or the first round "
                         "without a reachable grasp; paper: the paper's clear-the-bin, an "
                         "operator puts back what leaves the bin and moves objects off the "
                         "walls, ending at the tenth round without a grasp")
    gr.add_argument("--rank", choices=["detector", "oracle"], default="detector",
                    help="the order the hand tries the grasps in: the detector's, or the judge's "
                         "on the true meshes (an oracle ceiling on the detector's own grasps)")
    gr.add_argument("--json", action="store_true", help="print one JSON object last")
    gr.set_defaults(func=_eval_grasps)

    def cell_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("--config", help="cell config YAML (default: configs' defaults)")
        p.add_argument("--endpoint", help="Zenoh endpoint of the cell (config: tcp/127.0.0.1:7447)")

    def node(name: str, help_: str, example: str, client: bool = False) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_, epilog=f"example:\n  {example}",
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        cell_args(p)
        if client:
            p.add_argument("--user", help="user on a cell with authentication (or DYNGRASP_USER)")
            p.add_argument("--password", help="its password (or DYNGRASP_PASSWORD)")
        return p

    demo = node("demo", "the main job: fish catching by the cell's three processes over Zenoh",
                "dyngrasp demo --episodes 2 --fish 3 --seed 0 --json")
    demo.add_argument("--episodes", type=int, default=1)
    demo.add_argument("--seed", type=int, default=0, help="episode k uses seed + k")
    demo.add_argument("--fish", type=int, default=3, help="fish in the tank")
    demo.add_argument("--time-limit", type=float, default=60.0, help="simulated seconds per episode")
    demo.add_argument("--perception", choices=["oracle", "analytic", "learned"], default=None)
    demo.add_argument("--tracker", choices=["nearest", "association"], default=None)
    demo.add_argument("--predictor", choices=["momentum", "kalman", "imm"], default=None)
    demo.add_argument("--strategy", choices=["paper", "intercept", "timed_close"], default=None)
    demo.add_argument("--no-realtime", action="store_true", help="run the sim as fast as it can")
    demo.add_argument("--cpu-hog", type=int, default=0, metavar="N", help=(
        "run N busy processes of its own beside the cell (bounded to the demo's run) to measure "
        "how the real-time figures degrade under load"))
    demo.add_argument("--out", default="runs/demo", help="where the cell config and report go")
    demo.add_argument("--json", action="store_true", help="print one JSON object last")
    demo.set_defaults(func=_demo)

    sim = node("sim", "the robot process: the simulated tank, its camera and the robot's watchdog",
               "dyngrasp sim --episodes 1 --fish 3 --wait-for control,perceive")
    sim.add_argument("--episodes", type=int, default=1)
    sim.add_argument("--seed", type=int, default=0)
    sim.add_argument("--fish", type=int, default=None)
    sim.add_argument("--time-limit", type=float, default=180.0, help="simulated seconds per episode")
    sim.add_argument("--report", help="write the episodes' figures here (JSON)")
    sim.add_argument("--html", help="write an HTML report with plots into this folder")
    sim.add_argument("--wait-for", default="", help="comma-separated nodes to wait for first")
    sim.add_argument("--no-realtime", action="store_true", help="run as fast as it can")
    sim.add_argument("--viewer", action="store_true", help="open the MuJoCo viewer (needs a display)")
    sim.set_defaults(func=_sim)

    perceive = node("perceive", "the perception node: newest wrist frame in, grasps out",
                    "dyngrasp perceive --perception analytic")
    perceive.add_argument("--perception", choices=["oracle", "analytic", "learned"], default=None)
    perceive.set_defaults(func=_perceive)

    control = node("control", "the controller daemon: Algorithm 1 and the servo loop",
                   "dyngrasp control --predictor kalman")
    control.add_argument("--perception", choices=["oracle", "analytic", "learned"], default=None,
                         help="what the cell's perception node runs (association needs learned)")
    control.add_argument("--tracker", choices=["nearest", "association"], default=None)
    control.add_argument("--predictor", choices=["momentum", "kalman"], default=None)
    control.set_defaults(func=_control)

    router = node("router", "a Zenoh router for cells that span hosts (nodes set service.peers to it)",
                  "dyngrasp router --listen tcp/0.0.0.0:7446")
    router.add_argument("--listen", action="append", default=None, required=True,
                        help="endpoint to listen on (repeatable)")
    router.add_argument("--connect", action="append", help="another router to connect to (repeatable)")
    router.set_defaults(func=_router)

    echo = node("echo", "print what is published on a key (any dyngrasp message, decoded)",
                "dyngrasp echo robot/state --count 3", client=True)
    echo.add_argument("key", help="a key expression, absolute or relative to dyngrasp/<robot>/")
    echo.add_argument("--count", type=int, default=10)
    echo.add_argument("--timeout", type=float, default=5.0)
    echo.set_defaults(func=_echo)

    status = node("status", "the controller's status (state, counters, input health, servo)",
                  "dyngrasp status --json", client=True)
    status.add_argument("--timeout", type=float, default=3.0)
    status.add_argument("--json", action="store_true", help="one line of JSON")
    status.set_defaults(func=_status)

    call = node("call", "query a controller queryable: a command or the config",
                "dyngrasp call controller/config --payload '{\"trigger_angle_deg\": 15}'", client=True)
    call.add_argument("key", help="controller/cmd/{activate,deactivate,home,stop} or controller/config")
    call.add_argument("--payload", help="JSON body (controller/config: fields to set)")
    call.add_argument("--timeout", type=float, default=3.0)
    call.set_defaults(func=_call)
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
