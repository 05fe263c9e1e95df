"""Seeded fish sequences: a crossing keeps its other fish out of view when asked to."""

import numpy as np

from dyngrasp.config import CellConfig
from dyngrasp.eval.fish_sequences import SequenceSpec, crossing_pair, fish_sequence


def _nearest_to_view(others_idle: bool) -> np.ndarray:
    """(fish,) each fish's closest horizontal approach to the point the camera looks at (m)."""
    cfg = CellConfig()
    spec = SequenceSpec(7, crossing=True, duration_s=6.0, rate_hz=4.0, others_idle=others_idle)
    xy = np.array([[f.world_T_fish[:2, 3] for f in sorted(sf.fish, key=lambda f: f.fish_id)]
                   for sf in fish_sequence(cfg, spec)])
    return np.linalg.norm(xy - np.asarray(cfg.sim.tank.center_xy), axis=2).min(axis=0)


def test_a_crossing_with_idle_others_has_only_the_pair_under_the_camera():
    pair = list(crossing_pair(CellConfig()))
    idle, free = _nearest_to_view(True), _nearest_to_view(False)
    assert (idle[pair] < 0.05).all() and (free[pair] < 0.05).all()   # the pair crosses
    others = np.setdiff1d(np.arange(len(idle)), pair)
    assert idle[others].min() > 0.15
    assert free[others].min() < 0.1   # left to swim, they come into view
