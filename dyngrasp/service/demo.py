"""`dyngrasp demo`: the main job. The cell as three processes talking over Zenoh on loopback.

Starts `dyngrasp control`, `dyngrasp perceive` and `dyngrasp sim` as separate processes
(fresh interpreters, never a fork after Zenoh is open), follows their status and events
live, and prints the same figures as `dyngrasp eval catch` when the sim has run its episodes.
"""

from __future__ import annotations

import json
import os
import signal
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


class _Health:
    """The last status of each run of the controller and perception processes (a restarted
    process starts its counters again), and the cell's real-time figures from them."""

    def __init__(self):
        self.control: list[dict] = [{}]
        self.perceive: list[dict] = [{}]
        self._perceive_first: list[tuple[float, int] | None] = [None]

    def on_control(self, sample) -> None:
        self.control[-1] = from_json(sample.payload.to_bytes())

    def on_perceive(self, sample) -> None:
        st = from_json(sample.payload.to_bytes())
        if self._perceive_first[-1] is None:
            self._perceive_first[-1] = (time.monotonic(), int(st.get("published", 0)))
        self.perceive[-1] = {**st, "_seen_s": time.monotonic()}

    def restarted(self, name: str) -> None:
        if name == "control":
            self.control.append({})
        elif name == "perceive":
            self.perceive.append({})
            self._perceive_first.append(None)

    def figures(self) -> dict:
        servo = [c.get("servo", {}) for c in self.control if c]
        ticks = sum(s.get("ticks", 0) for s in servo)
        skipped = sum(s.get("states_skipped", 0) for s in servo)
        misses = sum(s.get("deadline_misses", 0) for s in servo)
        p99 = [s["tick_us_p99"] for s in servo if s.get("tick_us_p99") is not None]
        f2c = [c["inputs"]["perception"].get("frame_to_command_ms_p95") for c in self.control if c]
        f2c = [v for v in f2c if v is not None]
        frames = seconds = 0.0
        for st, first in zip(self.perceive, self._perceive_first):
            if st and first is not None:
                frames += st.get("published", 0) - first[1]
                seconds += st["_seen_s"] - first[0]
        return {"controller_ticks": ticks,
                "controller_states_skipped_rate": skipped / (ticks + skipped) if ticks else None,
                "controller_deadline_miss_rate": misses / ticks if ticks else None,
                "controller_tick_us_p99": max(p99) if p99 else None,
                "perception_hz": frames / seconds if seconds > 0 else None,
                "frame_to_command_ms_p95": max(f2c) if f2c else None,
                # The last controller's breakdown (a restarted one starts its percentiles afresh).
                "latency_ms": next((c["inputs"]["perception"].get("latency_ms") for c in reversed(self.control)
                                    if c), None)}


# A CPU hog: one core busy until it is stopped or the bound passes (it never outlives a demo).
_HOG = "import sys, time\nend = time.monotonic() + float(sys.argv[1])\nwhile time.monotonic() < end:\n    pass"


