"""`dyngrasp control`: the long-running controller daemon.

The servo runs once per robot-state sample (the robot's clock paces it, as a real-time robot
interface does) and answers it with a joint command; Algorithm 1's timed transitions run in the
same tick. Perception results reach Algorithm 1 on a thread of their own, below the servo's
priority: a tick that finds Algorithm 1 busy with a frame servos on toward the goal it had. Status and events go
out as JSON; parameters and commands are queryables. Inputs are watched: stale perception stops
the approach, a stale or restarted robot stops commanding and re-seeds from measured state.
"""

from __future__ import annotations

import struct
import threading
import time
from collections import deque

import numpy as np
import zenoh

from dyngrasp.cell import Cell
from dyngrasp.config import CellConfig, ControllerConfig, parse_config
from dyngrasp.control.algorithm1 import Event, State
from dyngrasp.exceptions import ConfigError, MessageError
from dyngrasp.grasp import GraspGroup
from dyngrasp.perception.base import PerceptionResult
from dyngrasp.service import messages as msg
from dyngrasp.service.cpu import as_bulk_thread
from dyngrasp.service.durations import DurationHistogram
from dyngrasp.service.keys import COMMANDS, CellKeys
from dyngrasp.service.session import JSON, Inbox, from_json, to_json
from dyngrasp.output import progress

# Changing these needs a restart: they shape the tracker and predictor the daemon built.
RESTART_ONLY = ("perception", "tracker", "association", "nearest_rotation_weight_m", "predictor",
                "kalman", "buffer_size")
MAX_CATCH_UP = 5
COUNTED_EVENTS = {"track_started": "tracks", "attempt_started": "attempts", "gripper_closed": "closed",
                  "missed": "missed", "released": "delivered", "lost": "lost", "aborted": "aborted"}


