"""The command line: every command documents an example; clear errors instead of tracebacks."""

import json
import os
import shutil
import subprocess
import sys

import pytest

from dyngrasp.cli import build_parser

COMMANDS = [["bench", "motion"], ["bench", "perception"], ["bench", "service"], ["bench", "labels"],
            ["eval", "catch"], ["eval", "grasps"], ["eval", "tracking"], ["data", "generate"],
            ["train", "geometry"], ["train", "distill"], ["train", "soup"], ["train", "association"],
            ["docs", "config"], ["demo"], ["sim"], ["perceive"], ["control"], ["router"], ["echo"], ["status"],
            ["call"]]


@pytest.mark.parametrize("words", COMMANDS, ids=" ".join)
def test_every_command_has_help_with_an_example(words, capsys):
    with pytest.raises(SystemExit) as done:
        build_parser().parse_args([*words, "--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    assert "example" in out and f"dyngrasp {' '.join(words)}" in out


def test_sim_viewer_without_a_display_is_a_clear_error():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run([sys.executable, "-m", "dyngrasp.cli", "sim", "--viewer", "--endpoint",
                           "tcp/127.0.0.1:7"], capture_output=True, text=True, env=env, timeout=60)
    assert done.returncode == 2
    assert "needs a display" in done.stderr and "Traceback" not in done.stderr


def test_association_tracker_without_learned_perception_is_a_clear_error():
    done = subprocess.run([sys.executable, "-m", "dyngrasp.cli", "eval", "catch", "--perception",
                           "analytic", "--tracker", "association", "--episodes", "1"], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    assert "perception: learned" in done.stderr and "Traceback" not in done.stderr


def test_eval_tracking_with_an_unknown_tracker_is_a_clear_error():
    done = subprocess.run([sys.executable, "-m", "dyngrasp.cli", "eval", "tracking", "--trackers",
                           "nearest,sort"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert "unknown ['sort']" in done.stderr and "Traceback" not in done.stderr


def test_eval_grasps_with_a_missing_mesh_folder_is_a_clear_error(tmp_path):
    done = subprocess.run([sys.executable, "-m", "dyngrasp.cli", "eval", "grasps", "--objects",
                           str(tmp_path / "nowhere"), "--scenes", "1"], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2
    assert "not a folder" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run (Debian: xvfb)")
def test_sim_viewer_opens_on_a_virtual_display(tmp_path):
    done = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", sys.executable, "-m",
                           "dyngrasp.cli", "sim", "--viewer", "--episodes", "1", "--fish", "2",
                           "--time-limit", "2", "--endpoint", "tcp/127.0.0.1:7563", "--report",
                           str(tmp_path / "sim.json")], capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "viewer open" in done.stderr and "Traceback" not in done.stderr
    assert (tmp_path / "sim.json").exists()


def test_eval_grasps_uses_the_bin_picking_preset_unless_given_a_config():
    done = subprocess.run([sys.executable, "-m", "dyngrasp.cli", "eval", "grasps", "--detector",
                           "learned", "--scenes", "1", "--per-scene", "2", "--top1-only", "--json"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout.strip().splitlines()[-1])["config"].endswith("configs/bin_picking.yaml")
    assert "bin-picking preset" in done.stderr
