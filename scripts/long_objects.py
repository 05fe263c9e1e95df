"""Long objects for the stable-score ablation (the paper's "Influence of the Stable Score"):
boxes and cylinders 16-22 cm long, 2.5-4 cm across, written as .obj for `eval grasps --objects`.

    python scripts/long_objects.py --out /tmp/long --count 12 --seed 0
    dyngrasp eval grasps --detector learned --objects /tmp/long --per-scene 3 --top1-only --scenes 20
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh


def long_object(rng: np.random.Generator) -> trimesh.Trimesh:
    length, across = rng.uniform(0.16, 0.22), rng.uniform(0.025, 0.04)
    if rng.uniform() < 0.5:
        return trimesh.creation.box((length, across, rng.uniform(0.6, 1.0) * across))
    mesh = trimesh.creation.cylinder(radius=across / 2, height=length, sections=24)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)))
    return mesh


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--count", type=int, default=12)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    for i in range(args.count):
        long_object(rng).export(out / f"long{i}.obj")
    print(f"{args.count} long objects in {out}")


if __name__ == "__main__":
    main()
