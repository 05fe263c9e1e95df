"""The failure classifier of `eval catch` on scripted attempts."""

import pytest

from dyngrasp.eval.catch import aggregate, success_ci95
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
    ({"aborted": True}, "descent_aborted"),
    ({"aborted": True, "touched": True}, "poor_grasp_pushed"),
    ({"aborted": True, "fish": 3}, "correspondence_switch"),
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
    assert out["hunt_time_s_median"] is None   # episodes without the key (older runs)
    assert out["failures"]["prediction_behind"] == 2
    assert out["realtime_factor"] == pytest.approx(3.0)
    assert out["fish_per_min"] == pytest.approx(6.0)   # 6 fish in 60 simulated s
    assert out["aborted_descents"] == 0
    lo, hi = out["attempt_success_rate_ci95"]
    assert lo < 0.75 < hi
    for key in ("episodes", "attempts", "catches", "time_to_grasp_s_p90", "per_episode", "seed"):
        assert key in out


def test_success_interval_narrows_with_trials():
    # Wilson interval, worked values: 19 of 36 -> 0.370 .. 0.680.
    assert success_ci95(19, 36) == pytest.approx([0.3701, 0.6801], abs=1e-4)
    wide, narrow = success_ci95(19, 36), success_ci95(190, 360)
    assert narrow[1] - narrow[0] < 0.4 * (wide[1] - wide[0])
    assert success_ci95(5, 5)[1] == pytest.approx(1.0) and success_ci95(5, 5)[0] < 1.0
    assert success_ci95(0, 0) is None


def fake_tank():
    """What the referee reads of a tank, for scripted events: one fish at the origin."""
    from types import SimpleNamespace

    import numpy as np

    fish = SimpleNamespace(fish_id=0, world_T_fish=np.eye(4))
    return SimpleNamespace(seed=0, cfg=SimpleNamespace(sim=SimpleNamespace(fish=SimpleNamespace(count=1))),
                           data=SimpleNamespace(site=lambda name: SimpleNamespace(xpos=np.zeros(3))),
                           truth=SimpleNamespace(fish=lambda: [fish]))


def test_hunt_time_runs_across_lost_tracks_and_restarts_after_an_attempt():
    from dyngrasp.eval.referee import Referee

    ref = Referee(fake_tank())
    at = {"target_xyz": [0.0, 0.0, 0.0]}
    for kind, t, data in [
        ("track_started", 1.0, at | {"stamp_s": 0.9}), ("lost", 1.5, {}),
        ("track_started", 2.0, at | {"stamp_s": 1.95}),
        ("attempt_started", 3.0, at | {"track_started_s": 1.95}),
        ("gripper_closed", 3.6, {"close_started_s": 3.2, "contact_s": 3.5}), ("missed", 4.0, {}),
        ("track_started", 5.0, at | {"stamp_s": 4.9}),
        ("attempt_started", 6.0, at | {"track_started_s": 4.9}),
        ("gripper_closed", 6.6, {"close_started_s": 6.2, "contact_s": 6.5}), ("released", 7.0, {}),
    ]:
        ref.on_event(kind, t, data)
    out = ref.result.summary()
    assert out["time_to_grasp_s"] == pytest.approx([3.5 - 1.95, 6.5 - 4.9])
    assert out["hunt_time_s"] == pytest.approx([3.5 - 0.9, 6.5 - 4.9])
    assert out["lost_tracks"] == 1
    log = out["attempt_log"]
    assert [a["started_s"] for a in log] == [3.0, 6.0]
    assert [a["caught"] for a in log] == [a.caught for a in ref.result.attempts]
    assert all((a["cause"] is None) == a["caught"] for a in log)
