"""The main job as a regression: `dyngrasp demo`, three processes over Zenoh on loopback.

The same seed and tank as the in-process oracle episodes; the processes run in real time and
asynchronously, so the figures vary a little from run to run.
"""

import json
import subprocess
import sys

import pytest

from tests.service.cell import free_endpoint

pytestmark = [pytest.mark.regression, pytest.mark.service]

SEED, FISH, TIME_LIMIT_S = 0, 3, 60.0
MIN_FISH_CAUGHT = 2


def test_demo_over_zenoh_catches_fish(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "dyngrasp.cli", "demo", "--episodes", "1", "--seed", str(SEED),
         "--fish", str(FISH), "--time-limit", str(TIME_LIMIT_S), "--endpoint", free_endpoint(),
         "--out", str(tmp_path), "--json"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    keys = {"episodes", "attempts", "catches", "attempt_success_rate", "object_success_rate",
            "time_to_grasp_s_median", "failures", "lost_tracks", "realtime_factor", "per_episode"}
    assert keys <= set(result)
    caught = result["per_episode"][0]["fish_caught"]
    assert caught >= MIN_FISH_CAUGHT, done.stderr[-3000:]
    assert result["attempt_success_rate"] >= 0.6
    assert result["malformed_commands"] == 0
    assert "caught fish" in done.stderr      # live progress was shown
