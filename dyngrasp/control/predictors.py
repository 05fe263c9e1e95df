"""Grasp predictors: where the tracked grasp will be, from the buffer of selected grasps.

A grasp is tracked as its position (m, base frame) and the yaw (rad) of its closing axis; the
gripper is symmetric, so yaw is unwrapped modulo pi.
"""

from __future__ import annotations

from collections import deque
from functools import lru_cache
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

from dyngrasp.config import IMMConfig, KalmanConfig


@dataclass(frozen=True)
class Prediction:
    """Predicted grasp position (m), yaw (rad) and their rates, base frame; with a filter,
    the covariance of (x, y, yaw) at the predicted time (m^2, m rad, rad^2)."""

    position: np.ndarray
    yaw: float
    velocity: np.ndarray
    yaw_rate: float
    covariance: np.ndarray | None = None


def unwrap_half_turn(yaw: float, reference: float) -> float:
    """The yaw + k*pi closest to reference (a parallel gripper is symmetric under pi)."""
    return reference + float((yaw - reference + np.pi / 2) % np.pi - np.pi / 2)


class Predictor(Protocol):
    name: str

    def reset(self) -> None: ...

    def update(self, stamp_s: float, position: np.ndarray, yaw: float,
               speed: tuple[float, np.ndarray] | None = None) -> bool:
        """Add an observation; False when it was rejected as an outlier. speed: (m/s, unit
        horizontal axis), the object's speed along that axis, where it was measured."""

    def predict(self, at_s: float) -> Prediction: ...


class MomentumPredictor:
    """The paper's predictor: last grasp + the mean motion over the buffer."""

    name = "momentum"

    def __init__(self, buffer_size: int = 10):
        self.buffer: deque[tuple[float, np.ndarray, float]] = deque(maxlen=buffer_size)

    def reset(self) -> None:
        self.buffer.clear()

    def update(self, stamp_s: float, position: np.ndarray, yaw: float,
               speed: tuple[float, np.ndarray] | None = None) -> bool:
        if self.buffer:   # the paper's predictor has no use for a speed
            yaw = unwrap_half_turn(yaw, self.buffer[-1][2])
        self.buffer.append((stamp_s, np.asarray(position, dtype=float).copy(), yaw))
        return True

    def predict(self, at_s: float) -> Prediction:
        t1, p1, y1 = self.buffer[-1]
        if len(self.buffer) < 2:
            return Prediction(p1.copy(), y1, np.zeros(3), 0.0)
        t0, p0, y0 = self.buffer[0]
        span = max(t1 - t0, 1e-6)
        v, w = (p1 - p0) / span, (y1 - y0) / span
        dt = at_s - t1
        return Prediction(p1 + v * dt, y1 + w * dt, v, w)


