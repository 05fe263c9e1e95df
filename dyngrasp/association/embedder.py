"""The trained association network at inference: AssociationInputs -> unit feature rows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from dyngrasp.association.inputs import AssociationInputs
from dyngrasp.association.network import AssociationNet, AssociationShape
from dyngrasp.learned.checkpoint import load_checkpoint

FORMAT = "dyngrasp-association"


def load_association(path: str | Path) -> tuple[AssociationNet, dict]:
    """AssociationNet weights; CheckpointError names the file when they are unusable."""
    return load_checkpoint(path, FORMAT, lambda shape: AssociationNet(AssociationShape(**shape)),
                           "dyngrasp train association")


class Embedder:
    """Feature vectors (M, C) float32, unit length, for the grasps of one cloud."""

    def __init__(self, weights: str | Path | None = None, net: AssociationNet | None = None):
        if net is None:
            net, self.meta = load_association(weights)
        else:
            self.meta = {}
        self.net = net.eval()
        self.shape = self.net.shape

    def __call__(self, x: AssociationInputs) -> np.ndarray:
        if len(x) == 0:
            return np.zeros((0, self.shape.out), np.float32)
        t = torch.from_numpy
        with torch.no_grad():
            return self.net(t(x.seed), t(x.grasp), t(x.color), t(x.pose)).numpy()
