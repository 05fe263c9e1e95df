"""`dyngrasp bench service`: what Zenoh and the process split cost the cell.

Spawns the real `dyngrasp perceive` and `dyngrasp control` processes on a loopback endpoint
and plays the robot itself:
- transport overhead: wrist frame published -> its grasps received, minus the compute time the
  perception node reports (encode, decode, two hops);
- command latency: the controller's publish -> the robot's receipt, one way, from the
  monotonic publish time the controller attaches (same host); the round trip, state sent ->
  its command received;
- servo deadline misses: robot states at 500 Hz; a miss is a state whose command has not come
  back before the next state is due. Then again under a flood of 1,000 garbage messages/s on
  the command key (and the state key, the controller's own input);
- the controller's status rate;
- first, the transport floor: the same robot loop against a bare echo process, the round trip
  and deadline misses that Zenoh and the machine cost before any controller work.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import zenoh

from dyngrasp.config import CellConfig
from dyngrasp.presets import with_overrides
from dyngrasp.output import progress
from dyngrasp.service import messages as msg
from dyngrasp.service.keys import CellKeys
from dyngrasp.service.session import open_session, wait_alive


def _flood(cfg_json: str, keys: list[str], rate_hz: float, stop_s: float) -> None:
    """Garbage on `keys` at rate_hz until stop_s (a spawned process: its own GIL and session)."""
    from dyngrasp.config import CellConfig

    cfg = CellConfig.model_validate_json(cfg_json)
    session = open_session(cfg.service, robot=cfg.name, user="robot")
    pubs = [session.declare_publisher(k) for k in keys]
    junk = [b"garbage", b"DGRP" + bytes(40), msg.MAGIC + struct.pack("<HH", 9, 1) + bytes(30)]
    period, n = 1.0 / rate_hz, 0
    t_next = time.monotonic()
    while time.monotonic() < stop_s:
        pubs[n % len(pubs)].put(junk[n % len(junk)])
        n += 1
        t_next += period
        time.sleep(max(0.0, t_next - time.monotonic()))
    session.close()


def _echo(cfg_json: str, stop_s: float) -> None:
    """The transport floor: answers each robot state at once with its own bytes on the command
    key (a spawned process, authenticated as the controller; no Python work between)."""
    from dyngrasp.config import CellConfig

    cfg = CellConfig.model_validate_json(cfg_json)
    sys.setswitchinterval(cfg.service.gil_switch_interval_s)
    keys = CellKeys(cfg.name, cfg.service.camera)
    session = open_session(cfg.service, robot=cfg.name, user="control")
    pub = session.declare_publisher(keys.robot_command, express=True, priority=zenoh.Priority.REAL_TIME)

    def answer(sample) -> None:
        pub.put(sample.payload.to_bytes(), attachment=struct.pack("<q", time.monotonic_ns()))

    sub = session.declare_subscriber(keys.robot_state, answer)
    while time.monotonic() < stop_s:
        time.sleep(0.05)
    sub.undeclare()
    session.close()


class _Robot:
    """The robot side of the bench: publishes states, collects the commands that answer them."""

    def __init__(self, cfg: CellConfig, session):
        self.keys = CellKeys(cfg.name, cfg.service.camera)
        self.cfg = cfg
        self.sent: dict[int, float] = {}
        self.answered: dict[int, float] = {}
        self.latency_us: list[float] = []
        self.status_times: list[float] = []
        self.last_status: bytes = b"{}"
        self._lock = threading.Lock()
        self._pub = session.declare_publisher(self.keys.robot_state, express=True)
        self._subs = [session.declare_subscriber(self.keys.robot_command, self._on_command),
                      session.declare_subscriber(self.keys.status, self._on_status)]

    def _on_status(self, sample) -> None:
        self.status_times.append(time.monotonic())
        self.last_status = sample.payload.to_bytes()

    def _on_command(self, sample) -> None:
        now_ns = time.monotonic_ns()
        try:
            header, _ = msg.decode(sample.payload.to_bytes())
        except Exception:
            return
        with self._lock:
            self.answered.setdefault(header.seq, now_ns * 1e-9)
            if sample.attachment is not None:
                (sent_ns,) = struct.unpack("<q", sample.attachment.to_bytes())
                self.latency_us.append((now_ns - sent_ns) * 1e-3)

    def play(self, duration_s: float, seq0: int, t0_s: float) -> tuple[int, float]:
        """States at the servo rate for duration_s; returns (next seq, next robot time)."""
        period = 1.0 / self.cfg.servo.rate_hz
        q = np.array(self.cfg.robot.q_ready)
        state = msg.RobotState(q, np.zeros(7), np.array([self.cfg.robot.gripper.max_width_m]))
        seq, t = seq0, t0_s
        start = time.monotonic()
        for k in range(int(duration_s / period)):
            due = start + k * period
            # Sleep, never spin: a spinning thread holds the GIL the receiving callback needs.
            time.sleep(max(0.0, due - time.monotonic()))
            self._pub.put(msg.encode(state, seq, int(t * 1e9), "base"))
            self.sent[seq] = time.monotonic()
            seq += 1
            t += period
        time.sleep(0.05)
        return seq, t

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
        self._pub.undeclare()

    def round_trips_us(self, seqs: range) -> np.ndarray:
        """State sent -> its command received (us), for the answered states among seqs."""
        with self._lock:
            return np.array([(self.answered[s] - self.sent[s]) * 1e6 for s in seqs
                             if s in self.answered and s in self.sent])

    def misses(self, seqs: range) -> float:
        period = 1.0 / self.cfg.servo.rate_hz
        with self._lock:
            late = sum(1 for s in seqs if s not in self.answered or self.answered[s] - self.sent[s] > period)
        return late / max(len(seqs), 1)


def _transport(cfg: CellConfig, session, frames: int, seed: int) -> list[float]:
    from sim_fish.tank import FishTank

    keys = CellKeys(cfg.name, cfg.service.camera)
    got: dict[int, tuple[float, float]] = {}
    ready = threading.Event()

    def on_grasps(sample):
        header, body = msg.decode(sample.payload.to_bytes())
        got[header.seq] = (time.perf_counter(), float(body.timing[0]))
        ready.set()

    sub = session.declare_subscriber(keys.grasps, on_grasps)
    pub = session.declare_publisher(keys.rgbd)
    tank = FishTank(cfg, seed=seed)
    steps = max(1, int(round(1.0 / (cfg.robot.camera.rate_hz * tank.dt_s))))
    overhead = []
    for k in range(frames + 3):
        tank.step(steps)
        f = tank.capture()
        payload = msg.encode(msg.RgbdFrame(f.rgb, f.depth, f.K, f.base_T_cam), k, f.stamp_ns, "wrist_optical")
        ready.clear()
        sent = time.perf_counter()
        pub.put(payload)
        if not ready.wait(5.0):
            continue
        received, compute_ms = got[k]
        if k >= 3:   # the first frames warm the node up
            overhead.append(1e3 * (received - sent) - compute_ms)
    tank.close()
    sub.undeclare()
    return overhead


def run(cfg: CellConfig, duration_s: float = 10.0, frames: int = 30, flood_hz: float = 1000.0,
        seed: int = 0, endpoint: str = "tcp/127.0.0.1:7457") -> dict:
    cfg = with_overrides(cfg, endpoint=endpoint, perception="analytic")
    # This process plays the robot and is the rendezvous the nodes connect to.
    cfg = cfg.model_copy(update={"service": cfg.service.model_copy(update={"rendezvous": "robot"})})
    cell = Path("runs/bench_service")
    cell.mkdir(parents=True, exist_ok=True)
    path = cell / "cell.json"
    path.write_text(cfg.model_dump_json())
    sys.setswitchinterval(cfg.service.gil_switch_interval_s)   # this process plays the robot
    session = open_session(cfg.service, listen=True, robot=cfg.name, user="robot")
    floor = _transport_floor(cfg, session, min(duration_s, 5.0))
    nodes = [subprocess.Popen([sys.executable, "-m", "dyngrasp.cli", n, "--config", str(path)],
                              stdout=sys.stderr, stderr=sys.stderr) for n in ("control", "perceive")]
    try:
        wait_alive(session, CellKeys(cfg.name, cfg.service.camera), ("control", "perceive"), 60.0)
        progress("bench service: nodes up; transport of wrist frames through perception")
        overhead = _transport(cfg, session, frames, seed)
        robot = _Robot(cfg, session)
        progress(f"bench service: {duration_s:.0f} s of robot states at {cfg.servo.rate_hz:.0f} Hz")
        seq, t = robot.play(1.0, 0, 1.0)           # warm-up: first contact re-seeds the servo
        calm_from = seq
        seq, t = robot.play(duration_s, seq, t)
        calm = range(calm_from, seq)
        calm_servo = json.loads(robot.last_status).get("servo", {})
        round_trip = robot.round_trips_us(calm)
        latency = list(robot.latency_us)
        status_hz = _rate(robot.status_times, duration_s)
        progress(f"bench service: again under {flood_hz:.0f} garbage messages/s")
        keys = CellKeys(cfg.name, cfg.service.camera)
        flood = mp.get_context("spawn").Process(
            target=_flood, args=(cfg.model_dump_json(), [keys.robot_command, keys.robot_state],
                                 flood_hz, time.monotonic() + duration_s + 2.0))
        flood.start()
        time.sleep(1.0)
        flood_from = seq
        seq, t = robot.play(duration_s, seq, t)
        flood.join()
        flood_servo = json.loads(robot.last_status).get("servo", {})
    finally:
        for p in nodes:
            p.terminate()
        for p in nodes:
            p.wait(timeout=15)
        session.close()
    return {"transport_overhead_ms": float(np.median(overhead)) if overhead else None,
            "transport_overhead_ms_p95": float(np.percentile(overhead, 95)) if overhead else None,
            "command_latency_us_p50": float(np.percentile(latency, 50)),
            "command_latency_us_p99": float(np.percentile(latency, 99)),
            "status_rate_hz": status_hz,
            "round_trip_us_p50": float(np.percentile(round_trip, 50)),
            "round_trip_us_p99": float(np.percentile(round_trip, 99)),
            "servo_deadline_miss_rate": robot.misses(calm),
            "echo_round_trip_us_p50": floor["p50"], "echo_round_trip_us_p99": floor["p99"],
            "echo_deadline_miss_rate": floor["miss_rate"],
            "servo_deadline_miss_rate_flood": robot.misses(range(flood_from, seq)),
            "controller_tick_us_p50": calm_servo.get("tick_us_p50"),
            "controller_tick_us_p99": calm_servo.get("tick_us_p99"),
            "controller_tick_us_p99_flood": flood_servo.get("tick_us_p99"),
            "servo_rate_hz": cfg.servo.rate_hz, "flood_hz": flood_hz, "frames": len(overhead),
            "duration_s": duration_s, "seed": seed}


def _transport_floor(cfg: CellConfig, session, duration_s: float) -> dict:
    """The same robot loop against an echo in place of the controller: what Zenoh and two
    Python processes on this machine cost a 500 Hz round trip before any controller work."""
    progress(f"bench service: transport floor, {duration_s:.0f} s of states against an echo")
    echo = mp.get_context("spawn").Process(target=_echo, args=(cfg.model_dump_json(),
                                                               time.monotonic() + duration_s + 30.0))
    echo.start()
    robot = _Robot(cfg, session)
    try:
        deadline = time.monotonic() + 30.0   # the echo's imports and session
        seq, t = 0, 1.0
        while not robot.answered and time.monotonic() < deadline:
            seq, t = robot.play(0.2, seq, t)
        start = seq
        seq, t = robot.play(duration_s, seq, t)
        rt = robot.round_trips_us(range(start, seq))
        return {"p50": float(np.percentile(rt, 50)) if len(rt) else None,
                "p99": float(np.percentile(rt, 99)) if len(rt) else None,
                "miss_rate": robot.misses(range(start, seq))}
    finally:
        robot.close()
        echo.terminate()
        echo.join(timeout=10)


def _rate(times: list[float], duration_s: float) -> float:
    return float((len(times) - 1) / (times[-1] - times[0])) if len(times) > 1 else 0.0
