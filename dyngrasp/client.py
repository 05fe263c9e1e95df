"""`dyngrasp.client`: helpers for scripts that talk to a running cell (see docs/service.md).

    from dyngrasp.client import CellClient
    from dyngrasp.config import load_config

    cfg = load_config("configs/cell.yaml")
    with CellClient(cfg.service, cfg.name, user="operator", password="...") as cell:
        print(cell.status()["counters"])
        cell.call("controller/cmd/home")
"""

from dyngrasp.service.client import CellClient, describe
from dyngrasp.service.keys import COMMANDS, CellKeys

__all__ = ["COMMANDS", "CellClient", "CellKeys", "describe"]
