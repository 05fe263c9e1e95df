"""The cell as real processes on loopback: commands, parameters, bad input and faults."""

from __future__ import annotations

import json
import os
import signal
import time

import numpy as np
import pytest

from dyngrasp.exceptions import DyngraspError
from dyngrasp.service import messages as msg
from dyngrasp.service.client import CellClient
from tests.service.cell import Cell, wait_until

pytestmark = pytest.mark.service


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    c = Cell(tmp_path_factory.mktemp("cell"))
    for name in ("sim", "control", "perceive"):
        c.start(name)
    client = CellClient(c.cfg.service, c.cfg.name)
    try:
        wait_until(lambda: _status(client), 60, "the controller's first status")
        yield c, client
    finally:
        client.close()
        codes = c.close()
        assert codes == {"sim": 0, "control": 0, "perceive": 0}, codes


def _status(client: CellClient) -> dict | None:
    try:
        return client.status(timeout_s=1.0)
    except DyngraspError:
        return None


def _healthy(client: CellClient) -> bool:
    s = _status(client)
    return bool(s and s["inputs"]["robot"]["ok"] and s["inputs"]["perception"]["ok"])


def _joints(client: CellClient) -> np.ndarray:
    payload = next(client.samples("robot/state", 1, 3.0))
    return msg.decode(payload)[1].q


def test_status_reports_the_inputs_and_counters(cell):
    _, client = cell
    wait_until(lambda: _healthy(client), 30, "robot and perception inputs healthy")
    s = client.status()
    assert s["robot"] == "rizon4" and s["state"] in ("ready", "tracking", "grasping", "lifting", "transport")
    assert set(s["counters"]) >= {"attempts", "delivered", "missed", "tracks"}
    assert s["servo"]["ticks"] > 0
    # Capture to command, on the robot's clock, once grasps have come in: a frame is always
    # used after it was captured (its size is the demo's figure, not a test's: a fresh
    # machine's first frames wait for compilation).
    wait_until(lambda: (_status(client) or {}).get("inputs", {}).get("perception", {})
               .get("frame_to_command_ms_p95") is not None, 30, "a frame used by a command")
    perception = client.status()["inputs"]["perception"]
    f2c = perception["frame_to_command_ms_p95"]
    assert np.isfinite(f2c) and f2c > 0
    # Its parts: a frame reaches Algorithm 1 before a command uses it, and its compute is in
    # there (each figure is a bin's upper edge: 1 ms bins).
    lat = perception["latency_ms"]
    assert 0 < lat["compute_p50"] <= lat["arrival_p50"] + 1 <= lat["frame_to_command_p50"] + 2
    assert lat["frame_to_command_p50"] <= lat["frame_to_command_p95"]
    assert 0 < lat["take_in_p50"] < lat["frame_to_command_p50"]


def test_the_controller_tracks_and_attempts(cell):
    _, client = cell
    wait_until(lambda: (_status(client) or {}).get("counters", {}).get("attempts", 0) >= 1, 90,
               "a first attempt")


def test_config_get_and_validated_set(cell):
    _, client = cell
    cfg = client.call("controller/config")
    assert cfg["trigger_distance_m"] == pytest.approx(0.055)
    with pytest.raises(DyngraspError, match="trigger_angle_deg"):
        client.call("controller/config", {"trigger_angle_deg": -5})
    with pytest.raises(DyngraspError, match="predictor: needs a daemon restart"):
        client.call("controller/config", {"predictor": "momentum"})
    with pytest.raises(DyngraspError, match="unknown field"):
        client.call("controller/config", {"no_such_field": 1})
    assert client.call("controller/config", {"trigger_angle_deg": 19.0})["trigger_angle_deg"] == 19.0
    assert client.call("controller/config")["trigger_angle_deg"] == 19.0
    client.call("controller/config", {"trigger_angle_deg": 20.0})


def test_unknown_command_is_refused(cell):
    _, client = cell
    with pytest.raises(DyngraspError, match="unknown command 'dance'"):
        client.call("controller/cmd/dance")


