"""The interacting-multiple-model predictor (`controller.predictor: imm`) for targets that hold
a course, then turn: filterpy's `IMMEstimator` over two constant-velocity Kalman filters on
(x, y, z, yaw) and their rates, a cruise model (the `kalman` section's process noise) and a
manoeuvre model whose speed and yaw rate may change fast. Their weights follow how well each
explained the measurements, so the filter is smooth on a straight run and quick in a turn.
Predictions extrapolate the mixed state along the body on the arc its yaw rate turns
(`kalman.motion: along_axis`), which is a coordinated turn. Base frame.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import IMMEstimator, KalmanFilter

from dyngrasp.config import IMMConfig, KalmanConfig
from dyngrasp.control.predictors import (XY_YAW, OutlierGate, Prediction, extrapolate,
                                         measurement_noise, process_noise, transition,
                                         unwrap_half_turn)

CRUISE, MANOEUVRE = 0, 1


class IMMPredictor:
    """Cruise and manoeuvre models mixed by their likelihoods; `weights` are theirs now."""

    name = "imm"

    def __init__(self, kalman: KalmanConfig | None = None, cfg: IMMConfig | None = None):
        self.kcfg, self.cfg = kalman or KalmanConfig(), cfg or IMMConfig()
        k, c = self.kcfg, self.cfg
        # (accel, z accel, yaw accel) process noise of each model
        self._noise = [(k.accel_noise, k.z_accel_noise, k.yaw_accel_noise),
                       (max(c.turn_accel_noise, k.accel_noise), k.z_accel_noise,
                        max(c.turn_yaw_accel_noise, k.yaw_accel_noise))]
        p = c.switch_p
        self._M = np.array([[1 - p, p], [p, 1 - p]])
        self.imm: IMMEstimator | None = None
        self.stamp_s = 0.0
        self.gate = OutlierGate(self.kcfg)

    @property
    def weights(self) -> np.ndarray:
        """(cruise, manoeuvre) model probabilities."""
        return np.array([1 - self.cfg.turn_p0, self.cfg.turn_p0]) if self.imm is None else self.imm.mu.copy()

    def reset(self) -> None:
        self.imm = None
        self.gate.reset()

    def _start(self, stamp_s: float, z: np.ndarray) -> None:
        filters = []
        for _ in self._noise:
            kf = KalmanFilter(dim_x=8, dim_z=4)
            kf.x = np.zeros(8)
            kf.x[:4] = z
            kf.H = np.hstack([np.eye(4), np.zeros((4, 4))])
            kf.R = measurement_noise(self.kcfg, float(z[3]))
            kf.P = np.zeros((8, 8))
            kf.P[:4, :4] = kf.R
            kf.P[4:, 4:] = np.eye(4) * 0.3 ** 2
            filters.append(kf)
        p0 = self.cfg.turn_p0
        self.imm = IMMEstimator(filters, np.array([1 - p0, p0]), self._M)
        self.stamp_s = stamp_s

    def _set_models(self, dt: float) -> None:
        F = transition(2, dt)
        for kf, noise in zip(self.imm.filters, self._noise):
            kf.F, kf.Q = F, process_noise(2, dt, *noise)

    def update(self, stamp_s: float, position: np.ndarray, yaw: float,
               speed: tuple[float, np.ndarray] | None = None) -> bool:
        if self.imm is None:
            self._start(stamp_s, np.append(position, yaw))
            return True
        imm = self.imm
        self._set_models(stamp_s - self.stamp_s)
        imm.predict()
        self.stamp_s = stamp_s
        yaw = unwrap_half_turn(yaw, float(imm.x[3]))
        z = np.append(np.asarray(position, dtype=float), yaw)
        R = measurement_noise(self.kcfg, yaw)
        H = imm.filters[0].H
        verdict = self.gate.check(z - H @ imm.x, H @ imm.P @ H.T + R)
        if verdict == "restart":
            self._start(stamp_s, z)   # the target really moved: trust the new evidence
            return True
        if verdict == "reject":
            return False
        for kf in imm.filters:
            kf.R = R
        imm.update(z)
        if speed is not None and self.kcfg.speed_noise_mps is not None:
            self._update_speed(*speed)
        return True

    def _update_speed(self, speed_mps: float, axis_xy: np.ndarray) -> None:
        """A measured speed along a horizontal axis, into each model (gated on the mixture:
        a tip merging with a neighbour's for a frame gives a wild one)."""
        H = np.zeros((1, 8))
        H[0, 4:6] = axis_xy
        R = np.array([[self.kcfg.speed_noise_mps ** 2]])
        imm = self.imm
        y = speed_mps - float((H @ imm.x)[0])
        if y * y > self.kcfg.speed_gate_chi2 * float((H @ imm.P @ H.T + R)[0, 0]):
            return
        for kf in imm.filters:
            kf.update(np.array([speed_mps]), R=R, H=H)
        imm._compute_state_estimate()   # the mixture of the updated models, as after `update`

    def predict(self, at_s: float) -> Prediction:
        imm = self.imm
        dt = at_s - self.stamp_s
        F = transition(2, dt)
        # Each model's spread dt ahead, mixed by its weight, plus the models' disagreement.
        cov = np.zeros((8, 8))
        for kf, noise, w in zip(imm.filters, self._noise, imm.mu):
            d = F @ (kf.x - imm.x)
            cov += w * (F @ kf.P @ F.T + process_noise(2, dt, *noise) + np.outer(d, d))
        return extrapolate(self.kcfg.motion, imm.x, F, dt, cov[np.ix_(XY_YAW, XY_YAW)])
