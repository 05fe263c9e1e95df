"""`dyngrasp train soup`: geometry weights averaged, parameter by parameter (a uniform model
soup).

Students fine-tuned from the same start by different recipes stay close in weight space, and
their average can rank grasps better than each of them at no cost at inference (Wortsman et
al., 2022, "Model soups"): on procedural bins the soup of two held 187 of 200 where each held
185, though a soup of four held 185 (`weights/geometry_v6.md`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import torch

from dyngrasp.exceptions import CheckpointError
from dyngrasp.learned.checkpoint import load_weights, same_depths, save_weights


def soup(ingredients: Sequence[str | Path], export: Path | None = None) -> dict:
    """The mean of the ingredients' floating-point tensors (counters are the first's). Every
    ingredient must have the first's network shape and depths. Writes the inference weights
    to `export` when given; returns what it did."""
    if len(ingredients) < 2:
        raise CheckpointError(f"a soup needs at least two weights files, got {len(ingredients)}")
    loaded = [load_weights(p) for p in ingredients]
    net, meta = loaded[0]
    for p, (other, m) in zip(ingredients[1:], loaded[1:]):
        if other.shape != net.shape:
            raise CheckpointError(f"{p}: network shape {other.shape} differs from {ingredients[0]}'s {net.shape}")
        if not same_depths(m.get("depths_m"), meta.get("depths_m")):
            raise CheckpointError(f"{p}: grasp depths {m.get('depths_m')} differ from "
                                  f"{ingredients[0]}'s {meta.get('depths_m')}")
    states = [n.state_dict() for n, _ in loaded]
    mean = {k: torch.stack([s[k] for s in states]).mean(0) if v.is_floating_point() else v
            for k, v in states[0].items()}
    net.load_state_dict(mean)
    result = {"ingredients": [str(p) for p in ingredients], "tensors": len(mean),
              "parameters": sum(p.numel() for p in net.parameters())}
    if export is not None:
        save_weights(export, net, {"depths_m": meta["depths_m"], "soup": result["ingredients"],
                                   "ingredients": [m for _, m in loaded]})
        result["export"] = str(export)
    return result
