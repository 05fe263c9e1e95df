"""Starting a cell's processes on loopback for tests: explicit free ports, clean shutdown."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from dyngrasp.config import CellConfig
from dyngrasp.presets import with_overrides


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


class Cell:
    """sim, perceive and control as processes; `start(name)` (re)starts one."""

    ARGS = {"sim": ["--time-limit", "600", "--wait-for", "control,perceive"],
            "perceive": [], "control": []}

    def __init__(self, tmp: Path, fish: int = 3, name: str = "rizon4"):
        self.cfg = with_overrides(CellConfig(name=name), count=fish, endpoint=free_endpoint())
        self.path = tmp / f"{name}.json"
        self.path.write_text(json.dumps(self.cfg.model_dump()))
        self.logs = tmp
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, *extra: str) -> subprocess.Popen:
        log = open(self.logs / f"{self.cfg.name}-{name}.log", "a")
        # A crash (at exit too) leaves every thread's Python stack in the log.
        env = {**os.environ, "PYTHONFAULTHANDLER": "1"}
        p = subprocess.Popen([sys.executable, "-m", "dyngrasp.cli", name, "--config", str(self.path),
                              *self.ARGS[name], *extra], stdout=log, stderr=subprocess.STDOUT, env=env)
        self.procs[name] = p
        return p

    def log(self, name: str) -> str:
        return (self.logs / f"{self.cfg.name}-{name}.log").read_text()

    def stop(self, name: str, timeout_s: float = 15.0) -> int:
        p = self.procs[name]
        if p.poll() is None:
            p.send_signal(signal.SIGCONT)
            p.terminate()
        try:
            return p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
            raise AssertionError(f"{name} did not exit within {timeout_s} s of SIGTERM:\n{self.log(name)}")

    def close(self) -> dict[str, int]:
        return {name: self.stop(name) for name in list(self.procs)}

    def close_cleanly(self) -> None:
        """Stop every process; each must exit 0, or its log is in the error."""
        codes = self.close()
        bad = {name: code for name, code in codes.items() if code != 0}
        assert not bad, "\n".join(f"{name} exited {code}:\n{self.log(name)[-4000:]}" for name, code in bad.items())


def wait_until(predicate, timeout_s: float, what: str, poll_s: float = 0.2):
    """The predicate's first value that is neither None nor False (arrays included)."""
    deadline = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < deadline:
        last = predicate()
        if last is not None and not (isinstance(last, (bool, np.bool_)) and not last):
            return last
        time.sleep(poll_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what} (last: {last!r})")


def push_commands(client, q: np.ndarray, seconds: float = 1.0) -> None:
    """Publish JointCommands to q on the client's cell for `seconds`, each stamped with the
    newest robot state (the robot drops commands answering an old state)."""
    from dyngrasp.service import messages as msg

    newest = {"stamp_ns": None}

    def on_state(sample):
        newest["stamp_ns"] = msg.decode(sample.payload.to_bytes())[0].stamp_ns

    sub = client.session.declare_subscriber(client.key("robot/state"), on_state)
    command = msg.JointCommand(q, np.zeros(7), np.zeros(7), np.array([0.085]))
    try:
        wait_until(lambda: newest["stamp_ns"], 10, "robot state to stamp commands with")
        for k in range(int(seconds / 0.01)):
            client.session.put(client.key("robot/command"), msg.encode(command, k, newest["stamp_ns"], "base"))
            time.sleep(0.01)
    finally:
        sub.undeclare()