class ControlNode:
    """Holds the controller, the servo and the Zenoh endpoints of one cell."""

    def __init__(self, cfg: CellConfig, session: zenoh.Session):
        self.cfg, self.session = cfg, session
        self.keys = k = CellKeys(cfg.name, cfg.service.camera)
        self.stop_event = threading.Event()
        self._events: deque[Event] = deque()
        self.cell = Cell(cfg, on_event=self._events.append)
        self.robot, self.servo, self.ctrl = self.cell.robot, self.cell.servo, self.cell.controller
        self.states = Inbox(msg.decoder(msg.RobotState),
                            precheck=lambda data: msg.check_header(data, msg.RobotState))
        # Decoded on the perception thread, not Zenoh's: the servo loop shares Zenoh's threads.
        self.grasps = Inbox(msg.decoder(msg.Grasps), precheck=lambda data: msg.check_header(data, msg.Grasps))
        self._lock = threading.Lock()     # Algorithm 1's: the loop, the perception thread, queryables
        self._perceive_thread = threading.Thread(target=self._perceive_loop, name="perceive", daemon=True)
        self._perceive_error: BaseException | None = None
        self._fresh_frame_ns: int | None = None   # a frame Algorithm 1 took in, until a command uses it
        self.active, self.stopped = True, False
        self.counters = {"tracks": 0, "attempts": 0, "closed": 0, "missed": 0, "delivered": 0,
                         "lost": 0, "aborted": 0}
        self.servo_stats = {"ticks": 0, "deadline_misses": 0, "states_skipped": 0,
                            "refused_targets": 0, "restarts": 0, "servo_only_ticks": 0}
        self.bad_queries = 0
        self._robot_ok, self._last_seq, self._last_t = False, None, -np.inf
        self._last_state_wall = self._last_perception_wall = 0.0
        self._last_q = np.array(cfg.robot.q_ready)
        self._servo_status = "NO_TARGET"
        # Since start: the run's percentiles, not the last seconds'.
        self._tick_us = DurationHistogram(bin_width=10.0, max_value=50_000.0)
        self._frame_to_cmd_ms = DurationHistogram(bin_width=1.0, max_value=5_000.0)   # capture -> first command
        # Its parts: capture -> grasps here (robot clock), the detector's compute, Algorithm 1's take-in.
        self._arrival_ms = DurationHistogram(bin_width=1.0, max_value=5_000.0)
        self._compute_ms = DurationHistogram(bin_width=1.0, max_value=5_000.0)
        self._take_in_ms = DurationHistogram(bin_width=0.5, max_value=1_000.0)
        s = session
        self._subs = [s.declare_subscriber(k.robot_state, self.states),
                      s.declare_subscriber(k.grasps, self.grasps)]
        self._pub_cmd = s.declare_publisher(k.robot_command, encoding=msg.JointCommand.encoding(),
                                            express=True, priority=zenoh.Priority.REAL_TIME)
        self._pub_status = s.declare_publisher(k.status, encoding=JSON)
        self._pub_events = s.declare_publisher(k.events, encoding=JSON)
        self._queryables = [s.declare_queryable(k.config, self._on_config),
                            s.declare_queryable(k.command("*"), self._on_command)]
        self._token = s.liveliness().declare_token(k.alive("control"))

    # --- queryables (Zenoh threads) ----------------------------------------------------------

    def _on_config(self, query: zenoh.Query) -> None:
        payload = query.payload
        if payload is None or not payload.to_bytes():
            query.reply(self.keys.config, to_json(self.ctrl.cfg.model_dump()), encoding=JSON)
            return
        try:
            changes = from_json(payload.to_bytes())
            if not isinstance(changes, dict):
                raise ConfigError("controller/config: set takes a JSON object of controller fields")
            frozen = sorted(set(changes) & set(RESTART_ONLY))
            if frozen:
                raise ConfigError(f"controller/config: {', '.join(frozen)}: needs a daemon restart")
            new = parse_config(self.ctrl.cfg.model_dump() | changes, ControllerConfig, "controller/config")
        except (ConfigError, MessageError) as err:
            self.bad_queries += 1
            query.reply_err(to_json({"error": str(err)}), encoding=JSON)
            return
        with self._lock:
            self.ctrl.configure(new)
        query.reply(self.keys.config, to_json(new.model_dump()), encoding=JSON)

    def _on_command(self, query: zenoh.Query) -> None:
        name = str(query.key_expr).rsplit("/", 1)[-1]
        if name not in COMMANDS:
            self.bad_queries += 1
            query.reply_err(to_json({"error": f"unknown command {name!r}; one of {', '.join(COMMANDS)}"}),
                            encoding=JSON)
            return
        with self._lock:
            t = self._last_t if np.isfinite(self._last_t) else 0.0
            if name == "activate":
                self.active, self.stopped = True, False
            elif name == "deactivate":
                self.active = False
                self.ctrl.abort(t, "deactivated")
            elif name == "home":
                self.stopped = False
                self.ctrl.abort(t, "home")
            elif name == "stop":
                self.active, self.stopped = False, True
                self.ctrl.abort(t, "stopped")
        query.reply(query.key_expr, to_json({"ok": True, "command": name, **self._mode()}), encoding=JSON)

    def _mode(self) -> dict:
        return {"state": self.ctrl.state.value, "active": self.active, "stopped": self.stopped}

    # --- the loop ----------------------------------------------------------------------------

    def run(self) -> None:
        period = self.servo.dt_s
        next_status = 0.0
        last_state = self.ctrl.state
        self._perceive_thread.start()
        while not self.stop_event.is_set():
            if self._perceive_error is not None:
                raise RuntimeError("control: the perception thread failed") from self._perceive_error
            got = self.states.wait(period * 5)
            now = time.monotonic()
            if got is None:
                if self._robot_ok and now - self._last_state_wall > self.cfg.service.robot_stale_s:
                    self._robot_lost("robot state stale")
            else:
                received = time.perf_counter()
                self._tick(*got)
                took = time.perf_counter() - received
                self._tick_us.add(took * 1e6)
                self.servo_stats["ticks"] += 1
                if took > period:
                    self.servo_stats["deadline_misses"] += 1
            self._publish_events()
            if now >= next_status or self.ctrl.state is not last_state:
                last_state = self.ctrl.state
                # On a fixed grid (no drift below the rate), restarted after a long stall.
                period_s = 1.0 / self.cfg.service.status_rate_hz
                next_status = max(next_status + period_s, now) if now >= next_status else next_status
                self._pub_status.put(to_json(self.status()))

    def _robot_lost(self, reason: str) -> None:
        """Stop commanding; the next state re-seeds the servo from what the robot measures."""
        self._robot_ok = False
        with self._lock:
            self.ctrl.abort(self._last_t, reason)

    def _perceive_loop(self) -> None:
        """Perception results into Algorithm 1, on this thread, below the servo loop."""
        as_bulk_thread()
        try:
            while not self.stop_event.is_set():
                g = self.grasps.wait(0.1)
                if g is None:
                    continue
                gh, body = g
                result = PerceptionResult(GraspGroup(body.grasps), body.features, gh.stamp_ns,
                                          body.base_T_cam, float(body.timing[0]) * 1e-3, body.objects_or_none)
                with self._lock:
                    self._last_perception_wall = time.monotonic()
                    if self.active and self._robot_ok and self.cell.base_T_tcp_now is not None:
                        # The newest state's stamp is the robot's clock now, to a servo period.
                        self._arrival_ms.add((self._last_t * 1e9 - gh.stamp_ns) * 1e-6)
                        self._compute_ms.add(result.compute_s * 1e3)
                        t0 = time.perf_counter()
                        self.cell.perceive(result, self._last_t)
                        self._take_in_ms.add((time.perf_counter() - t0) * 1e3)
                        self._fresh_frame_ns = gh.stamp_ns
        except BaseException as err:     # raised by the loop: a dead thread is not silent
            self._perceive_error = err

    def _tick(self, header: msg.Header, state: msg.RobotState) -> None:
        t = header.stamp_ns * 1e-9
        self._last_state_wall = time.monotonic()
        restart = not self._robot_ok or t <= self._last_t or t - self._last_t > self.cfg.service.robot_stale_s
        # Algorithm 1 busy with a frame: the servo goes on toward its goal rather than wait.
        if not self._lock.acquire(blocking=restart):
            self._servo_only_tick(header, t)
            return
        try:
            self._full_tick(header, state, t, restart)
        finally:
            self._lock.release()

    def _periods(self, header: msg.Header, t: float) -> int:
        """Servo periods this state closes (more than one after skipped states); counts the skips."""
        if self._last_seq is None:
            return 1
        if header.seq > self._last_seq + 1:
            self.servo_stats["states_skipped"] += header.seq - self._last_seq - 1
        # The servo advances one period per tick: when samples were skipped, tick it through the
        # robot time that passed (at most MAX_CATCH_UP periods), or the arm falls behind its plan.
        return min(max(round((t - self._last_t) / self.servo.dt_s), 1), MAX_CATCH_UP)

    def _servo_only_tick(self, header: msg.Header, t: float) -> None:
        periods = self._periods(header, t)
        self._last_seq, self._last_t = header.seq, t
        cmd = self.cell.servo_step(t, periods, hold=self.stopped)
        self.servo_stats["servo_only_ticks"] += 1
        self._publish_command(header, cmd.q, cmd.qd, cmd.qdd)

    def _full_tick(self, header: msg.Header, state: msg.RobotState, t: float, restart: bool) -> None:
        if restart:
            # First contact, a robot restart (its clock went back) or a gap: start from measurement.
            if self._robot_ok:
                self.ctrl.abort(t, "robot restarted")
            self.cell.reset(state.q, state.qd, float(state.gripper[0]))
            self.servo_stats["restarts"] += 1
            self._robot_ok, self._last_seq = True, None
            self._last_perception_wall = time.monotonic()
        periods = self._periods(header, t)
        self._last_seq, self._last_t, self._last_q = header.seq, t, state.q
        if self.ctrl.state is State.TRACKING and \
                time.monotonic() - self._last_perception_wall > self.cfg.service.perception_stale_s:
            self.ctrl.abort(t, "perception stale")
        refused = self.cell.refused_targets
        cmd = self.cell.step(t, state.q, float(state.gripper[0]), periods, hold=self.stopped)
        self.servo_stats["refused_targets"] += self.cell.refused_targets - refused
        self._servo_status = cmd.servo_status
        self._publish_command(header, cmd.q, cmd.qd, cmd.qdd, cmd.gripper_width_m)
        if self._fresh_frame_ns is not None:
            # Capture to the first command that used the frame, on the robot's clock (both stamps are).
            self._frame_to_cmd_ms.add((header.stamp_ns - self._fresh_frame_ns) * 1e-6)
            self._fresh_frame_ns = None

    def _publish_command(self, header: msg.Header, q, qd, qdd, gripper_width_m: float | None = None) -> None:
        width = self.cell.gripper_width_m if gripper_width_m is None else gripper_width_m
        # The attachment is the publish time on this host's monotonic clock: latency probes.
        self._pub_cmd.put(msg.encode(msg.JointCommand(q, qd, qdd, np.array([width])),
                                     header.seq, header.stamp_ns, "base"),
                          attachment=struct.pack("<q", time.monotonic_ns()))

    def _publish_events(self) -> None:
        while self._events:
            e = self._events.popleft()
            key = COUNTED_EVENTS.get(e.kind)
            if key:
                self.counters[key] += 1
            self._pub_events.put(to_json({"kind": e.kind, "time_s": e.time_s, "data": e.data}))

    def status(self) -> dict:
        ctrl, now = self.ctrl, time.monotonic()
        tgt = ctrl.target     # read once: the perception thread may clear it meanwhile
        target = tgt[:3, 3].tolist() if tgt is not None else None
        latency = self._latency_percentiles()   # once: status runs on the servo thread
        return {"robot": self.cfg.name, **self._mode(), "time_s": self._last_t if np.isfinite(self._last_t) else None,
                "target_xyz": target, "counters": dict(self.counters),
                "inputs": {"robot": {"ok": self._robot_ok, "age_s": now - self._last_state_wall,
                                     **self.states.health()},
                           "perception": {"ok": now - self._last_perception_wall < self.cfg.service.perception_stale_s,
                                          "age_s": now - self._last_perception_wall,
                                          "frame_to_command_ms_p95": latency["frame_to_command_p95"],
                                          "latency_ms": latency,
                                          **self.grasps.health()}},
                "servo": {"status": self._servo_status, **self.servo_stats, **self._tick_percentiles()},
                "bad_queries": self.bad_queries}

    def _latency_percentiles(self) -> dict:
        """Frame to command and its parts, p50 and p95 in ms: `arrival` (capture to the grasps
        reaching this node: render, transport, the wait for the detector, its compute),
        `compute` (the detector's own), `take_in` (Algorithm 1 taking the frame in)."""
        parts = {"frame_to_command": self._frame_to_cmd_ms, "arrival": self._arrival_ms,
                 "compute": self._compute_ms, "take_in": self._take_in_ms}
        return {f"{name}_p{q}": h.percentile(q) for name, h in parts.items() for q in (50, 95)}

    def _tick_percentiles(self) -> dict:
        return {"tick_us_p50": self._tick_us.percentile(50), "tick_us_p99": self._tick_us.percentile(99)}

    def shutdown(self) -> None:
        """Command the robot to hold where it is, keep the gripper as it is, and leave the network."""
        self.stop_event.set()
        if self._perceive_thread.is_alive():
            self._perceive_thread.join(timeout=1.0)
        s, robot = self.status()["servo"], self.states.health()
        progress(f"control: {s['ticks']} ticks (p50 {s['tick_us_p50'] or 0:.0f} us, p99 {s['tick_us_p99'] or 0:.0f} us), "
                 f"{s['deadline_misses']} over a period, {s['states_skipped']} states skipped, "
                 f"{robot['overwritten']} overwritten, {robot['malformed']} malformed; {self.counters}")
        hold = msg.JointCommand(self._last_q, np.zeros(7), np.zeros(7), np.array([self.cell.gripper_width_m]))
        stamp = int(self._last_t * 1e9) if np.isfinite(self._last_t) else 0
        for _ in range(3):
            self._pub_cmd.put(msg.encode(hold, (self._last_seq or 0) + 1, stamp, "base"))
        self._events.append(Event("shutdown", self._last_t if np.isfinite(self._last_t) else 0.0, {}))
        self._publish_events()
        self._token.undeclare()
        for q in self._queryables:
            q.undeclare()
        for s in self._subs:
            s.undeclare()