def test_stop_holds_the_arm_and_activate_resumes(cell):
    _, client = cell
    reply = client.call("controller/cmd/stop")
    assert reply["stopped"] and not reply["active"]
    wait_until(lambda: np.abs(msg.decode(next(client.samples("robot/state", 1, 3.0)))[1].qd).max() < 0.01,
               10, "the arm at rest after stop")
    q0 = _joints(client)
    time.sleep(1.0)
    assert np.abs(_joints(client) - q0).max() < 2e-3
    assert client.call("controller/cmd/activate")["active"]


def test_malformed_messages_are_counted_and_dropped(cell):
    _, client = cell
    before = client.status()["inputs"]
    for key, junk in (("robot/state", b"garbage"), ("perception/grasps", b"DGRP" + b"\0" * 40),
                      ("robot/state", msg.encode(msg.Grasps(np.zeros((0, 17)), np.zeros((0, 3), np.float32),
                                                            np.eye(4), np.zeros(1), np.zeros((0, 10))), 0, 0))):
        client.session.put(client.key(key), junk)
    after = wait_until(lambda: (s := _status(client)) and s["inputs"]["robot"]["malformed"]
                       >= before["robot"]["malformed"] + 2 and s, 10, "malformed counts")
    assert after["inputs"]["perception"]["malformed"] >= before["perception"]["malformed"] + 1
    assert "expected RobotState" in after["inputs"]["robot"]["last_error"]  # header checked on arrival
    assert after["inputs"]["robot"]["ok"]


def _perception_status(client: CellClient) -> dict:
    return json.loads(next(client.samples("perception/status", 1, 5.0)))


def test_the_camera_renders_the_frames_perception_asks_for(cell):
    _, client = cell
    wait_until(lambda: _healthy(client), 30, "robot and perception inputs healthy")
    a = _perception_status(client)
    time.sleep(2.0)
    b = _perception_status(client)
    asked, got = b["triggers"] - a["triggers"], b["frames"] - a["frames"]
    assert asked >= 5, (a, b)
    # Each frame was asked for: none more, none overwritten while perception was busy.
    assert got <= asked + 1 and b["dropped"] == a["dropped"], (a, b)


def test_perception_killed_then_restarted(cell):
    c, client = cell
    os.kill(c.procs["perceive"].pid, signal.SIGKILL)
    c.procs["perceive"].wait()
    s = wait_until(lambda: (s := _status(client)) and not s["inputs"]["perception"]["ok"] and s, 10,
                   "perception reported stale")
    assert s["state"] != "tracking"
    # Nobody asks, the triggered camera is silent; the restarted node asks again (below).
    assert list(client.samples("camera/wrist/rgbd", 1, 1.0)) == []
    tracks = s["counters"]["tracks"]
    c.start("perceive")
    wait_until(lambda: _healthy(client), 60, "perception back")
    wait_until(lambda: client.status()["counters"]["tracks"] > tracks, 30, "a target re-acquired")


def test_robot_frozen_then_resumed(cell):
    c, client = cell
    sim = c.procs["sim"]
    restarts = client.status()["servo"]["restarts"]
    os.kill(sim.pid, signal.SIGSTOP)
    try:
        wait_until(lambda: (s := _status(client)) and not s["inputs"]["robot"]["ok"], 10,
                   "robot reported stale")
    finally:
        os.kill(sim.pid, signal.SIGCONT)
    s = wait_until(lambda: (s := _status(client)) and s["inputs"]["robot"]["ok"] and s, 20, "robot back")
    assert s["servo"]["restarts"] == restarts + 1   # re-seeded from the measured state


def test_the_daemon_answers_while_the_robot_process_is_down_and_the_robot_rejoins(cell):
    """The controller daemon is the cell's rendezvous: with the robot process killed, status
    still answers (within 2 s), and a restarted robot process joins again."""
    import time

    c, client = cell
    os.kill(c.procs["sim"].pid, signal.SIGKILL)
    c.procs["sim"].wait()
    wait_until(lambda: (s := _status(client)) and not s["inputs"]["robot"]["ok"], 10, "robot reported stale")
    t0 = time.monotonic()
    s = client.status(timeout_s=2.0)
    assert time.monotonic() - t0 < 2.0 and s["state"] == "ready"
    c.start("sim")
    wait_until(lambda: (s := _status(client)) and s["inputs"]["robot"]["ok"], 60, "the robot process back")
