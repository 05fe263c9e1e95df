"""The perception a cell config names (`controller.perception`), built in one place."""

from __future__ import annotations

from dyngrasp.config import CellConfig


def make_perception(cfg: CellConfig, truth, seed: int = 0):
    """truth: anything with `fish()` (GroundTruth, or TruthSnapshot over the wire); only the
    `oracle` baseline reads it (simulator truth: it lives beside the simulator, `sim_fish`)."""
    name = cfg.controller.perception
    if name == "oracle":
        from sim_fish.oracle import OraclePerception  # noqa: PLC0415 - the baseline only

        return OraclePerception(truth, cfg.task.surface_z, cfg.robot.camera.min_range_m)
    from dyngrasp.perception.frame_perception import FramePerception
    from robots.model import RobotModel

    return FramePerception(cfg.perception, cfg.robot.camera, RobotModel(cfg.robot).tcp_T_cam,
                           seed=seed, detector=name)
