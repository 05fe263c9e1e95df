"""Two cells on one Zenoh network: a command for one robot never moves the other."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dyngrasp.config import CellConfig
from dyngrasp.service import messages as msg
from dyngrasp.service.client import CellClient
from tests.service.cell import Cell, push_commands, wait_until

pytestmark = pytest.mark.service


def _q(client) -> np.ndarray | None:
    got = list(client.samples("robot/state", 1, 2.0))
    return msg.decode(got[0])[1].q if got else None


def test_no_cross_talk(tmp_path):
    a = Cell(tmp_path, fish=1, name="arm_a")
    b = Cell(tmp_path, fish=1, name="arm_b")
    for cell in (a, b):   # no controllers here: each robot process is its cell's rendezvous
        d = cell.cfg.model_dump()
        d["service"]["rendezvous"] = "robot"
        if cell is b:
            d["service"]["peers"] = [a.cfg.service.endpoint]   # one network, two robots
        cell.cfg = CellConfig.model_validate(d)
        cell.path.write_text(json.dumps(d))
    for cell in (a, b):
        cell.ARGS = {**Cell.ARGS, "sim": ["--time-limit", "600"]}
        cell.start("sim")
    ca = CellClient(a.cfg.service, "arm_a")
    cb = CellClient(a.cfg.service, "arm_b")                  # reaches arm_b through arm_a's endpoint
    try:
        qa0 = wait_until(lambda: _q(ca), 60, "arm_a state")
        qb0 = wait_until(lambda: _q(cb), 60, "arm_b state over the shared network")
        target = qa0.copy()
        target[0] += 0.3
        push_commands(ca, target)
        assert abs(_q(ca)[0] - qa0[0]) > 0.05, "arm_a did not follow its own command"
        assert np.abs(_q(cb) - qb0).max() < 0.01, "arm_a's command moved arm_b"
        push_commands(cb, target)
        assert abs(_q(cb)[0] - qb0[0]) > 0.05, "arm_b did not follow its own command"
    finally:
        ca.close()
        cb.close()
        try:
            a.close_cleanly()
        finally:
            b.close_cleanly()
