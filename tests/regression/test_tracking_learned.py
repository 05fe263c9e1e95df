"""Regression: the real perception + association path (learned geometry module, association
features, Algorithm 1's controller) on fixed-seed swimming and crossing-pair sequences."""

import pytest

from dyngrasp.config import CellConfig
from dyngrasp.eval.tracking import TRACKERS, run_tracking

pytestmark = pytest.mark.regression


@pytest.fixture(scope="module")
def result():
    # Sequence 0: the school; sequence 1: two identical fish crossing under the camera.
    return run_tracking(CellConfig(), sequences=2, seed=0, duration_s=4.0, progress=False)


def test_report_has_the_documented_keys(result):
    assert set(result["trackers"]) == set(TRACKERS)
    for t in result["trackers"].values():
        assert {"accuracy", "switches_per_min", "mean_track_length_s"} <= set(t)
        assert 0.0 <= t["accuracy"] <= 1.0 and t["picked_frames"] > 0
    assert result["sequences"] == 2 and result["seed"] == 0 and result["frames"] == 80


def test_gated_association_stays_on_its_fish(result):
    gated = result["trackers"]["association+gating"]
    # Measured on these seeds with geometry_v4 + association_v3 and the 3 cm gate (2026-12-25):
    # 2 switches, none in the crossing; 0.76 of the picks on the starting fish, accuracy 0.66
    # against nearest's 0.58 (the 5 cm gate: 5 switches, 0.82, 0.78). Two sequences tell too
    # little to rank trackers: that is `dyngrasp eval tracking` on 128 (docs/benchmarks.md).
    assert gated["switches"] <= 6 and gated["crossing_switches_per_min"] == 0.0
    assert gated["same_fish"] >= 0.7
    assert result["association_ms_median"] < 20   # a runaway, not a speed target
