"""Running one node as a process: its session, signal handling and a clean exit."""

from __future__ import annotations

import gc
import signal
import sys
import threading
from typing import Callable

from dyngrasp.config import CellConfig
from dyngrasp.output import progress
from dyngrasp.service.cpu import apply_cpu_budget
from dyngrasp.service.session import open_session


def serve(cfg: CellConfig, name: str, make_node: Callable, run: Callable, listen: bool = False,
          user: str | None = None):
    """Open the session, build the node, run it until it returns or SIGTERM/SIGINT arrives.

    The node's `stop` event is what the signals set; its `shutdown` (or `close`) runs before the
    session is closed, so that the interpreter never hangs on a live callback at exit."""
    sys.setswitchinterval(cfg.service.gil_switch_interval_s)
    apply_cpu_budget(name, cfg.service.cpu)
    session = open_session(cfg.service, listen=listen, robot=cfg.name, user=user or name, node=True)
    node = None
    try:
        node = make_node(session)
        # What start-up built (modules, weights, the model) lives as long as the process:
        # frozen, the collector's full passes skip it instead of walking it mid-loop.
        gc.collect()
        gc.freeze()
        stop: threading.Event = getattr(node, "stop_event", None) or node.stop

        def on_signal(signum, _frame):
            progress(f"{name}: {signal.Signals(signum).name}, shutting down")
            stop.set()

        signal.signal(signal.SIGTERM, on_signal)
        signal.signal(signal.SIGINT, on_signal)
        progress(f"{name}: up on {cfg.service.endpoint} as dyngrasp/{cfg.name}")
        return run(node)
    finally:
        if node is not None:
            (getattr(node, "shutdown", None) or node.close)()
        session.close()
