"""The examples run: the saved-frame detector example and the minimal robot process."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from dyngrasp.config import CellConfig
from tests.service.cell import free_endpoint, wait_until

ROOT = Path(__file__).resolve().parents[1]


def test_grasps_from_saved_frame(tmp_path):
    from examples.grasps_from_saved_frame import main, save_sim_frame

    frame = save_sim_frame(tmp_path / "frame.npz")
    assert main(frame) >= 1
    assert main(frame, "learned") >= 1


def test_track_grasps_follows_a_fish():
    from examples.track_grasps import main

    assert main(frames=12) >= 6


@pytest.mark.service
def test_the_minimal_robot_process_is_driven_by_the_controller(tmp_path):
    endpoint = free_endpoint()
    cell = tmp_path / "cell.json"
    cfg = CellConfig().model_dump()
    cfg["service"]["endpoint"] = endpoint
    cell.write_text(json.dumps(cfg))
    log = tmp_path / "control.log"
    with log.open("w") as err:
        control = subprocess.Popen([sys.executable, "-m", "dyngrasp.cli", "control", "--config", str(cell)],
                                   stderr=err)
    try:
        # The robot runs 6 s: start it once the controller is up (its imports and first numba
        # loads take seconds on a loaded machine), so the count measures answers, not start-up.
        wait_until(lambda: "control: up on" in log.read_text(), 60, "the controller up")
        done = subprocess.run([sys.executable, str(ROOT / "examples" / "robot_process.py"),
                               "--endpoint", endpoint, "--seconds", "6"],
                              capture_output=True, text=True, timeout=60, cwd=ROOT)
    finally:
        control.terminate()
        assert control.wait(timeout=15) == 0
    assert done.returncode == 0, done.stderr
    applied = int(done.stdout.split("robot: ")[1].split()[0])
    assert applied > 500, done.stdout        # the controller answered its states
