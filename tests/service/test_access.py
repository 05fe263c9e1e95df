"""Access control: on a cell with authentication, only the controller moves the arm and only
operators command or configure it. The same publishing by the `control` user does move the
arm, so the test can fail."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from dyngrasp.presets import with_overrides
from dyngrasp.exceptions import DyngraspError
from dyngrasp.paths import REPO_ROOT
from dyngrasp.service.access import read_users
from dyngrasp.service import messages as msg
from dyngrasp.service.client import CellClient
from tests.service.cell import Cell, push_commands, wait_until

pytestmark = pytest.mark.service

# The shipped example users file, comments and all, exactly as configs/cell.yaml names it.
USERS_FILE = REPO_ROOT / "configs" / "users.example.txt"
USERS = read_users(str(USERS_FILE))


@pytest.fixture(scope="module")
def secured(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("secured")
    users = USERS_FILE
    assert "#" in users.read_text()   # Zenoh's own parser refuses these lines: the cell must not
    c = Cell(tmp, fish=1)        # no perception runs: nothing is caught, the episode lasts
    d = c.cfg.model_dump()
    d["service"]["auth"] = {"users_file": str(users), "operators": ["operator"]}
    c.cfg = with_overrides(c.cfg.model_validate(d))
    c.path.write_text(json.dumps(c.cfg.model_dump()))
    c.ARGS = {**Cell.ARGS, "sim": ["--time-limit", "600", "--wait-for", "control"]}
    c.start("sim")
    c.start("control")
    clients = {u: CellClient(c.cfg.service, c.cfg.name, user=u, password=p) for u, p in USERS.items()
               if u in ("operator", "viewer", "control")}
    try:
        for name, client in clients.items():
            wait_until(lambda: _status(client), 60, f"status seen by {name}")
        yield c, clients
    finally:
        for cl in clients.values():
            cl.close()
        c.close()


def _status(client):
    try:
        return client.status(timeout_s=1.0)
    except DyngraspError:
        return None


def _q(client) -> np.ndarray:
    return msg.decode(next(client.samples("robot/state", 1, 3.0)))[1].q


def test_only_operators_command_and_configure(secured):
    _, clients = secured
    with pytest.raises(DyngraspError, match="no answer"):
        clients["viewer"].call("controller/cmd/stop", timeout_s=1.0)
    with pytest.raises(DyngraspError, match="no answer"):
        clients["viewer"].call("controller/config", {"trigger_angle_deg": 10.0}, timeout_s=1.0)
    assert clients["operator"].call("controller/config", {"trigger_angle_deg": 18.0})["trigger_angle_deg"] == 18.0
    assert clients["operator"].call("controller/cmd/activate")["active"]


def test_a_wrong_password_gets_nothing(secured):
    c, _ = secured
    with CellClient(c.cfg.service, c.cfg.name, user="viewer", password="wrong") as intruder:
        assert list(intruder.samples("robot/state", 1, 2.0)) == []


def test_only_the_controller_moves_the_arm(secured):
    c, clients = secured
    assert c.stop("control") == 0            # nothing else commands the arm now
    time.sleep(0.3)
    q0 = _q(clients["viewer"])
    target = q0.copy()
    target[0] += 0.3
    push_commands(clients["viewer"], target)
    assert np.abs(_q(clients["viewer"]) - q0).max() < 0.01, "a viewer moved the arm"
    push_commands(clients["control"], target)
    assert abs(_q(clients["viewer"])[0] - q0[0]) > 0.05, "the control user could not move the arm"


def test_the_shipped_secure_config_opens_sessions_with_its_users_file():
    """configs/cell.yaml as shipped (authentication on, the commented example users file):
    a node and a client authenticate, and what the robot user publishes reaches the viewer."""
    from dyngrasp.config import load_config
    from dyngrasp.service.session import open_session
    from tests.service.cell import free_endpoint

    cfg = load_config(REPO_ROOT / "configs" / "cell.yaml")
    assert cfg.service.auth.users_file is not None
    service = cfg.service.model_copy(update={"endpoint": free_endpoint(),
                                             "auth": cfg.service.auth.model_copy(update={
                                                 "users_file": str(REPO_ROOT / cfg.service.auth.users_file)})})
    node = open_session(service, listen=True, robot=cfg.name, user="robot", node=True)
    viewer = open_session(service, robot=cfg.name, user="viewer", password=USERS["viewer"])
    try:
        got = []
        sub = viewer.declare_subscriber(f"dyngrasp/{cfg.name}/probe", lambda s: got.append(s))
        deadline = time.monotonic() + 10
        while not got and time.monotonic() < deadline:
            node.put(f"dyngrasp/{cfg.name}/probe", b"x")
            time.sleep(0.1)
        sub.undeclare()
        assert got, "the viewer heard nothing from the robot user"
    finally:
        viewer.close()
        node.close()
