"""`dyngrasp demo`: the main job. The cell as three processes talking over Zenoh on loopback.

Starts `dyngrasp control`, `dyngrasp perceive` and `dyngrasp sim` as separate processes
(fresh interpreters, never a fork after Zenoh is open), follows their status and events
live, and prints the same figures as `dyngrasp eval catch` when the sim has run its episodes.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from dyngrasp.config import CellConfig
from dyngrasp.output import progress
from dyngrasp.exceptions import DyngraspError
from dyngrasp.service.keys import CellKeys
from dyngrasp.service.session import from_json, open_session


class _Narrator:
    """Turns controller and sim events into progress lines."""

    def __init__(self, fish: int):
        self.fish, self.attempts, self.caught = fish, 0, 0

    def controller(self, sample) -> None:
        e = from_json(sample.payload.to_bytes())
        kind, t = e["kind"], e["time_s"]
        if kind == "attempt_started":
            self.attempts += 1
            progress(f"  t={t:7.2f} s  attempt {self.attempts}")
        elif kind in ("missed", "aborted", "lost"):
            progress(f"  t={t:7.2f} s  {kind} {e['data'].get('reason', '')}".rstrip())

    def sim(self, sample) -> None:
        e = from_json(sample.payload.to_bytes())
        kind, d = e["kind"], e["data"]
        if kind == "caught":
            self.caught += 1
            progress(f"  t={e['time_s']:7.2f} s  caught fish {d['fish']} "
                     f"({d['caught']}/{self.fish} this episode, {self.caught} caught / "
                     f"{self.attempts} attempts so far)")
        elif kind == "episode_started":
            progress(f"episode with seed {d['seed']}: {d['fish']} fish")


def _spawn(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dyngrasp.cli", *args], stdout=sys.stderr)


def run_demo(cfg: CellConfig, episodes: int, seed: int, time_limit_s: float,
             run_dir: Path = Path("runs/demo"), realtime: bool = True) -> dict:
    """Run the cell as processes until the sim is done; returns the sim's figures. The HTML
    report goes to run_dir/report/index.html."""
    run_dir.mkdir(parents=True, exist_ok=True)
    cell = run_dir / "cell.json"            # every process reads the same, validated cell
    cell.write_text(json.dumps(cfg.model_dump(), indent=1))
    report = run_dir / "report.json"
    report.unlink(missing_ok=True)
    c = cfg.controller
    progress(f"dyngrasp demo: cell {cfg.name} on {cfg.service.endpoint}, {episodes} episode(s) of "
             f"{cfg.sim.fish.count} fish from seed {seed}, perception={c.perception} "
             f"tracker={c.tracker} predictor={c.predictor}")
    if c.perception == "oracle":
        progress("  (oracle perception reads simulator truth: an upper bound, not the product)")
    sim_args = ["sim", "--config", str(cell), "--episodes", str(episodes), "--seed", str(seed),
                "--time-limit", str(time_limit_s), "--report", str(report),
                "--html", str(run_dir / "report"),
                "--wait-for", "control,perceive"]
    if not realtime:
        sim_args.append("--no-realtime")
    sim = _spawn(sim_args)
    nodes = [_spawn(["control", "--config", str(cell)]), _spawn(["perceive", "--config", str(cell)])]
    keys = CellKeys(cfg.name, cfg.service.camera)
    narrator = _Narrator(cfg.sim.fish.count)
    session = open_session(cfg.service, robot=cfg.name, user=os.environ.get("DYNGRASP_USER", "operator"))
    subs = [session.declare_subscriber(keys.events, narrator.controller),
            session.declare_subscriber(keys.sim_events, narrator.sim)]
    try:
        deadline = time.monotonic() + episodes * time_limit_s * 4 + 120
        while sim.poll() is None:
            if time.monotonic() > deadline:
                raise DyngraspError("demo: the sim did not finish in time")
            if any(n.poll() is not None for n in nodes):
                raise DyngraspError("demo: a node exited early: " + ", ".join(
                    f"{n.args[3]} rc={n.returncode}" for n in nodes if n.returncode is not None))
            time.sleep(0.2)
        if sim.returncode != 0:
            raise DyngraspError(f"demo: the sim exited with {sim.returncode}")
    finally:
        for s in subs:
            s.undeclare()
        session.close()
        for p in [sim, *nodes]:
            if p.poll() is None:
                p.terminate()
        for p in [sim, *nodes]:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
    bad = [f"{p.args[3]} rc={p.returncode}" for p in nodes if p.returncode != 0]
    if bad:
        raise DyngraspError("demo: unclean shutdown: " + ", ".join(bad))
    return json.loads(report.read_text())
