"""`dyngrasp.client`: talking to a running cell from Python or the command line.

    with CellClient(CellConfig().service, "rizon4") as cell:
        print(cell.status()["state"])
        cell.call("controller/cmd/stop")
"""

from __future__ import annotations

import os
import queue
import time
from typing import Iterator

import zenoh

from dyngrasp.config import ServiceConfig
from dyngrasp.exceptions import DyngraspError, MessageError
from dyngrasp.service import messages as msg
from dyngrasp.service.keys import CellKeys
from dyngrasp.service.session import from_json, open_session, to_json


def describe(payload: bytes) -> str:
    """One line for any dyngrasp message: binary ones by their header and array shapes, JSON as is."""
    if payload[:4] == msg.MAGIC:
        try:
            header, body = msg.decode(payload)
        except MessageError as err:
            return f"<malformed: {err}>"
        arrays = ", ".join(f"{name}{tuple(getattr(body, name).shape)}" for name, _, _ in body.FIELDS)
        return (f"{type(body).__name__} seq={header.seq} stamp={header.stamp_ns * 1e-9:.3f}s "
                f"frame={header.frame_id!r} {arrays}")
    try:
        return payload.decode()
    except UnicodeDecodeError:
        return f"<{len(payload)} bytes, not a dyngrasp message>"


class CellClient:
    """A Zenoh session attached to one cell; keys may be given relative to `dyngrasp/<robot>/`."""

    def __init__(self, service: ServiceConfig, robot: str, session: zenoh.Session | None = None,
                 user: str | None = None, password: str | None = None):
        """user/password: for a cell with authentication (default: DYNGRASP_USER/PASSWORD)."""
        self.keys = CellKeys(robot, service.camera)
        self._own = session is None
        self.session = session or open_session(
            service, robot=robot, user=user or os.environ.get("DYNGRASP_USER"),
            password=password or os.environ.get("DYNGRASP_PASSWORD"))

    def key(self, key: str) -> str:
        return key if key.startswith("dyngrasp/") else f"{self.keys.prefix}/{key}"

    def call(self, key: str, payload: dict | None = None, timeout_s: float = 3.0) -> dict:
        """Query a queryable (a command or controller/config) and return its JSON answer."""
        body = to_json(payload) if payload is not None else None
        replies = list(self.session.get(self.key(key), payload=body, timeout=timeout_s))
        if not replies:
            raise DyngraspError(f"no answer from {self.key(key)} within {timeout_s} s: is the "
                                "controller running on this network?")
        reply = replies[0]
        if reply.ok is None:
            raise DyngraspError(f"{self.key(key)} refused: {from_json(reply.err.payload.to_bytes())['error']}")
        return from_json(reply.ok.payload.to_bytes())

    def samples(self, key: str, count: int, timeout_s: float) -> Iterator[bytes]:
        """Up to `count` payloads published on key, waiting at most timeout_s in all."""
        q: queue.Queue = queue.Queue()
        sub = self.session.declare_subscriber(self.key(key), lambda s: q.put(s.payload.to_bytes()))
        deadline = time.monotonic() + timeout_s
        try:
            for _ in range(count):
                left = deadline - time.monotonic()
                if left <= 0:
                    return
                try:
                    yield q.get(timeout=left)
                except queue.Empty:
                    return
        finally:
            sub.undeclare()

    def status(self, timeout_s: float = 3.0) -> dict:
        for payload in self.samples(self.keys.status, 1, timeout_s):
            return from_json(payload)
        raise DyngraspError(f"no status on {self.keys.status} within {timeout_s} s: is the "
                            "controller running on this network?")

    def close(self) -> None:
        if self._own:
            self.session.close()

    def __enter__(self) -> "CellClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
