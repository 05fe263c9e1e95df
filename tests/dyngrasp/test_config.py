import pytest

from dyngrasp.config import CellConfig, ControllerConfig, KalmanConfig, load_config, parse_config
from dyngrasp.exceptions import ConfigError


def test_defaults_are_the_papers(cfg):
    assert cfg.robot.gripper.max_width_m == 0.085
    assert cfg.robot.camera.fovy_deg == 55.0
    assert cfg.servo.stale_timeout_s == 0.1
    assert cfg.sim.fish.count == 8


def test_shipped_config_loads():
    assert isinstance(load_config("configs/cell.yaml"), CellConfig)


def test_the_bin_picking_preset_turns_on_the_pile_options():
    preset = load_config("configs/bin_picking.yaml")
    learned = preset.perception.learned
    assert preset.controller.tracker == "nearest"     # no association weights to compare
    assert learned.shadow_check and learned.half_turn_average and learned.geometry_only
    assert learned.weights == "weights/geometry_v6.pt" and learned.association_weights is None
    defaults = CellConfig().perception.learned
    assert not (defaults.shadow_check or defaults.half_turn_average or defaults.geometry_only)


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


def test_the_paper_and_oracle_presets_load_and_say_what_they_change():
    from dyngrasp.presets import with_overrides

    paper = load_config("configs/paper.yaml")
    assert paper.controller.predictor == "momentum" and not paper.controller.object_centre
    oracle = with_overrides(CellConfig(), perception="oracle")
    assert oracle.controller.perception == "oracle" and oracle.controller.tracker == "nearest"
    assert oracle.controller.grasp_extra_depth_m == 0.0
    assert oracle.controller.kalman.position_noise_m < CellConfig().controller.kalman.position_noise_m
    # Other perceptions bring no preset: the camera filter stays.
    assert with_overrides(CellConfig(), perception="analytic").controller.kalman == CellConfig().controller.kalman


def test_the_task_comes_from_the_tank_unless_given():
    cfg = CellConfig()
    tank = cfg.sim.tank
    assert cfg.task.surface_z == tank.water_z
    assert cfg.task.target_region.min_xyz[2] == tank.floor_z
    given = {"min_xyz": (0, 0, 0), "max_xyz": (1, 1, 1)}
    real = parse_config({"task": {"target_region": given, "drop_xyz": (0.3, 0.5, 0.1), "surface_z": 0.02}})
    assert real.task.surface_z == 0.02 and real.task.target_region.max_xyz == (1, 1, 1)
    with pytest.raises(ConfigError, match="task.drop_xyz"):
        parse_config({"task": {"target_region": given, "surface_z": 0.0}})


def test_a_partial_tuned_section_keeps_its_other_tuned_fields(tmp_path):
    """The camera filter's defaults are tuned, not KalmanConfig's: a config changing one of
    its fields keeps the rest; a section whose default is its class's is unaffected."""
    tuned = ControllerConfig().kalman
    path = tmp_path / "c.yaml"
    path.write_text("controller:\n  kalman:\n    yaw_accel_noise: 20.0\n  tracker: nearest\n")
    cfg = load_config(path)
    assert cfg.controller.kalman == tuned.model_copy(update={"yaw_accel_noise": 20.0})
    assert cfg.controller.kalman != KalmanConfig(yaw_accel_noise=20.0)
    assert cfg.controller.tracker == "nearest"
    path.write_text("controller:\n  kalman:\n    yaw_accel_nois: 20.0\n")
    with pytest.raises(ConfigError, match="yaw_accel_nois"):
        load_config(path)
