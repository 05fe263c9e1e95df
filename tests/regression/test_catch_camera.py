"""Regression: fish caught from the wrist camera alone (analytic detector, `nearest`), on
fixed seeds. Perception's own time sets its latency, so runs differ a little: the floor is
low, a drop below it means catching from RGB-D broke (early on: no attempt at all)."""

import json

import pytest

from dyngrasp.config import CellConfig
from dyngrasp.eval.catch import run_catch
from dyngrasp.presets import with_overrides

pytestmark = pytest.mark.regression

SEEDS = (0, 1, 2)
FISH = 3
TIME_LIMIT_S = 60.0
# Measured on seeds 0-1 (2026-12-13): 30 attempts, 3 catches. Three seeds so that a run without
# a catch is a regression, not bad luck (at 10% a catch, 45 attempts all fail 1 time in 100).
MIN_ATTEMPTS = 6
MIN_CATCHES = 1


def test_camera_perception_triggers_attempts_and_catches(tmp_path):
    cfg = with_overrides(CellConfig(), count=FISH, perception="analytic", tracker="nearest")
    result = run_catch(cfg, len(SEEDS), SEEDS[0], TIME_LIMIT_S, tmp_path)
    summary = json.dumps({k: result[k] for k in ("attempts", "catches", "failures")})
    assert result["attempts"] >= MIN_ATTEMPTS, summary
    assert result["catches"] >= MIN_CATCHES, summary
    assert result["attempts"] - result["catches"] == sum(result["failures"].values())
