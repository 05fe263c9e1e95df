"""The product's regression suite: fixed-seed fish-catching episodes with `oracle` perception.

Oracle perception is the harness's upper bound: a drop here is a controller, servo or
simulator regression, not a perception one. Later perception issues add their episodes.
"""

import json

import pytest

from dyngrasp.config import CellConfig
from dyngrasp.eval.catch import CatchEpisode, replay, run_catch
from dyngrasp.presets import with_overrides

pytestmark = pytest.mark.regression

SEEDS = (0, 1)
FISH = 3
TIME_LIMIT_S = 60.0
# Measured on these seeds: 6/6 fish, 6/6 attempts with the oracle's constant-acceleration filter
# (2026-12-25); 6/8 with constant velocity and the triggered camera, 6/7 with a free-running one
# (2026-12-24). Over 12 episodes of 8 fish the two cameras catch alike (83/103 against 84/105).
# One missed fish, and three failed attempts (6/9), are tolerated (simulator builds differ in the
# last bits); less is a regression.
MIN_FISH_CAUGHT = 5
MIN_ATTEMPT_SUCCESS = 0.66


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    cfg = with_overrides(CellConfig(), count=FISH, perception="oracle", tracker="nearest")
    out = tmp_path_factory.mktemp("catch")
    return run_catch(cfg, len(SEEDS), SEEDS[0], TIME_LIMIT_S, out), out


def test_oracle_episodes_catch_the_fish(report):
    result, _ = report
    caught = sum(e["fish_caught"] for e in result["per_episode"])
    assert caught >= MIN_FISH_CAUGHT, json.dumps(result["per_episode"], indent=1)
    assert result["attempt_success_rate"] >= MIN_ATTEMPT_SUCCESS
    assert result["attempts"] - result["catches"] == sum(result["failures"].values())
    assert result["time_to_grasp_s_median"] is not None and result["time_to_grasp_s_median"] < 10


def test_saved_episode_config_replays_identically(report):
    result, out = report
    again = replay(out / "episode_001.json")
    first = result["per_episode"][1]
    for key in ("attempts", "catches", "fish_caught", "failures"):
        assert again["per_episode"][0][key] == first[key]


def test_the_controller_reads_no_truth():
    """A guard on the product path: the controller gets no handle on the simulator."""
    ep = CatchEpisode(with_overrides(CellConfig(), count=1), 0, 1.0)
    ctrl_refs = vars(ep.controller).values()
    assert not any(type(v).__module__.startswith("sim_fish") for v in ctrl_refs)
    ep.tank.close()
