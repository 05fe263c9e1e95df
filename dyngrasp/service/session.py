"""Opening Zenoh sessions for a cell, and the newest-only inbox every node reads from."""

from __future__ import annotations

import json
import threading
import time
from typing import Any, Callable, Generic, TypeVar

import zenoh

from dyngrasp.config import ServiceConfig
from dyngrasp.exceptions import ConfigError, MessageError
from dyngrasp.service.access import auth_settings

JSON = "application/json"
T = TypeVar("T")


def zenoh_config(service: ServiceConfig, listen: bool, robot: str = "rizon4",
                 user: str | None = None, password: str | None = None,
                 node: bool = False) -> zenoh.Config:
    """Peer mode, multicast scouting off: the node listening on `service.endpoint` is the
    rendezvous, every other node connects to it (and to the others it hears of through it).
    node: one of the cell's processes, which listens too; a client (any user) only connects."""
    c = zenoh.Config()
    c.insert_json5("mode", '"peer"')
    c.insert_json5("scouting/multicast/enabled", "false")
    host = service.endpoint.split("/", 1)[1].rsplit(":", 1)[0]
    proto = service.endpoint.split("/", 1)[0]
    if listen:
        c.insert_json5("listen/endpoints", json.dumps([service.endpoint]))
        c.insert_json5("connect/endpoints", json.dumps(list(service.peers)))
    else:
        # A node listens so that the others can reach it; a client only connects out, so that
        # every link it has is one it opened, on which its peer checked its credentials (a
        # client that listened, as any client logged in as a node's user once did, also took
        # links from the nodes, which it cannot authenticate: now and then it lost the race
        # and never heard the cell).
        c.insert_json5("listen/endpoints", json.dumps([f"{proto}/{host}:0"] if node else []))
        c.insert_json5("connect/endpoints", json.dumps([service.endpoint, *service.peers]))
    # A killed or frozen node is noticed within about a lease (Zenoh's default is 10 s).
    c.insert_json5("transport/link/tx/lease", str(service.liveliness_lease_ms))
    tls = service.tls
    if proto == "tls":
        link = {"root_ca_certificate": tls.root_ca_certificate}
        if node or listen:
            if tls.certificate is None or tls.private_key is None:
                raise ConfigError("service.tls.certificate and private_key: a node needs them "
                                  "to listen on a tls/ endpoint")
            link |= {"listen_certificate": tls.certificate, "listen_private_key": tls.private_key}
        c.insert_json5("transport/link/tls", json.dumps(link))
    secured = auth_settings(service, robot, user, password)
    if secured is not None:
        usrpwd, acl = secured
        c.insert_json5("transport/auth/usrpwd", json.dumps(usrpwd))
        c.insert_json5("access_control", json.dumps(acl))
    return c


def router_config(service: ServiceConfig, listen: list[str], connect: list[str]) -> zenoh.Config:
    """A Zenoh router (no zenohd on PyPI: a Python session in router mode is one): it routes
    between the nodes and clients that connect to it, and to the routers it connects to.
    Open cells only (`dyngrasp router` refuses service.auth)."""
    c = zenoh.Config()
    c.insert_json5("mode", '"router"')
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps(listen))
    c.insert_json5("connect/endpoints", json.dumps(connect))
    c.insert_json5("transport/link/tx/lease", str(service.liveliness_lease_ms))
    return c


def open_session(service: ServiceConfig, listen: bool = False, robot: str = "rizon4",
                 user: str | None = None, password: str | None = None,
                 node: bool = False) -> zenoh.Session:
    """A session on the cell, a node's (`node`) or a client's. With authentication on, `user`
    is the node's name or a client's user (`password` then from the users file for nodes,
    given for clients)."""
    return zenoh.open(zenoh_config(service, listen, robot, user, password, node))


def to_json(obj: Any) -> bytes:
    from dyngrasp.output import jsonable

    return json.dumps(obj, default=jsonable).encode()


def from_json(payload: bytes) -> Any:
    try:
        return json.loads(payload)
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise MessageError(f"not JSON: {err}") from None


class Inbox(Generic[T]):
    """Keeps the newest decoded sample of one key; counts the malformed and the overwritten.

    `decode` raises MessageError for a bad payload, which is counted and dropped, never raised
    into the node. It runs on Zenoh's thread; or, given `precheck` (a cheap header check run on
    Zenoh's thread instead), in `take` on the reader's thread. Then a sample overwritten before
    it is taken is counted as overwritten without being fully decoded, and the callback holds
    the GIL for a copy only, which is what a 500 Hz loop wants."""

    def __init__(self, decode: Callable[[bytes], T], precheck: Callable[[bytes], None] | None = None):
        self._decode, self._precheck = decode, precheck
        self._lazy = precheck is not None
        self._lock = threading.Lock()
        self._new = threading.Event()
        self._value: T | None = None
        self.received = self.malformed = self.overwritten = 0
        self.last_error = ""

    def __call__(self, sample: zenoh.Sample) -> None:
        payload = sample.payload.to_bytes()
        if self._lazy:
            try:
                self._precheck(payload)
            except MessageError as err:
                self._count_malformed(err)
                return
            value = payload
        else:
            try:
                value = self._decode(payload)
            except MessageError as err:
                self._count_malformed(err)
                return
        with self._lock:
            if self._new.is_set():
                self.overwritten += 1
            self._value = value
            self.received += 1
            self._new.set()

    def _count_malformed(self, err: MessageError) -> None:
        with self._lock:
            self.malformed += 1
            self.last_error = str(err)

    def take(self) -> T | None:
        """The newest sample not taken yet, or None (also when a lazy one is malformed)."""
        with self._lock:
            if not self._new.is_set():
                return None
            self._new.clear()
            value = self._value
        if not self._lazy:
            return value
        try:
            return self._decode(value)
        except MessageError as err:
            self._count_malformed(err)
            return None

    def wait(self, timeout_s: float) -> T | None:
        self._new.wait(timeout_s)
        return self.take()

    def health(self) -> dict:
        return {"received": self.received, "malformed": self.malformed,
                "overwritten": self.overwritten, "last_error": self.last_error}


def alive(session: zenoh.Session, keys) -> set[str]:
    """The components of the cell whose liveliness tokens are up now."""
    return {str(r.ok.key_expr).rsplit("/", 1)[-1]
            for r in session.liveliness().get(keys.alive("*"), timeout=1.0) if r.ok is not None}


def wait_alive(session: zenoh.Session, keys, components, timeout_s: float,
               stop: threading.Event | None = None) -> None:
    """Block until the named components are up (so that none of their samples is missed)."""
    deadline = time.monotonic() + timeout_s
    while not (stop is not None and stop.is_set()):
        missing = set(components) - alive(session, keys)
        if not missing:
            return
        if time.monotonic() > deadline:
            raise TimeoutError(f"no {', '.join(sorted(missing))} node under {keys.prefix} "
                               f"after {timeout_s:.0f} s")
        time.sleep(0.1)
