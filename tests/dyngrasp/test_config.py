import pytest

from dyngrasp.config import CellConfig, load_config
from dyngrasp.exceptions import ConfigError


def test_defaults_are_the_papers(cfg):
    assert cfg.robot.gripper.max_width_m == 0.085
    assert cfg.robot.camera.fovy_deg == 55.0
    assert cfg.servo.stale_timeout_s == 0.1
    assert cfg.sim.fish.count == 8


def test_shipped_config_loads():
    assert isinstance(load_config("configs/cell.yaml"), CellConfig)


def test_the_bin_picking_preset_turns_on_the_three_pile_options():
    preset = load_config("configs/bin_picking.yaml")
    learned = preset.perception.learned
    assert preset.controller.tracker == "nearest"     # no association weights to compare
    assert learned.friction_check and learned.shadow_check and learned.half_turn_average
    assert learned.weights == "weights/geometry_v2.pt" and learned.association_weights is None
    defaults = CellConfig().perception.learned
    assert not (defaults.friction_check or defaults.shadow_check or defaults.half_turn_average)


def test_unknown_field_names_file_and_field(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("servo:\n  max_jerks: 3\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: servo\.max_jerks: unknown field"):
        load_config(path)


def test_out_of_range_names_file_and_field(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("robot:\n  gripper:\n    force_n: -1\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: robot\.gripper\.force_n: .*greater than 0"):
        load_config(path)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="no such config file"):
        load_config(tmp_path / "nope.yaml")
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="must be a mapping"):
        load_config(path)


def test_cross_field_rules(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("servo:\n  singularity_slowdown_cond: 40\n")
    with pytest.raises(ConfigError, match="singularity_slowdown_cond"):
        load_config(path)
