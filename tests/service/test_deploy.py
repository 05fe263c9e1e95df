"""The shipped systemd units: each restarts its node on failure and starts a command that the
CLI accepts."""

import configparser
import shlex
from pathlib import Path

import pytest

from dyngrasp.cli import build_parser
from dyngrasp.paths import REPO_ROOT

UNITS = sorted((REPO_ROOT / "deploy" / "systemd").glob("dyngrasp-*.service"))


def _unit(path: Path) -> configparser.ConfigParser:
    p = configparser.ConfigParser(strict=False, interpolation=None)
    p.optionxform = str
    p.read(path)
    return p


def test_there_is_a_unit_per_node():
    assert {p.stem for p in UNITS} == {"dyngrasp-control", "dyngrasp-perceive", "dyngrasp-robot"}


@pytest.mark.parametrize("path", UNITS, ids=lambda p: p.stem)
def test_each_unit_restarts_on_failure_and_runs_a_valid_command(path):
    unit = _unit(path)
    assert unit["Service"]["Restart"] == "on-failure"
    assert unit["Service"]["KillSignal"] == "SIGTERM"
    argv = shlex.split(unit["Service"]["ExecStart"])
    assert argv[0].endswith("/.venv/bin/dyngrasp")
    args = build_parser().parse_args(argv[1:])   # argparse exits on an unknown flag
    assert args.config == "/etc/dyngrasp/cell.yaml"
    assert "StartLimitBurst" not in unit["Service"]   # a [Unit] setting


@pytest.mark.parametrize("stem", ["dyngrasp-control", "dyngrasp-robot"])
def test_the_real_time_nodes_may_ask_for_the_default_priority(stem):
    from dyngrasp.config import CpuBudgetConfig

    unit = _unit(REPO_ROOT / "deploy" / "systemd" / f"{stem}.service")
    assert int(unit["Service"]["LimitRTPRIO"]) >= CpuBudgetConfig().realtime_priority