def run_demo(cfg: CellConfig, episodes: int, seed: int, time_limit_s: float,
             run_dir: Path = Path("runs/demo"), realtime: bool = True, max_restarts: int = 3,
             cpu_hogs: int = 0) -> dict:
    """Run the cell as processes until the sim is done; returns the sim's figures with the
    cell's real-time figures and `node_restarts`. A controller or perception process that dies
    is started again (at most max_restarts times each) and the episode goes on; a robot
    process (the sim) that dies is started again on the episodes it had not finished, the one
    it was in starting over from its seed (`episodes_restarted`). The HTML report goes to
    run_dir/report/index.html."""
    from dyngrasp.service.sim_node import episodes_log

    run_dir.mkdir(parents=True, exist_ok=True)
    cell = run_dir / "cell.json"            # every process reads the same, validated cell
    cell.write_text(json.dumps(cfg.model_dump(), indent=1))
    report = run_dir / "report.json"
    for old in run_dir.glob("report*.json*"):
        old.unlink()
    c = cfg.controller
    progress(f"dyngrasp demo: cell {cfg.name} on {cfg.service.endpoint}, {episodes} episode(s) of "
             f"{cfg.sim.fish.count} fish from seed {seed}, perception={c.perception} "
             f"tracker={c.tracker} predictor={c.predictor}")
    if c.perception == "oracle":
        progress("  (oracle perception reads simulator truth: an upper bound, not the product)")
    def start_sim(first: int, runs: int, path: Path) -> subprocess.Popen:
        args = ["sim", "--config", str(cell), "--episodes", str(runs), "--seed", str(first),
                "--time-limit", str(time_limit_s), "--report", str(path),
                "--html", str(run_dir / "report"), "--wait-for", "control,perceive"]
        return _spawn(args + ([] if realtime else ["--no-realtime"]))

    bound_s = episodes * time_limit_s * 4 + 180
    hogs = [subprocess.Popen([sys.executable, "-c", _HOG, str(bound_s)]) for _ in range(cpu_hogs)]
    if hogs:
        progress(f"demo: {cpu_hogs} CPU hog(s) running beside the cell")
    sim = start_sim(seed, episodes, report)
    names = ("control", "perceive")
    nodes = {n: _spawn([n, "--config", str(cell)]) for n in names}
    restarts = {n: 0 for n in (*names, "sim")}
    sim_reports = [report]
    keys = CellKeys(cfg.name, cfg.service.camera)
    narrator, health = _Narrator(cfg.sim.fish.count), _Health()
    session = open_session(cfg.service, robot=cfg.name, user=os.environ.get("DYNGRASP_USER", "operator"))
    subs = [session.declare_subscriber(keys.events, narrator.controller),
            session.declare_subscriber(keys.sim_events, narrator.sim),
            session.declare_subscriber(keys.status, health.on_control),
            session.declare_subscriber(keys.perception_status, health.on_perceive)]
    try:
        deadline = time.monotonic() + episodes * time_limit_s * 4 + 120
        while sim.poll() is None or (sim.returncode != 0 and restarts["sim"] < max_restarts):
            if time.monotonic() > deadline:
                raise DyngraspError("demo: the sim did not finish in time")
            if sim.poll() is not None:   # the robot process died: the rest of its episodes again
                done = sum(_episodes_done(episodes_log(r)) for r in sim_reports)
                restarts["sim"] += 1
                progress(f"demo: sim exited (rc={sim.returncode}) after {done} finished episode(s); "
                         f"restarting it ({restarts['sim']}/{max_restarts})")
                sim_reports.append(run_dir / f"report_{restarts['sim']}.json")
                sim = start_sim(seed + done, episodes - done, sim_reports[-1])
                deadline += time_limit_s * 4 + 60
                continue
            for name, proc in nodes.items():
                if proc.poll() is None:
                    continue
                if restarts[name] >= max_restarts:
                    raise DyngraspError(f"demo: {name} exited (rc={proc.returncode}) after "
                                        f"{restarts[name]} restarts; giving up")
                restarts[name] += 1
                progress(f"demo: {name} exited (rc={proc.returncode}); restarting it "
                         f"({restarts[name]}/{max_restarts})")
                health.restarted(name)
                nodes[name] = _spawn([name, "--config", str(cell)])
            time.sleep(0.2)
        if sim.returncode != 0:
            raise DyngraspError(f"demo: the sim exited with {sim.returncode}")
    finally:
        for s in subs:
            s.undeclare()
        session.close()
        terminated = set()
        for p in hogs:
            p.kill()
        for p in [sim, *nodes.values()]:
            if p.poll() is None:
                p.terminate()
                terminated.add(p.pid)
        for p in [sim, *nodes.values()]:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
    # A node still starting up (a restarted one) may meet SIGTERM before its handler is in
    # place: ended by our own signal, that is a clean stop too.
    bad = [f"{n} rc={p.returncode}" for n, p in nodes.items()
           if p.returncode != 0 and not (p.pid in terminated and p.returncode == -signal.SIGTERM)]
    if bad:
        raise DyngraspError("demo: unclean shutdown: " + ", ".join(bad))
    summary = json.loads(sim_reports[-1].read_text())
    if restarts["sim"]:
        from dyngrasp.eval.catch import aggregate

        ran = [json.loads(line) for r in sim_reports for line in _lines(episodes_log(r))]
        keep = {k: v for k, v in summary.items() if k not in aggregate([], {})}
        summary = {**aggregate(ran, keep), "seed": seed, "episodes_restarted": restarts["sim"]}
    return {**summary, **health.figures(), "cpu_hogs": cpu_hogs,
            "node_restarts": sum(restarts.values()), "node_restarts_by_node": restarts}


def _lines(path: Path) -> list[str]:
    return [ln for ln in path.read_text().splitlines() if ln.strip()] if path.exists() else []


def _episodes_done(path: Path) -> int:
    return len(_lines(path))
