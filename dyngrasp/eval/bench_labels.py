"""`dyngrasp bench labels`: how fast analytic labels are made for one object."""

from __future__ import annotations

import time

from dyngrasp.config import CellConfig
from dyngrasp.eval.objects import procedural_object
from dyngrasp.labels.object_labels import ObjectLabeler


def run(cfg: CellConfig, kind: str = "fish", seed: int = 0) -> dict:
    """Labels one procedural object with the configured recipe, uncached; the first call
    compiles the kernel (numba caches it on disk), so a tiny warm-up object goes first."""
    import numpy as np

    rng = np.random.default_rng(seed)
    mesh = procedural_object(kind, rng)
    lab = cfg.perception.labels
    warm = ObjectLabeler(lab.model_copy(update={"points": 2, "views": 2}), cfg.perception.gripper,
                         cache=False)
    warm.label(mesh, seed)
    labeler = ObjectLabeler(lab, cfg.perception.gripper, cache=False, progress=True)
    t0 = time.perf_counter()
    labels = labeler.label(mesh, seed)
    dt = time.perf_counter() - t0
    return {"object": kind, "points": lab.points, "views": lab.views, "angles": lab.angles,
            "depths": len(lab.depths_m), "grasps": int(labels.scores.size), "seconds": dt,
            "grasps_per_s": labels.scores.size / dt,
            "graspness_mean": float(labels.graspness().mean()), "seed": seed}