class KalmanPredictor:
    """filterpy Kalman filter on (x, y, z, yaw): constant velocity or acceleration, variable
    frame intervals, Mahalanobis gating of outliers (a restart after `max_gated` in a row)."""

    name = "kalman"

    def __init__(self, cfg: KalmanConfig | None = None):
        self.cfg = cfg or KalmanConfig()
        self.order = 2 if self.cfg.model == "cv" else 3
        self.kf: KalmanFilter | None = None
        self.stamp_s = 0.0
        self.gate = OutlierGate(self.cfg)
        self.rejected_speeds = 0

    @property
    def rejected(self) -> int:
        return self.gate.rejected

    def reset(self) -> None:
        self.kf = None
        self.gate.reset()

    def _start(self, stamp_s: float, z: np.ndarray) -> None:
        n = 4 * self.order
        kf = KalmanFilter(dim_x=n, dim_z=4)
        kf.x = np.zeros(n)
        kf.x[:4] = z
        kf.H = np.zeros((4, n))
        kf.H[:, :4] = np.eye(4)
        kf.R = self._R(float(z[3]))
        kf.P = np.zeros((n, n))
        kf.P[:4, :4] = kf.R
        kf.P[4:, 4:] = np.eye(4 * (self.order - 1)) * 0.3 ** 2
        self.kf, self.stamp_s = kf, stamp_s

    def _F(self, dt: float) -> np.ndarray:
        return transition(self.order, dt)

    def _Q(self, dt: float) -> np.ndarray:
        c = self.cfg
        return process_noise(self.order, dt, c.accel_noise, c.z_accel_noise, c.yaw_accel_noise)

    def update(self, stamp_s: float, position: np.ndarray, yaw: float,
               speed: tuple[float, np.ndarray] | None = None) -> bool:
        if self.kf is None:
            self._start(stamp_s, np.append(position, yaw))
            return True
        kf = self.kf
        yaw = unwrap_half_turn(yaw, float(kf.x[3]))
        z = np.append(np.asarray(position, dtype=float), yaw)
        dt = stamp_s - self.stamp_s
        kf.predict(F=self._F(dt), Q=self._Q(dt))
        self.stamp_s = stamp_s
        kf.R = self._R(yaw)
        verdict = self.gate.check(z - kf.H @ kf.x, kf.H @ kf.P @ kf.H.T + kf.R)
        if verdict == "restart":
            self._start(stamp_s, z)  # the grasp really moved: trust the new evidence
            return True
        if verdict == "reject":
            return False
        kf.update(z)
        if speed is not None and self.cfg.speed_noise_mps is not None:
            self._update_speed(*speed)
        return True

    def _update_speed(self, speed_mps: float, axis_xy: np.ndarray) -> None:
        """A measured speed along a horizontal axis, gated on its own: a tip that merges with
        a neighbour's for a frame gives a wild one."""
        kf = self.kf
        H = np.zeros((1, kf.dim_x))
        H[0, 4:6] = axis_xy
        R = np.array([[self.cfg.speed_noise_mps ** 2]])
        y = speed_mps - float((H @ kf.x)[0])
        if y * y > self.cfg.speed_gate_chi2 * float((H @ kf.P @ H.T + R)[0, 0]):
            self.rejected_speeds += 1
            return
        kf.update(np.array([speed_mps]), R=R, H=H)

    def _R(self, yaw: float) -> np.ndarray:
        return measurement_noise(self.cfg, yaw)

    def predict(self, at_s: float) -> Prediction:
        kf = self.kf
        dt = at_s - self.stamp_s
        F = self._F(dt)
        cov = (F @ kf.P @ F.T + self._Q(dt))[np.ix_(XY_YAW, XY_YAW)]
        return extrapolate(self.cfg.motion, kf.x, F, dt, cov)


XY_YAW = [0, 1, 3]   # the state's x, y and yaw


class OutlierGate:
    """Mahalanobis gating of (x, y, z, yaw) measurements, shared by the filters: a measurement
    outside `gate_chi2` is rejected, and `max_gated` in a row mean the target really moved."""

    def __init__(self, cfg: KalmanConfig):
        self.cfg = cfg
        self.in_a_row = 0
        self.rejected = 0

    def reset(self) -> None:
        """A new track: no rejections in a row (the count over the run stays)."""
        self.in_a_row = 0

    def check(self, y: np.ndarray, S: np.ndarray) -> str:
        """"accept", "reject" or "restart" (start the filter again on this measurement) for the
        innovation y of covariance S."""
        if float(y @ np.linalg.solve(S, y)) <= self.cfg.gate_chi2:
            self.in_a_row = 0
            return "accept"
        self.rejected += 1
        self.in_a_row += 1
        if self.in_a_row >= self.cfg.max_gated:
            self.in_a_row = 0
            return "restart"
        return "reject"


def transition(order: int, dt: float) -> np.ndarray:
    """State transition over dt seconds (state ordered [p, v(, a)] blocks of 4: x, y, z, yaw)."""
    F = np.eye(4 * order)
    F[:4, 4:8] = dt * np.eye(4)
    if order == 3:
        F[:4, 8:12] = 0.5 * dt * dt * np.eye(4)
        F[4:8, 8:12] = dt * np.eye(4)
    return F


