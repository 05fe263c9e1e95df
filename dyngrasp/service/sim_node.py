"""`dyngrasp sim`: the robot process of the simulated cell.

Steps the MuJoCo tank in real time, publishes robot state at `service.state_rate_hz` and
wrist-camera frames at the camera rate (or, with `robot.camera.trigger: perception`, when
the perception node asks for one), applies joint and gripper commands, and holds position
by itself when commands go stale, as a real robot's watchdog does. It also hosts the
evaluation referee (ground truth never leaves this process except on `sim/truth`, which only
the `oracle` perception baseline reads).
"""

from __future__ import annotations

import json
import os
import sys
import threading
import time
from collections import deque
from pathlib import Path

import mujoco
import numpy as np
import zenoh

from dyngrasp.config import CellConfig
from dyngrasp.eval.catch import aggregate
from dyngrasp.eval.referee import Referee
from dyngrasp.output import progress
from dyngrasp.service.cpu import as_bulk_thread
from dyngrasp.exceptions import DyngraspError, MessageError
from dyngrasp.service import messages as msg
from dyngrasp.service.keys import CellKeys
from dyngrasp.service.session import JSON, Inbox, from_json, to_json, wait_alive
from sim_fish.camera import WristCamera
from sim_fish.tank import FishTank
from sim_fish.truth import truth_to_json

EPISODE_GAP_S = 1.0   # robot clock jump between episodes: the controller sees a restart
MAX_LAG_S = 0.1       # behind real time by more than this: drop the lag
BEHIND_YIELD_S = 0.0002   # the loop's sleep on a step it is behind real time
CLOSE_PATIENCE_S = 60.0   # how long a closing camera thread may take to finish its frame


class FrameWorker:
    """Renders and publishes wrist frames on its own thread from a snapshot of the physics, so
    that the 500 Hz state/command loop never waits on a render (MuJoCo releases the GIL while it
    renders). A frame comes due while the last is still rendering: it is skipped and counted."""

    def __init__(self, tank: FishTank, publish):
        self.tank, self.publish = tank, publish
        self.snapshot = mujoco.MjData(tank.model)
        self._idle, self._go, self._stop = threading.Event(), threading.Event(), threading.Event()
        self._idle.set()
        self._job: tuple[int, int, bytes] | None = None
        self.skipped = 0
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="frames", daemon=True)
        self._thread.start()

    def offer(self, seq: int, stamp_ns: int) -> bool:
        """Capture the physics now, if the last frame is done; False (counted) if it is not."""
        if not self._idle.is_set():
            self.skipped += 1
            return False
        mujoco.mj_copyData(self.snapshot, self.tank.model, self.tank.data)
        truth = to_json({"stamp_ns": stamp_ns, "fish": truth_to_json(self.tank.truth.fish())})
        self._job = (seq, stamp_ns, truth)
        self._idle.clear()
        self._go.set()
        return True

    def _run(self) -> None:
        # A render is bulk work: at the physics loop's real-time priority it would hold the
        # loop's CPU (and Zenoh's sender) for a whole frame.
        as_bulk_thread()
        cfg = self.tank.cfg
        camera = WristCamera(self.tank.model, self.snapshot, cfg.robot.camera, cfg.robot.camera_noise,
                             cfg.sim.tank.water_z, np.random.default_rng(self.tank.seed))
        try:
            while not self._stop.is_set():
                if not self._go.wait(0.1):
                    continue
                self._go.clear()
                seq, stamp_ns, truth = self._job
                self.publish(seq, stamp_ns, truth, camera.capture(stamp_ns))
                self._idle.set()
        except BaseException as err:     # surfaced by the loop: a dead camera is not silent
            self.error = err
        finally:
            camera.close()

    def close(self, patience_s: float = CLOSE_PATIENCE_S) -> None:
        """Stop the thread and wait for it: its renderer must be done with the model before the
        tank is freed. A low-priority render can starve behind another real-time process on
        the same CPU (two cells on one machine): wait, and say so, rather than free it mid-frame."""
        self._stop.set()
        waited = 0.0
        while self._thread.is_alive() and waited < patience_s:
            step = min(5.0, patience_s - waited)
            self._thread.join(timeout=step)
            waited += step
            if self._thread.is_alive():
                progress(f"sim: waiting for the camera thread to finish its frame ({waited:.0f} s)")
        if self._thread.is_alive():
            raise RuntimeError(f"sim: the camera thread did not finish within {patience_s:.0f} s")


def episodes_log(report: Path) -> Path:
    """Where `run` appends each finished episode's figures (one JSON line) beside its report."""
    return report.with_name(report.stem + ".episodes.jsonl")


