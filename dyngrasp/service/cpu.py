"""The cell's CPU budget, with what the OS offers: the controller and the robot process first
(SCHED_FIFO where permitted, niceness below 0, each on a CPU of its own; the robot process's
renderer a few real-time levels below its physics), perception after them (niceness,
SCHED_BATCH) and working on the newest frame only (its inbox keeps one), every other job on
the machine after perception. Refusals are said, never fatal."""

from __future__ import annotations

import os

from dyngrasp.config import CpuBudgetConfig
from dyngrasp.output import progress

FIRST = ("control", "sim")
BULK_LEVELS = 10   # real-time levels a bulk thread sits below its process


def apply_cpu_budget(role: str, cfg: CpuBudgetConfig) -> dict:
    """Set this process's scheduling for `role` (control, sim, perceive); returns what it got."""
    got: dict = {"role": role}
    nice = cfg.control_nice if role in FIRST else cfg.perception_nice if role == "perceive" else 0
    got["nice"] = _nice(role, nice)
    if role in FIRST and cfg.realtime_priority is not None:
        got["policy"] = _policy(role, "SCHED_FIFO", cfg.realtime_priority)
    elif role == "perceive" and cfg.perception_batch:
        got["policy"] = _policy(role, "SCHED_BATCH", 0)
    if role in cfg.affinity:
        got["cpus"] = _affinity(role, cfg.affinity[role])
    return got


def _affinity(role: str, cpus: list[int]) -> list[int]:
    try:
        os.sched_setaffinity(0, cpus)
    except (OSError, ValueError) as err:
        progress(f"{role}: CPU affinity {cpus} refused ({err}); running anywhere")
    return sorted(os.sched_getaffinity(0))


def _nice(role: str, value: int) -> int:
    current = os.nice(0)
    if value == current:
        return current
    try:
        return os.nice(value - current)
    except PermissionError:
        progress(f"{role}: niceness {value} not permitted (needs CAP_SYS_NICE); staying at {current}")
        return current


def _policy(role: str, name: str, priority: int) -> str:
    policy = getattr(os, name, None)
    if policy is None:
        progress(f"{role}: {name} not offered on this OS; normal scheduling")
        return "SCHED_OTHER"
    try:
        os.sched_setscheduler(0, policy, os.sched_param(priority))
        return name
    except (PermissionError, OSError) as err:
        progress(f"{role}: {name} refused ({err.strerror or err}); normal scheduling "
                 "(real-time priority needs root or CAP_SYS_NICE and an rtprio limit)")
        return "SCHED_OTHER"


def as_bulk_thread() -> None:
    """Put the calling thread (Linux keeps a policy per thread) below its process's other
    threads: a real-time process's bulk thread (the renderer) goes 10 real-time levels down,
    still above every normal process, so that no normal process can hold it while it holds the
    interpreter lock its loop needs; elsewhere it goes to SCHED_BATCH."""
    fifo, batch = getattr(os, "SCHED_FIFO", None), getattr(os, "SCHED_BATCH", None)
    try:
        if fifo is not None and os.sched_getscheduler(0) == fifo:
            prio = os.sched_getparam(0).sched_priority
            os.sched_setscheduler(0, fifo, os.sched_param(max(1, prio - BULK_LEVELS)))
        elif batch is not None:
            os.sched_setscheduler(0, batch, os.sched_param(0))
    except OSError as err:   # lowering one's own priority is always permitted; still, say it
        progress(f"a bulk thread kept its scheduling ({err})")