def process_noise(order: int, dt: float, accel: float, z_accel: float, yaw_accel: float) -> np.ndarray:
    """Process noise over dt seconds, one white-noise block per axis."""
    noise = np.array([accel, accel, z_accel, yaw_accel]) ** 2
    # The state is [p, v, (a)] with 4 axes each: axis a of derivative i sits at 4 i + a, so
    # the blocks of all axes are one Kronecker product. It runs once a servo tick: filterpy's
    # block at dt = 1 is scaled (entry i, j grows as dt^(4 - i - j)) instead of built anew,
    # which as four calls was a third of the tick's Python time.
    unit, powers = _unit_white_noise(order)
    blocks = unit * max(dt, 1e-6) ** powers
    n = 4 * order
    return (blocks[:, None, :, None] * np.diag(noise)[None, :, None, :]).reshape(n, n)   # kron


@lru_cache(maxsize=None)
def _unit_white_noise(order: int) -> tuple[np.ndarray, np.ndarray]:
    i = np.arange(order)
    return Q_discrete_white_noise(dim=order, dt=1.0, var=1.0), 4.0 - i[:, None] - i[None, :]


def measurement_noise(cfg: KalmanConfig, yaw: float) -> np.ndarray:
    """Noise of a (x, y, z, yaw) measurement at `yaw`: with across_noise_m, the horizontal
    block is diag(along, across)^2 turned to the measured axis."""
    R = np.diag(np.array([cfg.position_noise_m] * 3 + [cfg.yaw_noise_rad]) ** 2)
    if cfg.across_noise_m is not None:
        u = np.array([np.cos(yaw), np.sin(yaw)])
        n = np.array([-u[1], u[0]])
        R[:2, :2] = cfg.position_noise_m ** 2 * np.outer(u, u) + cfg.across_noise_m ** 2 * np.outer(n, n)
    return R


def extrapolate(motion: str, x: np.ndarray, F: np.ndarray, dt: float,
                covariance: np.ndarray | None = None) -> Prediction:
    """A filter state [p, v, ...] dt ahead: as the linear model has it (free), or along the
    body on the arc its yaw rate turns (along_axis)."""
    ahead = F @ x
    if motion == "free":
        return Prediction(ahead[:3].copy(), float(ahead[3]), ahead[4:7].copy(), float(ahead[7]), covariance)
    pred = along_axis(x[:3], float(x[3]), x[4:7], float(x[7]), dt, ahead[2], ahead[6])
    return Prediction(pred.position, pred.yaw, pred.velocity, pred.yaw_rate, covariance)


def along_axis(p: np.ndarray, yaw: float, v: np.ndarray, yaw_rate: float, dt: float,
               z: float, vz: float) -> Prediction:
    """Unicycle extrapolation over dt: the speed along the axis at `yaw` (sign kept: the axis
    is a line), on the arc `yaw_rate` turns it through; height z and its rate as given."""
    u = np.array([np.cos(yaw), np.sin(yaw)])
    speed = float(v[:2] @ u)
    turn = yaw_rate * dt
    yaw_t = yaw + turn
    if abs(turn) < 1e-6:
        moved = speed * dt * u
    else:
        moved = speed / yaw_rate * np.array([np.sin(yaw_t) - np.sin(yaw), np.cos(yaw) - np.cos(yaw_t)])
    velocity = np.array([speed * np.cos(yaw_t), speed * np.sin(yaw_t), vz])
    return Prediction(np.array([*(p[:2] + moved), z]), yaw_t, velocity, yaw_rate)


def make_predictor(name: str, buffer_size: int, kalman: KalmanConfig,
                   imm: IMMConfig | None = None) -> Predictor:
    if name == "momentum":
        return MomentumPredictor(buffer_size)
    if name == "kalman":
        return KalmanPredictor(kalman)
    if name == "imm":
        from dyngrasp.control.imm import IMMPredictor

        return IMMPredictor(kalman, imm or IMMConfig())
    raise ValueError(f"unknown predictor {name!r} (choose momentum, kalman or imm)")
