"""Authentication and access control of a cell: who may publish what, who may command.

With `service.auth.users_file` set, every session authenticates with a user and password from
that file (Zenoh usrpwd) and every node enforces, on what it receives:
- only `robot` (the robot process, `dyngrasp sim` here) publishes robot state, camera frames
  and truth; only `control` publishes robot
  commands, status and events; only `perceive` publishes grasps and camera triggers;
- only `control` and the configured operators query `controller/cmd/**` and `controller/config`.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

from dyngrasp.config import ServiceConfig
from dyngrasp.exceptions import ConfigError
from dyngrasp.service.keys import CellKeys


def read_users(path: str) -> dict[str, str]:
    """user -> password from a 'user:password' per line file (# comments allowed)."""
    try:
        lines = Path(path).read_text().splitlines()
    except OSError as err:
        raise ConfigError(f"service.auth.users_file: cannot read {path}: {err.strerror}") from None
    users = {}
    for n, line in enumerate(lines, 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        user, sep, password = line.partition(":")
        if not sep or not user or not password:
            raise ConfigError(f"service.auth.users_file: {path}:{n}: expected 'user:password'")
        users[user] = password
    return users


def acl_rules(keys: CellKeys, users: list[str], operators: tuple[str, ...]) -> dict:
    """Zenoh access_control config: default allow, and deny rules on the cell's owned keys."""
    owners = {"robot": [keys.robot_state, keys.rgbd, keys.truth, keys.sim_events],
              "control": [keys.robot_command, keys.status, keys.events],
              "perceive": [keys.grasps, keys.perception_status, keys.camera_trigger]}
    rules, subjects, policies = [], [], []
    for owner, key_exprs in owners.items():
        others = [u for u in users if u != owner]
        if not others:
            continue
        rules.append({"id": f"only-{owner}-publishes", "permission": "deny", "flows": ["ingress"],
                      "messages": ["put", "delete"], "key_exprs": key_exprs})
        subjects.append({"id": f"not-{owner}", "usernames": others})
        policies.append({"rules": [f"only-{owner}-publishes"], "subjects": [f"not-{owner}"]})
    outsiders = [u for u in users if u != "control" and u not in operators]
    if outsiders:
        rules.append({"id": "only-operators-command", "permission": "deny", "flows": ["ingress"],
                      "messages": ["query"],
                      "key_exprs": [f"{keys.prefix}/controller/cmd/**", keys.config]})
        subjects.append({"id": "not-operators", "usernames": outsiders})
        policies.append({"rules": ["only-operators-command"], "subjects": ["not-operators"]})
    return {"enabled": True, "default_permission": "allow", "rules": rules, "subjects": subjects,
            "policies": policies}


def auth_settings(service: ServiceConfig, robot: str, user: str | None,
                  password: str | None) -> tuple[dict, dict] | None:
    """(usrpwd, access_control) for a session of `user`, or None when the cell is open.

    A node's password comes from the users file; a client passes its own."""
    a = service.auth
    if a.users_file is None:
        return None
    users = read_users(a.users_file)
    if user is None:
        raise ConfigError("this cell requires authentication: give a user and password "
                          "(--user/--password or DYNGRASP_USER/DYNGRASP_PASSWORD)")
    if password is None:
        if user not in users:
            raise ConfigError(f"service.auth.users_file: no user {user!r} in {a.users_file}")
        password = users[user]
    usrpwd = {"user": user, "password": password, "dictionary_file": str(zenoh_dictionary(users))}
    return usrpwd, acl_rules(CellKeys(robot, service.camera), sorted(users), a.operators)


def zenoh_dictionary(users: dict[str, str]) -> Path:
    """The users as Zenoh's own parser reads them (`user:password` lines, nothing else: it
    refuses comments and blank lines), in a file only this user can read."""
    text = "".join(f"{u}:{p}\n" for u, p in users.items())
    folder = Path(tempfile.gettempdir()) / f"dyngrasp-{os.getuid()}"
    folder.mkdir(mode=0o700, exist_ok=True)
    path = folder / f"users-{hashlib.sha256(text.encode()).hexdigest()[:16]}.txt"
    if not path.exists():
        tmp = folder / f".{path.name}.{os.getpid()}"
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(text)
        tmp.replace(path)   # atomic: nodes starting together never read a half-written file
    return path
