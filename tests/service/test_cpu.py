"""The cell's CPU budget: perception yields to the controller; refusals are said, not fatal."""

import json
import os
import subprocess
import sys

import pytest


def _in_child(role: str, **cfg) -> dict:
    code = ("import json, os\n"
            "from dyngrasp.config import CpuBudgetConfig\n"
            "from dyngrasp.service.cpu import apply_cpu_budget\n"
            f"got = apply_cpu_budget({role!r}, CpuBudgetConfig(**{cfg!r}))\n"
            "print(json.dumps({**got, 'now_nice': os.nice(0), 'sched': os.sched_getscheduler(0)}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return {**json.loads(out.stdout.strip().splitlines()[-1]), "stderr": out.stderr}


def test_perception_can_run_nicer_and_runs_as_a_batch_job():
    got = _in_child("perceive", perception_nice=5)
    assert got["now_nice"] >= 5 and got["sched"] == os.SCHED_BATCH


def test_the_controller_asks_for_real_time_and_says_when_refused():
    got = _in_child("control", realtime_priority=10, control_nice=0)
    if got["policy"] == "SCHED_FIFO":
        assert got["sched"] == os.SCHED_FIFO
    else:
        assert "SCHED_FIFO refused" in got["stderr"] and got["sched"] == os.SCHED_OTHER


@pytest.mark.skipif(os.geteuid() == 0, reason="root may lower its niceness")
def test_a_refused_niceness_is_said_and_left():
    got = _in_child("control", control_nice=-5)
    assert got["now_nice"] == 0 and "not permitted" in got["stderr"]


def test_a_role_is_pinned_to_its_cpus_and_an_impossible_set_is_said():
    got = _in_child("control", affinity={"control": [0]})
    assert got["cpus"] == [0]
    got = _in_child("sim", affinity={"sim": [4096]})
    assert "CPU affinity [4096] refused" in got["stderr"] and got["cpus"] == sorted(os.sched_getaffinity(0))
    assert "cpus" not in _in_child("perceive", affinity={"sim": [0]})
