"""AssociationNet: one unit feature vector per grasp from the geometry module's seed and grasp
features, a colour cylinder group along the grasp and the grasp's pose (the paper's Fig. 3).

Frames: the pose and the colour group are in the camera frame of the grasp's cloud; the
group's points are in the grasp's own frame (x approach), scaled by 1 / GROUP_RADIUS_M.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F
from torch import nn

from dyngrasp.learned.network import _mlp

POSE_SCALE_M = 0.1   # translations enter in decimetres, like the rotation's unit entries


@dataclass(frozen=True)
class AssociationShape:
    """What a checkpoint's tensors were built for (saved with them)."""

    seed_features: int = 64
    grasp_features: int = 256
    color_points: int = 16    # the paper's K
    color_features: int = 64
    hidden: int = 256
    out: int = 256            # the paper's C

    def to_dict(self) -> dict:
        return asdict(self)


class AssociationNet(nn.Module):
    def __init__(self, shape: AssociationShape = AssociationShape()):
        super().__init__()
        self.shape = shape
        # Per point: its offset in the grasp frame and its colour, max-pooled over the group.
        self.color = _mlp(6, 32, shape.color_features, last_relu=True)
        width = shape.seed_features + shape.grasp_features + shape.color_features + 12
        self.head = _mlp(width, shape.hidden, shape.hidden, shape.out)

    def forward(self, seed: torch.Tensor, grasp: torch.Tensor, color: torch.Tensor,
                pose: torch.Tensor) -> torch.Tensor:
        """seed (M, 64), grasp (M, 256), color (M, K, 6), pose (M, 12: R row-major, t in m)
        -> (M, C) unit vectors."""
        c = self.color(color).max(dim=1).values
        p = torch.cat([pose[:, :9], pose[:, 9:] / POSE_SCALE_M], 1)
        return F.normalize(self.head(torch.cat([seed, grasp, c, p], 1)), dim=1)
