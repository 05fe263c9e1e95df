"""Cartesian reference of the servo: a TCP pose that moves toward the goal along straight lines
with bounded speed and acceleration, so that the joint loop can follow it closely."""

from __future__ import annotations

import numpy as np

from dyngrasp.control.kernels import reference_step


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
        self.a = np.zeros(3)
        self.twist = np.zeros(6)   # (v, w) of the last step (m/s, rad/s), base frame

    def step(self, base_T_goal: np.ndarray, goal_velocity: np.ndarray) -> None:
        """Advance one tick toward the goal pose moving at goal_velocity (m/s, base frame)."""
        self.a, self.twist = reference_step(self.T, self.v, base_T_goal, goal_velocity,
                                            self.dt_s, self.v_max, self.a_max, self.w_max,
                                            self.gain)
