"""Cartesian reference of the servo: a TCP pose that moves toward the goal along straight lines
with bounded speed and acceleration, so that the joint loop can follow it closely."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from dyngrasp.control.kernels import chase


class CartesianReference:
    """Acceleration-limited chase of a (possibly moving) TCP goal in the base frame.

    Translation: the reference velocity heads for goal velocity + a braking-feasible approach
    speed, and changes by at most a_max * dt per tick (one vector norm: straight paths).
    Rotation: rate-limited geodesic step toward the goal orientation.
    """

    def __init__(self, base_T_tcp: np.ndarray, dt_s: float, v_max: float, a_max: float,
                 w_max: float, gain_per_s: float = 10.0):
        self.dt_s, self.v_max, self.a_max, self.w_max, self.gain = dt_s, v_max, a_max, w_max, gain_per_s
        self.reset(base_T_tcp)

    def reset(self, base_T_tcp: np.ndarray) -> None:
        """Start at rest at a pose."""
        self.T = np.array(base_T_tcp, dtype=float)
        self.v = np.zeros(3)
        self.w = np.zeros(3)
        self.a = np.zeros(3)

    def step(self, base_T_goal: np.ndarray, goal_velocity: np.ndarray) -> None:
        """Advance one tick toward the goal pose moving at goal_velocity (m/s, base frame)."""
        dt = self.dt_s
        self.a = chase(self.T, self.v, base_T_goal, goal_velocity, dt, self.v_max, self.a_max,
                       self.gain)

        dr = pin.log3(base_T_goal[:3, :3] @ self.T[:3, :3].T)
        ang = math.sqrt(float(dr @ dr))
        step = self.w_max * dt
        if ang > step:
            dr *= step / ang
        self.w = dr / dt
        self.T[:3, :3] = pin.exp3(dr) @ self.T[:3, :3]

    @property
    def twist(self) -> np.ndarray:
        """(v, w) of the reference (m/s, rad/s), base frame."""
        return np.concatenate([self.v, self.w])
