"""Forward time of the backbone candidates for the geometry module on this machine.

    .venv/bin/python scripts/bench_backbones.py [--points 8000] [--threads 2]

Candidates: the 2D U-Net on the rasterised cloud (ours), a two-layer
PointNet++ (set abstraction with KD-tree neighbours, pure torch), and a dense 3D U-Net on a
cropped voxel grid. Each is timed as inference (no grad), median of 10 after 3 warm-ups,
including what it needs besides the network (raster, neighbour search, voxelising).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch
from scipy.spatial import cKDTree
from torch import nn

from dyngrasp.learned.network import Backbone
from dyngrasp.learned.raster import VirtualCamera


def _time(fn) -> float:
    for _ in range(3):
        fn()
    ts = []
    for _ in range(10):
        t = time.perf_counter()
        fn()
        ts.append(1e3 * (time.perf_counter() - t))
    return float(np.median(ts))


class SetAbstraction(nn.Module):
    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(cin + 3, cout // 2), nn.ReLU(), nn.Linear(cout // 2, cout), nn.ReLU())

    def forward(self, xyz: np.ndarray, feats: torch.Tensor, centres: int, k: int):
        idx = np.random.default_rng(0).choice(len(xyz), centres, replace=False)
        _, nb = cKDTree(xyz).query(xyz[idx], k=k)
        local = torch.from_numpy((xyz[nb] - xyz[idx][:, None]).astype(np.float32))
        g = torch.cat([local, feats[torch.from_numpy(nb)]], 2)
        return xyz[idx], self.mlp(g).max(dim=1).values


class Dense3DUNet(nn.Module):
    def __init__(self):
        super().__init__()
        c = lambda i, o, s=1: nn.Sequential(nn.Conv3d(i, o, 3, s, 1), nn.ReLU())  # noqa: E731
        self.e1, self.e2, self.e3 = c(4, 16), c(16, 32, 2), c(32, 64, 2)
        self.d2, self.d1 = c(64 + 32, 32), c(32 + 16, 32)

    def forward(self, x):
        e1 = self.e1(x)
        e2 = self.e2(e1)
        e3 = self.e3(e2)
        up = lambda a, r: nn.functional.interpolate(a, size=r.shape[-3:])  # noqa: E731
        d2 = self.d2(torch.cat([up(e3, e2), e2], 1))
        return self.d1(torch.cat([up(d2, e1), e1], 1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=8000)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    # A bin-like view: a floor 40 cm away and objects on it.
    pts = np.column_stack([rng.uniform(-0.15, 0.15, args.points), rng.uniform(-0.12, 0.12, args.points),
                           0.4 - 0.05 * rng.uniform(size=args.points)]).astype(np.float32)
    cols = rng.uniform(size=pts.shape).astype(np.float32)
    cam = VirtualCamera()
    out = {}
    with torch.no_grad():
        unet = Backbone(32, 64).eval()

        def ours():
            img, grid = cam.rasterize(pts, cols)
            f = unet(torch.from_numpy(img)[None])
            return nn.functional.grid_sample(f, torch.from_numpy(grid)[None, None], align_corners=False)
        out["2d_unet_raster_ms"] = _time(ours)
        sa1, sa2 = SetAbstraction(3, 128).eval(), SetAbstraction(128, 256).eval()

        def pointnet():
            x, f = sa1(pts, torch.from_numpy(cols), 2048, 32)
            return sa2(x, f, 512, 32)
        out["pointnet2_2sa_ms"] = _time(pointnet)
        d3 = Dense3DUNet().eval()
        for n in (32, 48):
            grid = torch.zeros(1, 4, n, n, n)
            out[f"dense3d_unet_{n}^3_ms"] = _time(lambda: d3(grid))
    out.update(points=args.points, threads=args.threads)
    for k, v in out.items():
        print(f"{k}: {v:.1f}" if isinstance(v, float) else f"{k}: {v}")
    if args.json:
        print(json.dumps(out))


if __name__ == "__main__":
    main()
