"""A cell whose robot process and controller meet only through a `dyngrasp router`."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from dyngrasp.config import CellConfig
from dyngrasp.exceptions import DyngraspError
from dyngrasp.service.client import CellClient
from tests.service.cell import Cell, free_endpoint, wait_until

pytestmark = pytest.mark.service


def test_robot_and_controller_through_a_router(tmp_path):
    router_ep = free_endpoint()
    router = subprocess.Popen([sys.executable, "-m", "dyngrasp.cli", "router", "--listen", router_ep])
    c = Cell(tmp_path, fish=1)
    robot_cfg = c.cfg.model_dump()
    robot_cfg["service"]["peers"] = [router_ep]          # the robot process joins the router
    robot_cfg["service"]["rendezvous"] = "robot"         # and is the cell's own meeting point
    c.path.write_text(json.dumps(robot_cfg))
    control_cfg = c.cfg.model_dump()
    control_cfg["service"]["endpoint"] = router_ep       # the controller knows only the router
    control_cfg["service"]["rendezvous"] = "robot"
    control_path = tmp_path / "control.json"
    control_path.write_text(json.dumps(control_cfg))
    c.ARGS = {**Cell.ARGS, "sim": ["--time-limit", "600", "--wait-for", "control"]}
    c.start("sim")
    control = subprocess.Popen([sys.executable, "-m", "dyngrasp.cli", "control", "--config", str(control_path)])
    service = CellConfig.model_validate(control_cfg).service
    try:
        with CellClient(service, c.cfg.name) as client:
            s = wait_until(lambda: _robot_ok(client), 60, "robot state reaching the controller via the router")
            assert s["servo"]["ticks"] > 0
    finally:
        control.terminate()
        assert control.wait(timeout=15) == 0
        c.close_cleanly()
        router.terminate()
        assert router.wait(timeout=15) == 0


def _robot_ok(client):
    try:
        s = client.status(timeout_s=1.0)
    except DyngraspError:
        return None
    return s if s["inputs"]["robot"]["ok"] else None
