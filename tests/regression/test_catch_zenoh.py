"""The main job as a regression: `dyngrasp demo`, three processes over Zenoh on loopback.

With `--perception oracle` (the demo's default is learned): the processes, the wire and the
servo are what this checks, and the oracle's catch rate keeps the floor meaningful on a starved
machine (the learned default caught 2/3 fish, 2/6 attempts in 60 s here, 2026-12-15; the
learned path's own regressions are in-process, `test_tracking_learned.py`).
The same tank as the in-process oracle episodes; the processes run in real time and
asynchronously, so the figures vary from run to run. Measured on seed 1 (three runs on the
2-core machine, before grasp targets were kept 6 cm off the walls): 3/3 fish each time, 3/5
attempts each time; seeds 0-1 since: 6/6 fish and 6/7 attempts in each of two runs. The controller is starved of CPU
there (tick p50 ~0.9 ms in the cell against ~0.37 ms alone), which costs attempts, so the floor
on attempt success is set low; catching at least 2 of the 3 fish is the check. The episode
may run 90 s: it ends when the last fish is caught (~40 s on a quiet machine), and on a starved
one (2026-12-13, a fresh-clone run: controller tick p99 21 ms, half the robot states skipped)
one fish in 60 s was seen.
"""

import json
import subprocess
import sys

import pytest

from tests.service.cell import free_endpoint

pytestmark = [pytest.mark.regression, pytest.mark.service]

# Two episodes: a real-time run is not a replay, and now and then a seed's fish end up where
# the arm does not reach (seen: seed 1 alone caught 1 of 3 in 90 s with no track after 14 s,
# perception at 29 Hz, in about one run of five; lockstep catches all three).
SEED, EPISODES, FISH, TIME_LIMIT_S = 1, 2, 3, 90.0
MIN_FISH_CAUGHT = 4   # of 6
MIN_ATTEMPT_SUCCESS = 0.3


def test_demo_over_zenoh_catches_fish(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "dyngrasp.cli", "demo", "--perception", "oracle", "--episodes", str(EPISODES), "--seed", str(SEED),
         "--fish", str(FISH), "--time-limit", str(TIME_LIMIT_S), "--endpoint", free_endpoint(),
         "--out", str(tmp_path), "--json"], capture_output=True, text=True, timeout=480)
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    keys = {"episodes", "attempts", "catches", "attempt_success_rate", "object_success_rate",
            "time_to_grasp_s_median", "failures", "lost_tracks", "realtime_factor", "per_episode",
            "controller_states_skipped_rate", "controller_deadline_miss_rate",
            "controller_tick_us_p99", "perception_hz", "frame_to_command_ms_p95", "node_restarts",
            "latency_ms"}
    assert keys <= set(result)
    lat = result["latency_ms"]
    assert 0 < lat["compute_p95"] <= lat["arrival_p95"] + 1 <= lat["frame_to_command_p95"] + 2
    caught = sum(e["fish_caught"] for e in result["per_episode"])
    assert len(result["per_episode"]) == EPISODES and caught >= MIN_FISH_CAUGHT, done.stderr[-3000:]
    assert result["attempt_success_rate"] >= MIN_ATTEMPT_SUCCESS
    assert result["malformed_commands"] == 0 and result["node_restarts"] == 0
    assert result["controller_ticks"] > 1000 and result["perception_hz"] > 1
    assert "caught fish" in done.stderr      # live progress was shown
    assert (tmp_path / "report" / "index.html").stat().st_size > 0


def _demo_with_a_kill(tmp_path, node: str, episodes: int, fish: int, time_limit_s: float):
    """Run the demo and kill -9 the `node` process once it has served for 3 s; (rc, result, stderr)."""
    import os
    import signal
    import time

    demo = subprocess.Popen(
        [sys.executable, "-m", "dyngrasp.cli", "demo", "--perception", "oracle", "--episodes", str(episodes),
         "--seed", "0", "--fish", str(fish), "--time-limit", str(time_limit_s), "--endpoint", free_endpoint(),
         "--out", str(tmp_path), "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        started = None
        killed = False
        while not killed and time.monotonic() < deadline and demo.poll() is None:
            time.sleep(1.0)
            found = subprocess.run(["pgrep", "-f", f"dyngrasp.cli {node} --config {tmp_path}"],
                                   capture_output=True, text=True).stdout.split()
            if not found:
                continue
            started = started or time.monotonic()
            if time.monotonic() - started < 3.0:   # up and serving for a moment first
                continue
            try:
                os.kill(int(found[0]), signal.SIGKILL)
                killed = True
            except ProcessLookupError:   # it went between the lookup and the kill: look again
                continue
        assert killed, f"no {node} process to kill"
        out, err = demo.communicate(timeout=300)
    finally:
        if demo.poll() is None:
            demo.kill()
    assert demo.returncode == 0, err[-3000:]
    return json.loads(out.strip().splitlines()[-1]), err


def test_a_killed_perception_node_is_restarted_and_the_demo_finishes(tmp_path):
    """kill -9 of the perception process mid-episode: the demo starts it again, counts it, and
    ends with rc 0 (the controller stops approaching while perception is stale)."""
    result, err = _demo_with_a_kill(tmp_path, "perceive", 1, 4, 40)
    assert result["node_restarts"] == 1 and result["node_restarts_by_node"]["perceive"] == 1
    assert "restarting it (1/3)" in err


def test_a_killed_robot_process_is_restarted_on_the_episodes_it_had_not_finished(tmp_path):
    """kill -9 of the sim (the robot process) in its first episode: the demo starts it again on
    both episodes (the interrupted one over from its seed), the controller re-seeds from the new
    robot state, and the figures cover the two episodes."""
    result, err = _demo_with_a_kill(tmp_path, "sim", 2, 2, 15)
    assert result["node_restarts_by_node"]["sim"] == 1 and result["episodes_restarted"] == 1
    assert result["episodes"] == 2 and [e["seed"] for e in result["per_episode"]] == [0, 1]
    assert "sim exited" in err and result["frame_to_command_ms_p95"] is not None
