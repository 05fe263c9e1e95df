"""Saving and loading network weights (geometry and association), with errors that name
the file and the version."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np
import torch
from torch import nn

from dyngrasp.exceptions import CheckpointError
from dyngrasp.paths import resolve
from dyngrasp.learned.network import GeometryNet, NetworkShape

FORMAT = "dyngrasp-geometry"
VERSION = 1


def save_weights(path: Path, net: nn.Module, meta: dict | None = None,
                 fmt: str = FORMAT) -> None:
    """The inference weights alone (float32), with the network's shape and `meta`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    torch.save({"format": fmt, "version": VERSION, "shape": net.shape.to_dict(),
                "state_dict": net.state_dict(), "meta": meta or {}}, tmp)
    tmp.replace(path)


def load_checkpoint(path: str | Path, fmt: str, build: Callable[[dict], nn.Module],
                    how_to_train: str) -> tuple[nn.Module, dict]:
    """(network built by `build(shape)` in eval mode, its meta). Raises CheckpointError on a
    missing, truncated, foreign or mismatched file."""
    p = resolve(path)
    if not p.exists():
        raise CheckpointError(f"{p}: no such checkpoint (expected {fmt} version {VERSION}; "
                              f"train one with `{how_to_train}`)")
    try:
        ck = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as e:   # torch raises several types for a cut or foreign file
        raise CheckpointError(f"{p}: not a readable checkpoint ({type(e).__name__}: {e}); "
                              f"expected {fmt} version {VERSION}") from e
    if not isinstance(ck, dict) or ck.get("format") != fmt:
        raise CheckpointError(f"{p}: not a {fmt} checkpoint")
    if ck.get("version") != VERSION:
        raise CheckpointError(f"{p}: {fmt} version {ck.get('version')}, this dyngrasp reads "
                              f"version {VERSION}")
    try:
        net = build(ck["shape"])
        net.load_state_dict(ck["state_dict"])
    except (TypeError, KeyError, RuntimeError) as e:
        raise CheckpointError(f"{p}: weights do not match the network ({e})") from e
    return net.eval(), dict(ck.get("meta", {}))


def same_depths(a, b) -> bool:
    """Whether two checkpoints' grasp depths (m, `meta["depths_m"]`) are the same list."""
    return a is not None and b is not None and len(a) == len(b) and np.allclose(a, b)


def load_weights(path: str | Path) -> tuple[GeometryNet, dict]:
    """GeometryNet weights (see `load_checkpoint`)."""
    return load_checkpoint(path, FORMAT, lambda shape: GeometryNet(NetworkShape(**shape)),
                           "dyngrasp train geometry")


def save_training_state(path: Path, net: nn.Module, opt, sched, step: int) -> None:
    """What a run needs to resume (network, optimiser, schedule, step), written atomically."""
    tmp = Path(path).with_suffix(".tmp")
    torch.save({"net": net.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(),
                "step": step}, tmp)
    tmp.replace(path)


def resume_training(path: Path, net: nn.Module, opt, sched, progress: bool) -> int:
    """Loads `save_training_state`'s file into the run when it exists; the step reached (0: none)."""
    path = Path(path)
    if not path.exists():
        return 0
    ck = torch.load(path, map_location="cpu", weights_only=False)
    net.load_state_dict(ck["net"])
    opt.load_state_dict(ck["opt"])
    sched.load_state_dict(ck["sched"])
    if progress:
        print(f"resuming {path} at step {ck['step']}", flush=True)
    return int(ck["step"])
