"""Seeded RGB-D sequences over the swimming tank with every fish's true pose: what
`dyngrasp eval tracking` scores trackers on and what `dyngrasp train association` learns from.
The gripper points straight down over the water, held or moving down as on an approach.
Truth is for labels and scores only."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import mujoco
import numpy as np

from dyngrasp.config import CellConfig
from dyngrasp.control.ik import DifferentialIK
from dyngrasp.exceptions import DyngraspError
from dyngrasp.geometry import in_own_frames, make_T, top_down_R
from dyngrasp.perception.frame import RGBDFrame
from robots.model import RobotModel
from sim_fish.scene import FISH_SHAPES
from sim_fish.tank import FishTank, sample_fish_poses
from sim_fish.truth import FishState

FISH_MARGIN_M = 0.015   # a grasp centre this far outside a fish's box still belongs to it


@dataclass(frozen=True)
class SequenceSpec:
    """One sequence: crossing puts two identical fish on crossing courses under the camera.
    The gripper points straight down, its TCP tcp_height_m above the water, then moves
    linearly to end_height_m (None: stays), as on an approach; the wrist camera looks
    where the TCP points, from its mount. The other fish of a crossing start at the tank's
    far ends; with others_idle they stay there (else they swim in after a few seconds)."""

    seed: int
    crossing: bool
    duration_s: float = 6.0
    rate_hz: float = 10.0
    tcp_height_m: float = 0.3
    end_height_m: float | None = None
    others_idle: bool = False   # crossing: the other fish hold still at the tank's far ends


@dataclass(frozen=True)
class SequenceFrame:
    frame: RGBDFrame
    fish: list[FishState]   # at capture


def crossing_pair(cfg: CellConfig) -> tuple[int, int]:
    """Two fish of the same kind (the school cycles through the kinds)."""
    k = len(FISH_SHAPES)
    if cfg.sim.fish.count <= k:
        raise DyngraspError(f"crossing sequences need two fish of one kind: sim.fish.count > {k}")
    return 0, k


def _crossing_poses(cfg: CellConfig, rng: np.random.Generator) -> list[tuple[np.ndarray, float]]:
    tank = cfg.sim.tank
    cx, cy = tank.center_xy
    z = tank.water_z - np.mean(cfg.sim.fish.swim_depth_m)
    a, b = crossing_pair(cfg)
    off = rng.uniform(0.015, 0.04)
    far = sample_fish_poses(cfg, rng)
    poses = []
    for i in range(cfg.sim.fish.count):
        if i == a:
            poses.append((np.array([cx - 0.1, cy - off, z]), rng.uniform(-0.15, 0.15)))
        elif i == b:
            poses.append((np.array([cx + 0.1, cy + off, z]), np.pi + rng.uniform(-0.15, 0.15)))
        else:   # the others keep to the tank's far ends, out of the camera's view
            p, yaw = far[i]
            end = np.sign(p[1] - cy) or 1.0
            y = cy + end * (tank.size_xy[1] / 2 - cfg.sim.fish.wall_margin_m - 0.02)
            poses.append((np.array([p[0], y, z]), yaw))
    return poses


class ArmHolder:
    """Puts the arm where the gripper points straight down from a height above the water."""

    def __init__(self, tank: FishTank, robot: RobotModel, seed: int):
        self.tank = tank
        self.ik = DifferentialIK(robot, tank.cfg.ik)
        self.rng = np.random.default_rng(seed)
        self.q = np.array(tank.cfg.robot.q_ready)

    def place(self, xy: np.ndarray, height_m: float, yaw: float) -> None:
        target = make_T(top_down_R(yaw), [xy[0], xy[1], self.tank.cfg.sim.tank.water_z + height_m])
        res = self.ik.solve_with_restarts(target, self.q, self.rng)
        if not res.converged:
            raise DyngraspError(f"no arm pose puts the TCP {height_m} m over {xy.tolist()}")
        self.q = res.q
        self.tank.arm.set_state(res.q)


def fish_sequence(cfg: CellConfig, spec: SequenceSpec) -> Iterator[SequenceFrame]:
    """Frames at spec.rate_hz for spec.duration_s; the tank is built from spec.seed."""
    rng = np.random.default_rng(spec.seed)
    poses = _crossing_poses(cfg, rng) if spec.crossing else None
    tank = FishTank(cfg, seed=spec.seed, fish_poses=poses)
    robot = RobotModel(cfg.robot)
    try:
        look = np.array(cfg.sim.tank.center_xy) + (0 if spec.crossing else rng.uniform(-0.08, 0.08, 2))
        yaw = rng.uniform(-np.pi, np.pi)
        arm = ArmHolder(tank, robot, spec.seed)
        arm.place(look, spec.tcp_height_m, yaw)
        tank.step(1)
        if spec.crossing:   # hold both courses until they have crossed
            s, vmax = tank.school, cfg.sim.fish.max_speed_mps * cfg.sim.fish.speed_scale
            pair = crossing_pair(cfg)
            for i in pair:
                s.yaw_des[i], s.speed_des[i] = poses[i][1], rng.uniform(0.5, 0.8) * vmax
                s.next_change_s[i] = 0.2 / s.speed_des[i] + 0.3
            if spec.others_idle:   # no thrust and no new course: depth and keel still held
                others = np.setdiff1d(np.arange(s.n), pair)
                s.speed_des[others], s.next_change_s[others] = 0.0, np.inf
        steps = max(1, round(1.0 / (spec.rate_hz * tank.dt_s)))
        n = int(round(spec.duration_s * spec.rate_hz))
        for k in range(n):
            tank.step(steps)
            if spec.end_height_m is not None:
                h = spec.tcp_height_m + (spec.end_height_m - spec.tcp_height_m) * (k + 1) / n
                arm.place(look, h, yaw)
                mujoco.mj_forward(tank.model, tank.data)   # the camera follows before capture
            yield SequenceFrame(tank.capture(), tank.truth.fish())
    finally:
        tank.close()


def fish_of(points_world: np.ndarray, fish: list[FishState],
            margin_m: float = FISH_MARGIN_M) -> np.ndarray:
    """(N,) the fish each point lies on (inside its box grown by margin_m), -1 for none;
    the nearest centre wins where boxes overlap."""
    out = np.full(len(points_world), -1)
    best = np.full(len(points_world), np.inf)
    for f in fish:
        local = (points_world - f.world_T_fish[:3, 3]) @ f.world_T_fish[:3, :3]
        inside = (np.abs(local) <= np.asarray(f.half_size) + margin_m).all(axis=1)
        d = np.linalg.norm(local, axis=1)
        take = inside & (d < best)
        out[take], best[take] = f.fish_id, d[take]
    return out


def fish_T_points(poses_world: np.ndarray, ids: np.ndarray, fish: list[FishState]) -> np.ndarray:
    """(N, 4, 4) poses moved into the frame of the fish each one lies on (identity for none)."""
    world_T_fish = np.zeros((max((f.fish_id for f in fish), default=-1) + 1, 4, 4))
    for f in fish:
        world_T_fish[f.fish_id] = f.world_T_fish
    return in_own_frames(poses_world, ids, world_T_fish)
