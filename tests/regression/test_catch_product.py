"""Regression: the product path as shipped (learned geometry module on the wrist camera, the
association module keeping the target, Algorithm 1, the servo) on fixed seeds.

The harness simulates perception's latency (it does not wait this machine's compute time), so
a seed replays the same whatever else the machine is doing; the floors sit well under what these
seeds gave and a drop below them is a regression, not bad luck."""

import json

import pytest

from dyngrasp.config import CellConfig
from dyngrasp.eval.catch import run_catch

pytestmark = pytest.mark.regression

SEEDS = (0, 1, 2)
FISH = 3
TIME_LIMIT_S = 60.0
# Measured 2026-12-22 (geometry_v4 + association_v3, the 2F-85 at 150 mm/s): 9/9 fish, 9 of 13
# attempts (geometry_v3 + association_v2 with the earlier 0.3 s gripper: 9/9, 9 of 12).
MIN_ATTEMPTS = 6
MIN_CATCHES = 6


def test_the_product_path_catches_fish(tmp_path):
    cfg = CellConfig()
    assert (cfg.controller.perception, cfg.controller.tracker) == ("learned", "association")
    cfg = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={
        "fish": cfg.sim.fish.model_copy(update={"count": FISH})})})
    result = run_catch(cfg, len(SEEDS), SEEDS[0], TIME_LIMIT_S, tmp_path)
    summary = json.dumps({k: result[k] for k in ("attempts", "catches", "failures", "lost_tracks")})
    assert result["attempts"] >= MIN_ATTEMPTS, summary
    assert result["catches"] >= MIN_CATCHES, summary
    assert result["attempts"] - result["catches"] == sum(result["failures"].values())
