"""TLS on loopback with certificates made at test time: a client that trusts the cell's CA sees
it, one that does not sees nothing."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from dyngrasp.config import CellConfig, parse_config
from dyngrasp.exceptions import ConfigError, DyngraspError
from dyngrasp.service.client import CellClient
from tests.service.cell import Cell, free_endpoint, wait_until

pytestmark = [pytest.mark.service,
              pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl CLI")]


def make_certificates(d) -> dict:
    def run(*args):
        subprocess.run(["openssl", *args], cwd=d, check=True, capture_output=True)

    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem",
        "-days", "1", "-subj", "/CN=dyngrasp-test-ca")
    run("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "node.key", "-out", "node.csr",
        "-subj", "/CN=localhost")
    (d / "ext.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\nbasicConstraints=CA:FALSE\n"
                               "extendedKeyUsage=serverAuth,clientAuth\n")
    run("x509", "-req", "-in", "node.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
        "-out", "node.pem", "-days", "1", "-extfile", "ext.cnf")
    return {"root_ca_certificate": str(d / "ca.pem"), "certificate": str(d / "node.pem"),
            "private_key": str(d / "node.key")}


def test_a_tls_endpoint_needs_a_root_ca():
    with pytest.raises(ConfigError, match="root_ca_certificate"):
        parse_config({"service": {"endpoint": "tls/127.0.0.1:7447"}})


def test_the_cell_over_tls(tmp_path):
    c = Cell(tmp_path, fish=1)
    d = c.cfg.model_dump()
    d["service"]["endpoint"] = free_endpoint().replace("tcp/", "tls/")
    d["service"]["tls"] = make_certificates(tmp_path)
    c.cfg = CellConfig.model_validate(d)
    c.path.write_text(json.dumps(d))
    c.ARGS = {**Cell.ARGS, "sim": ["--time-limit", "600", "--wait-for", "control"]}
    c.start("sim")
    c.start("control")
    try:
        with CellClient(c.cfg.service, c.cfg.name) as trusted:
            status = wait_until(lambda: (s := _status(trusted)) and s["inputs"]["robot"]["ok"] and s,
                                60, "status over TLS with the robot's state reaching the controller")
            assert status["servo"]["ticks"] > 0
        untrusting = c.cfg.service.model_copy(update={"tls": c.cfg.service.tls.model_copy(
            update={"root_ca_certificate": str(tmp_path / "node.pem")})})   # not the CA
        with CellClient(untrusting, c.cfg.name) as stranger:
            assert list(stranger.samples("robot/state", 1, 2.0)) == []
    finally:
        c.close_cleanly()


def _status(client):
    try:
        return client.status(timeout_s=1.0)
    except DyngraspError:
        return None
