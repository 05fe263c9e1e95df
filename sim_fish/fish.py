"""Robot-fish behaviour: thrust along the heading, turns, speed changes, wall avoidance, depth hold.

Fish are dynamic free bodies; this module only writes forces (xfrc_applied) and buoyancy
(body_gravcomp), like the fish's own motor and its float would.
"""

from __future__ import annotations

import mujoco
import numpy as np

from dyngrasp.config import FishConfig, TankConfig
from dyngrasp.geometry import wrap_angle
from sim_fish.scene import fish_shape


class FishSchool:
    """All fish of one tank; `update` is called at the behaviour rate (100-200 Hz)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, fish: FishConfig,
                 tank: TankConfig, rng: np.random.Generator):
        self.model, self.data, self.cfg, self.tank, self.rng = model, data, fish, tank, rng
        n = fish.count
        self.n = n
        self.body_ids = np.array([model.body(f"fish{i}").id for i in range(n)], dtype=int)
        self.geom_ids = np.array([model.geom(f"fish{i}").id for i in range(n)], dtype=int)
        self.dof_adr = np.array([model.joint(f"fish{i}").dofadr[0] for i in range(n)], dtype=int)
        self.half_sizes = np.array([fish_shape(i).half_size for i in range(n)]).reshape(n, 3)
        self.mass = model.body_mass[self.body_ids].copy()
        self.inertia = model.body_inertia[self.body_ids].copy()
        self.active = np.ones(n, dtype=bool)  # False once caught: the fish stops swimming
        self.speed_des = np.zeros(n)
        self.yaw_des = np.zeros(n)
        self.depth_des = np.zeros(n)
        self.next_change_s = np.zeros(n)
        self.submerged = np.ones(n)
        lo = np.array(tank.center_xy) - np.array(tank.size_xy) / 2 + fish.wall_margin_m
        hi = np.array(tank.center_xy) + np.array(tank.size_xy) / 2 - fish.wall_margin_m
        self._inner_lo, self._inner_hi = lo, hi

    def _resample(self, i: int, now_s: float, yaw: float) -> None:
        cfg = self.cfg
        v_max = cfg.max_speed_mps * cfg.speed_scale
        # One change in five is a pause or a crawl: speed changes are what break momentum.
        self.speed_des[i] = self.rng.uniform(0.0, 0.25 * v_max) if self.rng.random() < 0.2 \
            else self.rng.uniform(0.3 * v_max, v_max)
        self.yaw_des[i] = wrap_angle(yaw + self.rng.uniform(-1.2, 1.2))
        self.depth_des[i] = self.rng.uniform(*cfg.swim_depth_m)
        self.next_change_s[i] = now_s + self.rng.uniform(*cfg.change_interval_s)

    def update(self, now_s: float) -> None:
        """Recompute every fish's thrust, steering, depth-hold and buoyancy (vectorised)."""
        m, d = self.model, self.data
        bid = self.body_ids
        R = d.xmat[bid].reshape(-1, 3, 3)
        pos = d.xpos[bid]
        half = self.half_sizes
        frac = np.clip((self.tank.water_z - (pos[:, 2] - half[:, 2])) / (2 * half[:, 2]), 0.0, 1.0)
        self.submerged[:] = frac
        m.body_gravcomp[bid] = frac
        swim = self.active & (frac >= 0.05)

        heading = R[:, :, 0]
        yaw = np.arctan2(heading[:, 1], heading[:, 0])
        for i in np.flatnonzero(swim & (now_s >= self.next_change_s)):
            self._resample(i, now_s, float(yaw[i]))

        qvel = d.qvel
        v_world = qvel[self.dof_adr[:, None] + np.arange(3)]
        w_world = np.einsum("nij,nj->ni", R, qvel[self.dof_adr[:, None] + np.arange(3, 6)])
        speed = (v_world * heading).sum(1)

        look = pos[:, :2] + heading[:, :2] * (half[:, :1] + 0.04 + 0.6 * np.maximum(speed, 0.0)[:, None])
        near_wall = swim & ((look < self._inner_lo).any(1) | (look > self._inner_hi).any(1))
        for i in np.flatnonzero(near_wall):
            to_center = np.asarray(self.tank.center_xy) - pos[i, :2]
            self.yaw_des[i] = float(np.arctan2(to_center[1], to_center[0]) + self.rng.uniform(-0.6, 0.6))
            self.next_change_s[i] = max(self.next_change_s[i], now_s + 0.4)

        mass, inertia = self.mass, self.inertia
        yaw_err = wrap_angle(self.yaw_des - yaw)
        # A fish turns before it swims on: thrust fades with the heading error (none beyond a
        # right angle), so that one turned back from a wall does not jam itself into the corner.
        thrust = np.clip(mass * 6.0 * (self.speed_des - speed) + 0.05 * self.speed_des,
                         0.0, self.cfg.max_thrust_n) * frac * np.maximum(np.cos(yaw_err), 0.0)
        force = np.zeros((self.n, 3))
        force[:, :2] = thrust[:, None] * heading[:, :2]
        z_des = self.tank.water_z - self.depth_des
        force[:, 2] = frac * mass * (40.0 * (z_des - pos[:, 2]) - 8.0 * v_world[:, 2])
        torque = np.zeros((self.n, 3))
        torque[:, 2] = inertia[:, 2] * (60.0 * yaw_err - 12.0 * w_world[:, 2])
        # Self-righting about roll and pitch (the robot fish's keel): z_body x z_world.
        z_body = R[:, :, 2]
        tilt = np.stack([z_body[:, 1], -z_body[:, 0]], axis=1)
        torque[:, :2] = (frac * inertia[:, :2].mean(1))[:, None] * (300.0 * tilt - 25.0 * w_world[:, :2])
        wrench = np.concatenate([force, torque], axis=1)
        wrench[~swim] = 0.0
        d.xfrc_applied[bid] = wrench

    def stop(self, i: int) -> None:
        """A caught fish stops swimming (its forces stay zero from now on)."""
        self.active[i] = False
        self.data.xfrc_applied[self.body_ids[i]] = 0.0
