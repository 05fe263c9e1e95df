"""The simulated cell: MuJoCo physics of the arm, gripper, water and fish, stepped at 1 kHz."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from dyngrasp.config import CellConfig
from robots.mujoco_driver import MujocoArmDriver, MujocoGripperDriver
from sim_fish.camera import RGBDFrame, WristCamera
from sim_fish.fish import FishSchool
from sim_fish.scene import build_scene_xml, fish_shape
from sim_fish.success import CatchDetector
from sim_fish.truth import GroundTruth

BEHAVIOUR_PERIOD_S = 0.01
SUCCESS_PERIOD_S = 0.01


@dataclass(frozen=True)
class RobotState:
    """What the robot reports: joint state (rad, rad/s) and gripper opening (m)."""

    q: np.ndarray
    qd: np.ndarray
    gripper_width_m: float
    stamp_ns: int


def sample_fish_poses(cfg: CellConfig, rng: np.random.Generator,
                      min_separation_m: float = 0.13) -> list[tuple[np.ndarray, float]]:
    """Non-overlapping start poses (position, yaw) inside the tank, at swimming depth."""
    tank, fish = cfg.sim.tank, cfg.sim.fish
    lo = np.array(tank.center_xy) - np.array(tank.size_xy) / 2 + fish.wall_margin_m
    hi = np.array(tank.center_xy) + np.array(tank.size_xy) / 2 - fish.wall_margin_m
    poses: list[tuple[np.ndarray, float]] = []
    sep = min_separation_m
    while len(poses) < fish.count:
        for _ in range(2000):
            xy = rng.uniform(lo, hi)
            if all(np.linalg.norm(xy - p[0][:2]) >= sep for p in poses):
                z = tank.water_z - np.mean(fish.swim_depth_m)
                poses.append((np.array([xy[0], xy[1], z]), float(rng.uniform(-np.pi, np.pi))))
                break
        else:
            sep *= 0.8  # a crowded tank: accept closer neighbours rather than loop forever
    return poses


class FishTank:
    """The whole simulated cell. Drivers, camera and fish are advanced by `step`."""

    def __init__(self, cfg: CellConfig | None = None, seed: int = 0,
                 fish_poses: list[tuple[np.ndarray, float]] | None = None):
        """fish_poses: (position, yaw) of every fish at the start (default: seeded, apart)."""
        self.cfg = cfg or CellConfig()
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        poses = sample_fish_poses(self.cfg, self.rng) if fish_poses is None else fish_poses
        if len(poses) != self.cfg.sim.fish.count:
            raise ValueError(f"{len(poses)} fish poses for sim.fish.count = {self.cfg.sim.fish.count}")
        xml = build_scene_xml(self.cfg, poses)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.dt_s = self.model.opt.timestep
        self.arm = MujocoArmDriver(self.model, self.data, self.cfg.driver)
        self.gripper = MujocoGripperDriver(self.model, self.data, self.cfg.robot.gripper)
        self.arm.set_state(np.array(self.cfg.robot.q_ready))
        self.gripper.set_open()
        mujoco.mj_forward(self.model, self.data)
        water_z = self.cfg.sim.tank.water_z
        self.school = FishSchool(self.model, self.data, self.cfg.sim.fish, self.cfg.sim.tank,
                                 np.random.default_rng(self.rng.integers(1 << 63)))
        self.truth = GroundTruth(self.model, self.data, self.school)
        self.catches = CatchDetector(self.model, self.data, self.school, water_z)
        self.camera = WristCamera(self.model, self.data, self.cfg.robot.camera,
                                  self.cfg.robot.camera_noise, water_z,
                                  np.random.default_rng(self.rng.integers(1 << 63)))
        self._next_behaviour_s = 0.0
        self._next_success_s = 0.0
        self.caught_log: list[tuple[float, int]] = []

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    @property
    def stamp_ns(self) -> int:
        return int(round(self.data.time * 1e9))

    def step(self, n: int = 1) -> None:
        """Advance n physics steps (drivers, fish behaviour, success detection included).

        MuJoCo runs the arm's PD loop itself, so the steps between two events (a fish
        behaviour update, a success check, a step of a moving gripper's ramp) go to mj_step
        in one call.
        """
        m, d = self.model, self.data
        dt = self.dt_s
        while n > 0:
            t = d.time
            if t >= self._next_behaviour_s:
                self.school.update(t)
                self._next_behaviour_s = t + BEHAVIOUR_PERIOD_S
            chunk = 1
            if not self.gripper.is_moving:
                # Steps until the next event is due (its check passes at time >= due).
                due = min(self._next_behaviour_s, self._next_success_s)
                chunk = min(n, max(1, math.ceil((due - t) / dt - 1e-6)))
            self.gripper.apply(dt)
            mujoco.mj_step(m, d, chunk)
            n -= chunk
            if d.time >= self._next_success_s:
                for fish in self.catches.update(d.time):
                    self.school.stop(fish)
                    self.caught_log.append((float(d.time), fish))
                self._next_success_s = d.time + SUCCESS_PERIOD_S

    def robot_state(self) -> RobotState:
        return RobotState(self.arm.q, self.arm.qd, self.gripper.width, self.stamp_ns)

    def capture(self) -> RGBDFrame:
        return self.camera.capture(self.stamp_ns)

    def fish_remaining(self) -> int:
        return int((~self.catches.caught).sum())

    def shape_of(self, fish_id: int) -> str:
        return fish_shape(fish_id).name

    def close(self) -> None:
        self.camera.close()
