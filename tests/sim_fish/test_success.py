import numpy as np
import pytest

from sim_fish.tank import FishTank
from tests.sim_fish.scripted import scripted_catch


def nearest_to_centre(tank):
    centre = np.array(tank.cfg.sim.tank.center_xy)
    return min(tank.truth.fish(), key=lambda f: np.linalg.norm(f.world_T_fish[:2, 3] - centre)).fish_id


@pytest.fixture
def tank(cfg):
    t = FishTank(cfg, seed=5)
    yield t
    t.close()


def test_a_held_lifted_fish_counts_as_caught(tank, robot):
    fish = nearest_to_centre(tank)
    scripted_catch(tank, robot, fish)
    assert tank.catches.caught[fish]
    assert tank.catches.caught.sum() == 1
    assert [f for _, f in tank.caught_log] == [fish]
    assert 0.015 < tank.gripper.width < 0.04  # the pads stopped on the fish


def test_a_pushed_fish_does_not_count(tank, robot):
    fish = nearest_to_centre(tank)
    scripted_catch(tank, robot, fish, lateral_offset_m=0.04)  # a pad lands on the fish
    assert not tank.catches.caught.any()


def test_a_fish_dropped_before_one_second_does_not_count(tank, robot):
    fish = nearest_to_centre(tank)
    scripted_catch(tank, robot, fish, drop_after_s=0.4)
    assert not tank.catches.caught.any()
    assert tank.truth.fish()[fish].world_T_fish[2, 3] < tank.cfg.sim.tank.water_z + 0.05
