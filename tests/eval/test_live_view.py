"""`eval catch --rerun FILE.rrd`: the recording holds the cloud, grasps, targets, TCP path and state."""

import subprocess
import sys
from pathlib import Path

import pytest

from dyngrasp.config import CellConfig
from dyngrasp.eval.catch import run_catch
from dyngrasp.presets import with_overrides

pytest.importorskip("rerun")


def test_rerun_recording_has_every_entity(tmp_path):
    path = tmp_path / "catch.rrd"
    run_catch(with_overrides(CellConfig(), count=1), 1, 0, 3.0, tmp_path / "runs", rerun=str(path))
    cli = Path(sys.executable).with_name("rerun")
    printed = subprocess.run([str(cli), "rrd", "print", str(path)], capture_output=True, text=True,
                             timeout=120).stdout
    for entity in ("world/cloud", "world/grasps", "world/tcp_path", "world/target", "world/predicted",
                   "world/pregrasp", "controller/state"):
        assert entity in printed, entity
