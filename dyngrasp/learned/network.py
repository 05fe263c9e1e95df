"""GeometryNet: the GSNet-shaped geometry module on a 2D RGB-D backbone.

backbone (encoder-decoder on the rasterised cloud, features read back per point) ->
objectness + graspness per point -> [graspable FPS seeds, outside the network] -> 300 view
scores per seed -> [view selection and cylinder grouping, outside] -> per seed at its view:
12 angles x D depths x (score, width) and 12 stable scores.

Frames: everything in the camera frame of the cloud; grouped points are in the frame of the
seed's view (x approach, y and z across), scaled by 1 / GROUP_RADIUS_M.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import copy

import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from dyngrasp.learned.raster import IMAGE_CHANNELS

GROUP_RADIUS_M = 0.05


@dataclass(frozen=True)
class NetworkShape:
    """What a checkpoint's tensors were built for (saved with them)."""

    views: int = 300
    angles: int = 12
    depths: int = 5
    width: int = 32          # channels of the backbone's first stage
    point_features: int = 64
    group_points: int = 16
    group_features: int = 32

    def to_dict(self) -> dict:
        return asdict(self)


def _block(cin: int, cout: int, stride: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout),
                         nn.ReLU(inplace=True), nn.Conv2d(cout, cout, 3, 1, 1, bias=False),
                         nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class Backbone(nn.Module):
    """U-Net on the raster at 1/2, 1/4, 1/8, 1/16 resolution; output at 1/2."""

    def __init__(self, w: int, out: int):
        super().__init__()
        self.e1 = _block(IMAGE_CHANNELS, w, 2)
        self.e2 = _block(w, 2 * w, 2)
        self.e3 = _block(2 * w, 3 * w, 2)
        self.e4 = _block(3 * w, 4 * w, 2)
        self.d3 = _block(4 * w + 3 * w, 3 * w, 1)
        self.d2 = _block(3 * w + 2 * w, 2 * w, 1)
        # 1x1 at the largest scale: a 3x3 there would cost as much as the rest together.
        self.d1 = nn.Sequential(nn.Conv2d(2 * w + w, out, 1), nn.ReLU(inplace=True),
                                nn.Conv2d(out, out, 1))

    def forward(self, img: torch.Tensor) -> torch.Tensor:
        e1 = self.e1(img)
        e2 = self.e2(e1)
        e3 = self.e3(e2)
        e4 = self.e4(e3)
        up = lambda x, ref: F.interpolate(x, size=ref.shape[-2:], mode="bilinear", align_corners=False)  # noqa: E731
        d3 = self.d3(torch.cat([up(e4, e3), e3], 1))
        d2 = self.d2(torch.cat([up(d3, e2), e2], 1))
        return self.d1(torch.cat([up(d2, e1), e1], 1))


def _mlp(*sizes: int, last_relu: bool = False) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or last_relu:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class GeometryNet(nn.Module):
    def __init__(self, shape: NetworkShape = NetworkShape()):
        super().__init__()
        self.shape = shape
        c = shape.point_features
        self.backbone = Backbone(shape.width, c)
        # Point feature: its pixel's feature and its own coordinates (the raster keeps only
        # the nearest point of each pixel).
        self.point = _mlp(c + 3, c, c, last_relu=True)
        self.objectness = nn.Linear(c, 2)
        self.graspness = nn.Linear(c, 1)
        self.view = _mlp(c, 128, shape.views)
        # Grouped points carry a narrower feature: the group MLP runs on M x K rows.
        self.group_in = nn.Linear(c, shape.group_features)
        self.group = _mlp(3 + shape.group_features, 64, 128, last_relu=True)
        a, d = shape.angles, shape.depths
        self.grasp = _mlp(128 + c, 256, 2 * a * d + a)
        self.channels_last = False   # the backbone's memory layout (`for_inference`)

    def for_inference(self) -> GeometryNet:
        """An eval-mode copy for CPU inference, same outputs: each backbone convolution with
        its batch norm folded in, channels-last memory (oneDNN's fast layout; together ~35%
        off the backbone's time on a tank frame)."""
        net = copy.deepcopy(self).eval()
        for block in net.backbone.children():
            layers = list(block)
            for i, layer in enumerate(layers[:-1]):
                if isinstance(layer, nn.Conv2d) and isinstance(layers[i + 1], nn.BatchNorm2d):
                    block[i] = fuse_conv_bn_eval(layer, layers[i + 1])
                    block[i + 1] = nn.Identity()
        net.backbone.to(memory_format=torch.channels_last)
        net.channels_last = True
        return net

    def encode(self, img: torch.Tensor, grid: torch.Tensor, xyz: torch.Tensor):
        """img (1, C, H, W), grid (N, 2) in [-1, 1], xyz (N, 3) camera frame ->
        point features (N, F), objectness logits (N, 2), graspness (N,)."""
        if self.channels_last:
            img = img.contiguous(memory_format=torch.channels_last)
        fmap = self.backbone(img)
        f = F.grid_sample(fmap, grid[None, None], mode="bilinear", align_corners=False)[0, :, 0].T
        centred = xyz - xyz.mean(dim=0, keepdim=True)
        feats = self.point(torch.cat([f, centred / GROUP_RADIUS_M / 4], 1))
        return feats, self.objectness(feats), self.graspness(feats)[:, 0]

    def views(self, seed_feats: torch.Tensor) -> torch.Tensor:
        """(M, V) view scores of each seed."""
        return self.view(seed_feats)

    def grasps(self, local: torch.Tensor, group_feats: torch.Tensor, seed_feats: torch.Tensor):
        """local (M, K, 3) grouped points in the seed's view frame / GROUP_RADIUS_M,
        group_feats (M, K, group_features) (from `group_in`) -> scores (M, A, D),
        widths (M, A, D) m, stable logits (M, A)."""
        scores, widths, stable, _ = self.grasps_and_features(local, group_feats, seed_feats)
        return scores, widths, stable

    def grasps_and_features(self, local: torch.Tensor, group_feats: torch.Tensor,
                            seed_feats: torch.Tensor):
        """As `grasps`, plus each seed's grasp feature (M, 256): the grasp MLP's last hidden
        layer, what the temporal association module reads (the paper's "grasp features")."""
        a, d = self.shape.angles, self.shape.depths
        g = self.group(torch.cat([local, group_feats], 2)).max(dim=1).values
        hidden = self.grasp[:-1](torch.cat([g, seed_feats], 1))
        out = self.grasp[-1](hidden)
        scores = out[:, : a * d].reshape(-1, a, d)
        widths = out[:, a * d: 2 * a * d].reshape(-1, a, d) * 0.1   # learnt in decimetres
        return scores, widths, out[:, 2 * a * d:], hidden
