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


def _bulk_thread_in_child(realtime_priority: int | None) -> dict:
    """The scheduling a thread started after the budget has, before and after as_bulk_thread."""
    code = ("import json, os, threading\n"
            "from dyngrasp.config import CpuBudgetConfig\n"
            "from dyngrasp.service.cpu import apply_cpu_budget, as_bulk_thread\n"
            f"got = apply_cpu_budget('sim', CpuBudgetConfig(realtime_priority={realtime_priority!r}, "
            "control_nice=0, affinity={}))\n"
            "seen = {}\n"
            "def bulk():\n"
            "    seen['before'] = os.sched_getscheduler(0)\n"
            "    as_bulk_thread()\n"
            "    seen['after'] = os.sched_getscheduler(0)\n"
            "    seen['prio'] = os.sched_getparam(0).sched_priority\n"
            "t = threading.Thread(target=bulk); t.start(); t.join()\n"
            "print(json.dumps({**got, **seen, 'main': os.sched_getscheduler(0), "
            "'main_prio': os.sched_getparam(0).sched_priority}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_bulk_thread_goes_below_its_real_time_process_and_the_loop_keeps_its_priority():
    got = _bulk_thread_in_child(20)
    if got.get("policy") != "SCHED_FIFO":
        pytest.skip("SCHED_FIFO not permitted here")
    assert got["before"] == os.SCHED_FIFO            # threads inherit the process's policy
    assert got["after"] == os.SCHED_FIFO and got["prio"] == 10
    assert got["main"] == os.SCHED_FIFO and got["main_prio"] == 20


def test_a_bulk_thread_of_a_normal_process_is_a_batch_thread():
    got = _bulk_thread_in_child(None)
    assert got["before"] == os.SCHED_OTHER and got["after"] == os.SCHED_BATCH
    assert got["main"] == os.SCHED_OTHER


def test_by_default_perception_goes_before_other_jobs_and_after_the_real_time_two():
    from dyngrasp.config import CpuBudgetConfig

    cfg = CpuBudgetConfig()
    assert cfg.realtime_priority is not None and cfg.perception_nice < 0
