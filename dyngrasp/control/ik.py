"""Damped least-squares IK of the TCP with adaptive damping, a posture nullspace and joint limits."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from dyngrasp.config import IKConfig
from dyngrasp.control.kernels import damped_pinv, ik_step, pose_error
from dyngrasp.exceptions import IKError
from robots.model import RobotModel


@dataclass(frozen=True)
class IKResult:
    """Joint solution and its TCP error (position m, rotation rad) in the base frame."""

    q: np.ndarray
    converged: bool
    position_error_m: float
    rotation_error_rad: float
    iterations: int


class Linearization(NamedTuple):
    """Kinematics at one q: base_T_tcp, 6x7 Jacobian (base frame), its damped pseudo-inverse,
    the nullspace projector I - J_pinv J, and the Jacobian condition number."""

    base_T_tcp: np.ndarray
    J: np.ndarray
    J_pinv: np.ndarray
    N: np.ndarray
    cond: float


class DifferentialIK:
    """One DLS step at a time on a RobotModel; `solve` iterates to convergence.

    Damping grows as the manipulability sqrt(det(J J^T)) falls below its threshold
    (Nakamura-Hanafusa), the nullspace pulls toward a posture, and every step is clamped
    inside the joint limits shrunk by a margin.
    """

    def __init__(self, robot: RobotModel, cfg: IKConfig | None = None,
                 posture: np.ndarray | None = None):
        self.robot = robot
        self.cfg = cfg or IKConfig()
        self.posture = robot.q_ready.copy() if posture is None else np.asarray(posture, float)
        self.q_lo = robot.q_min + self.cfg.joint_margin_rad
        self.q_hi = robot.q_max - self.cfg.joint_margin_rad

    def linearize(self, q: np.ndarray) -> Linearization:
        """TCP pose, Jacobian, damped pseudo-inverse, nullspace projector and conditioning at q."""
        base_T_tcp, J = self.robot.fk_and_jacobian(q)
        cfg = self.cfg
        J_pinv, N, cond = damped_pinv(J, cfg.damping_min, cfg.damping_max,
                                      cfg.manipulability_threshold)
        return Linearization(base_T_tcp, J, J_pinv, N, cond)

    def step(self, q: np.ndarray, base_T_target: np.ndarray, posture_gain: float | None = None
             ) -> tuple[np.ndarray, np.ndarray, Linearization]:
        """One damped step toward the target: (new q, error before the step, linearization at q).

        posture_gain is the fraction of the posture error removed per step (config default).
        """
        cfg = self.cfg
        base_T_tcp, J = self.robot.fk_and_jacobian(q)
        q_next, err, J_pinv, N, cond = ik_step(
            q, base_T_tcp, J, base_T_target, self.posture,
            cfg.posture_gain if posture_gain is None else posture_gain, cfg.max_step_rad,
            self.q_lo, self.q_hi, cfg.damping_min, cfg.damping_max, cfg.manipulability_threshold)
        return q_next, err, Linearization(base_T_tcp, J, J_pinv, N, cond)

    def solve(self, base_T_target: np.ndarray, q0: np.ndarray,
              max_iterations: int | None = None) -> IKResult:
        """Iterate DLS steps from q0 until the TCP error is within tolerance."""
        base_T_target = np.asarray(base_T_target, dtype=float)
        if base_T_target.shape != (4, 4) or not np.all(np.isfinite(base_T_target)):
            raise IKError("IK target must be a finite 4x4 transform (base_T_target)")
        q = np.clip(np.asarray(q0, dtype=float), self.q_lo, self.q_hi)
        iters = max_iterations or self.cfg.max_iterations
        gain = self.cfg.posture_gain
        for i in range(iters):
            # The damped nullspace is not exact: the posture pull would fight the last
            # millimetres, so it only acts while the TCP is still far from the target.
            q_next, err, _ = self.step(q, base_T_target, gain)
            pos, rot = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
            if pos <= self.cfg.tolerance_m and rot <= self.cfg.tolerance_rad:
                return IKResult(q, True, pos, rot, i)
            if pos < 0.01 and rot < 0.1:
                gain = 0.0
            q = q_next
        err = pose_error(self.robot.base_T_tcp(q), base_T_target)
        pos, rot = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
        ok = pos <= self.cfg.tolerance_m and rot <= self.cfg.tolerance_rad
        return IKResult(q, ok, pos, rot, iters)

    def solve_with_restarts(self, base_T_target: np.ndarray, q0: np.ndarray,
                            rng: np.random.Generator, restarts: int | None = None) -> IKResult:
        """solve() from q0, then from random seeds (config: 30) until one converges."""
        best = self.solve(base_T_target, q0)
        for _ in range(self.cfg.restarts if restarts is None else restarts):
            if best.converged:
                break
            res = self.solve(base_T_target, self.robot.random_configuration(rng, 0.2))
            if res.position_error_m < best.position_error_m or res.converged:
                best = res
        return best
