"""The failure classifier of `eval catch` on scripted attempts."""

import pytest

from dyngrasp.eval.catch import aggregate
from dyngrasp.eval.referee import FAILURE_CAUSES, Attempt, classify_failure


def attempt(**kw):
    a = Attempt(started_s=1.0, track_started_s=0.5, first_fish=2, fish=2)
    for k, v in kw.items():
        setattr(a, k, v)
    return a


@pytest.mark.parametrize("kw,cause", [
    ({"fish": 3}, "correspondence_switch"),
    ({"fish": 3, "held": True}, "correspondence_switch"),
    ({"held": True, "touched": True}, "slipped_away"),
    ({"touched": True}, "poor_grasp_pushed"),
    ({"unreachable": True}, "unreachable"),
    ({"offset_along_motion_m": 0.03}, "prediction_behind"),
    ({"offset_along_motion_m": -0.03}, "prediction_ahead"),
])
def test_classifier(kw, cause):
    assert classify_failure(attempt(**kw)) == cause
    assert cause in FAILURE_CAUSES


def test_aggregate_counts_and_keys():
    ep = {"attempts": 4, "catches": 3, "fish": 3, "fish_caught": 3, "time_to_grasp_s": [1.0, 2.0, 3.0],
          "failures": {c: 0 for c in FAILURE_CAUSES} | {"prediction_behind": 1},
          "lost_tracks": 2, "sim_s": 30.0, "wall_s": 10.0}
    out = aggregate([ep, ep], {"seed": 0, "fish": 3})
    assert out["attempt_success_rate"] == pytest.approx(0.75)
    assert out["object_success_rate"] == 1.0
    assert out["time_to_grasp_s_median"] == 2.0
    assert out["failures"]["prediction_behind"] == 2
    assert out["realtime_factor"] == pytest.approx(3.0)
    for key in ("episodes", "attempts", "catches", "time_to_grasp_s_p90", "per_episode", "seed"):
        assert key in out