class SimNode:
    """Runs seeded episodes of the simulated cell on one Zenoh session."""

    def __init__(self, cfg: CellConfig, session: zenoh.Session, realtime: bool = True,
                 viewer: bool = False):
        """viewer: open MuJoCo's interactive viewer on the tank (needs a display)."""
        self.cfg, self.session, self.realtime = cfg, session, realtime
        if viewer and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            raise DyngraspError("sim --viewer needs a display (DISPLAY or WAYLAND_DISPLAY is unset); "
                                "use eval catch --video or --rerun to see a headless run")
        self.viewer = viewer
        self.keys = CellKeys(cfg.name, cfg.service.camera)
        self.stop = threading.Event()
        self.commands = Inbox(msg.decoder(msg.JointCommand),
                              precheck=lambda data: msg.check_header(data, msg.JointCommand))
        self._events: deque = deque()
        self.malformed_events = 0
        s, k = session, self.keys
        self._triggered = threading.Event()     # a frame asked for (robot.camera.trigger)
        self._subs = [s.declare_subscriber(k.robot_command, self.commands),
                      s.declare_subscriber(k.events, self._on_event),
                      s.declare_subscriber(k.camera_trigger, lambda _: self._triggered.set())]
        self._pub_state = s.declare_publisher(k.robot_state, encoding=msg.RobotState.encoding(),
                                              congestion_control=zenoh.CongestionControl.DROP,
                                              express=True, priority=zenoh.Priority.REAL_TIME)
        self._pub_rgbd = s.declare_publisher(k.rgbd, encoding=msg.RgbdFrame.encoding(),
                                             congestion_control=zenoh.CongestionControl.DROP)
        self._pub_truth = s.declare_publisher(k.truth, encoding=JSON)
        self._pub_events = s.declare_publisher(k.sim_events, encoding=JSON)
        self._token = s.liveliness().declare_token(k.alive("robot"))
        self.clock_s = 0.0
        self.watchdog_holds = self.overruns = self.frames_skipped = self.stale_commands = 0
        self.runs: list = []

    def _on_event(self, sample: zenoh.Sample) -> None:
        try:
            e = from_json(sample.payload.to_bytes())
            self._events.append((str(e["kind"]), float(e["time_s"]), dict(e.get("data", {}))))
        except (MessageError, KeyError, TypeError, ValueError):
            self.malformed_events += 1

    def wait_for(self, components: list[str], timeout_s: float) -> None:
        """Block until the named nodes' liveliness tokens are up (so no sample is missed)."""
        wait_alive(self.session, self.keys, components, timeout_s, self.stop)

    def run_episode(self, seed: int, time_limit_s: float) -> dict:
        cfg = self.cfg
        tank = FishTank(cfg, seed=seed)
        state_period = 1.0 / cfg.service.state_rate_hz
        steps = max(1, int(round(state_period / tank.dt_s)))
        cam_period = 1.0 / cfg.robot.camera.rate_hz
        free_run = cfg.robot.camera.trigger == "free"
        offset = self.clock_s + EPISODE_GAP_S
        referee = Referee(tank, clock_offset_s=offset)
        self._events.clear()
        self.commands.take()            # a command from the last episode is not for this one
        holding, seq, next_frame = True, 0, 0.0
        frames = FrameWorker(tank, self._publish_frame)
        view = None
        if self.viewer:
            import mujoco.viewer

            view = mujoco.viewer.launch_passive(tank.model, tank.data)
            print(f"sim: viewer open on {os.environ.get('DISPLAY') or os.environ.get('WAYLAND_DISPLAY')}",
                  file=sys.stderr, flush=True)
        wall0 = started = time.perf_counter()
        self._publish_event("episode_started", offset, seed=seed, fish=cfg.sim.fish.count)
        try:
            while tank.time_s < time_limit_s and tank.fish_remaining() > 0 and not self.stop.is_set():
                now = offset + tank.time_s
                self.clock_s = now
                stamp_ns = int(round(now * 1e9))
                got = self.commands.take()
                if got is not None and now - got[0].stamp_ns * 1e-9 > cfg.service.command_stale_s:
                    self.stale_commands += 1     # answers an old state (or another episode's)
                    got = None
                if got is not None:
                    header, cmd = got
                    self._last_cmd = (header.stamp_ns * 1e-9, cmd)
                    tank.arm.command(cmd.q, cmd.qd)
                    tank.gripper.command_width(float(cmd.gripper[0]))
                    holding = False
                elif not holding and (now - self._last_cmd[0]) > cfg.service.command_stale_s:
                    tank.arm.hold()      # the watchdog: stale commands never move the arm
                    holding = True
                    self.watchdog_holds += 1
                if tank.time_s >= next_frame and (free_run or self._triggered.is_set()):
                    # Free: on the camera's clock. Triggered: when asked, at most at its rate.
                    if frames.error is not None:
                        raise RuntimeError(f"sim: the camera thread failed: {frames.error!r}")
                    if frames.offer(seq, stamp_ns):
                        next_frame = next_frame + cam_period if free_run else tank.time_s + cam_period
                        self._triggered.clear()    # a trigger is spent only on a frame that renders
                    elif free_run:
                        next_frame += cam_period   # free-running, that frame is skipped (counted)
                self._pub_state.put(msg.encode(msg.RobotState(tank.arm.q, tank.arm.qd,
                                                              np.array([tank.gripper.width])),
                                               seq, stamp_ns, "base"))
                seq += 1
                while self._events:
                    referee.on_event(*self._events.popleft())
                caught_before = len(tank.caught_log)
                tank.step(steps)
                referee.after_step()
                for _, fish in tank.caught_log[caught_before:]:
                    self._publish_event("caught", offset + tank.time_s, fish=fish,
                                        caught=len(referee.result.caught_fish))
                if view is not None and seq % 16 == 0:       # ~30 Hz at 500 Hz states
                    view.sync()
                if self.realtime:
                    ahead = tank.time_s - (time.perf_counter() - wall0)
                    if ahead > 0:
                        time.sleep(ahead)
                    else:
                        # Behind, at real-time priority, the loop would never sleep and its own
                        # renderer (a lower priority) would get no CPU: a moment each step.
                        time.sleep(BEHIND_YIELD_S)
                    if ahead < -MAX_LAG_S:
                        # Frozen or starved: go on in real time from here rather than race to catch up.
                        wall0 -= ahead
                        self.overruns += 1
            run = referee.finish(time.perf_counter() - started)
            result = run.summary()
        finally:
            if view is not None:
                view.close()
            frames.close()
            self.frames_skipped += frames.skipped
            tank.close()
        self.clock_s = offset + tank.time_s
        # The per-attempt lists (times to grasp) stay out of the event: its figures are per episode.
        self._publish_event("episode_finished", self.clock_s, **{k: v for k, v in result.items()
                                                                  if not isinstance(v, list)})
        self.runs.append(run)
        return result

    def _publish_frame(self, seq: int, stamp_ns: int, truth: bytes, frame) -> None:
        self._pub_truth.put(truth)      # first: the oracle looks it up by the frame's stamp
        self._pub_rgbd.put(msg.encode(msg.RgbdFrame(frame.rgb, frame.depth, frame.K, frame.base_T_cam),
                                      seq, stamp_ns, f"{self.cfg.service.camera}_optical"))

    def _publish_event(self, kind: str, time_s: float, **data) -> None:
        self._pub_events.put(to_json({"kind": kind, "time_s": time_s, "data": data}))

    def run(self, episodes: int, seed: int, time_limit_s: float, report: Path | None,
            html_dir: Path | None = None) -> dict:
        results = []
        self._last_cmd = (0.0, None)
        for k in range(episodes):
            if self.stop.is_set():
                break
            ep = self.run_episode(seed + k, time_limit_s)
            results.append(ep)
            if report is not None:   # finished episodes survive this process (demo restarts it)
                with episodes_log(report).open("a") as f:
                    f.write(json.dumps(ep) + "\n")
            progress(f"sim: episode {k + 1}/{episodes} (seed {seed + k}): caught {ep['fish_caught']}/"
                     f"{ep['fish']} fish, {ep['catches']}/{ep['attempts']} attempts, "
                     f"{ep['sim_s']:.0f} s simulated in {ep['wall_s']:.0f} s")
        c = self.cfg.controller
        summary = aggregate(results, {"seed": seed, "fish": self.cfg.sim.fish.count,
                                      "speed_scale": self.cfg.sim.fish.speed_scale,
                                      "friction": self.cfg.sim.fish.friction,
                                      "perception": c.perception, "tracker": c.tracker,
                                      "predictor": c.predictor, "time_limit_s": time_limit_s,
                                      "watchdog_holds": self.watchdog_holds,
                                      "realtime_overruns": self.overruns,
                                      "frames_skipped": self.frames_skipped,
                                      "stale_commands": self.stale_commands,
                                      "malformed_commands": self.commands.malformed,
                                      "malformed_events": self.malformed_events})
        if report is not None:
            report.parent.mkdir(parents=True, exist_ok=True)
            report.write_text(json.dumps(summary, indent=1))
        if html_dir is not None:
            from dyngrasp.eval.report import write_catch_report

            progress(f"sim: report {write_catch_report(html_dir, summary, self.runs)}")
        return summary

    def close(self) -> None:
        self._token.undeclare()
        for s in self._subs:
            s.undeclare()
        for p in (self._pub_state, self._pub_rgbd, self._pub_truth, self._pub_events):
            p.undeclare()   # before the session closes, not at the interpreter's exit
