"""Robot-side drivers of the simulated arm and gripper: what a real cell's controller box does."""

from __future__ import annotations

import mujoco
import numpy as np

from dyngrasp.config import ArmDriverConfig, GripperConfig
from dyngrasp.exceptions import ConfigError
from robots.model import ARM_JOINTS, FINGER_JOINTS


class MujocoArmDriver:
    """Joint PD around commanded (q, qd) on every physics step (1 kHz), inside MuJoCo.

    Each arm actuator's affine bias is set to (0, -kp, -kd) and a command writes
    ctrl = kp q_cmd + kd qd_cmd, so MuJoCo applies tau = kp (q_cmd - q) + kd (qd_cmd - qd),
    limited to the actuator's force range, without a Python call per step. Gravity is
    compensated inside MuJoCo (body gravcomp routed through the actuators), and the commanded
    velocity is fed forward: a position-only loop sags and lags.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, cfg: ArmDriverConfig):
        self.model, self.data = model, data
        self.qpos_adr = np.array([model.joint(n).qposadr[0] for n in ARM_JOINTS])
        self.dof_adr = np.array([model.joint(n).dofadr[0] for n in ARM_JOINTS])
        self.act_ids = np.array([model.actuator(n).id for n in ARM_JOINTS])
        if not (model.actuator_forcelimited[self.act_ids].all()
                and (model.actuator_biastype[self.act_ids] == mujoco.mjtBias.mjBIAS_AFFINE).all()):
            raise ConfigError("robot MJCF: the arm actuators must be force-limited "
                              "<general biastype='affine'> (see robots/rizon4/rizon4.xml)")
        self.tau_max = model.actuator_forcerange[self.act_ids, 1].copy()
        self.kp = np.asarray(cfg.kp, dtype=float)
        self.kd = np.asarray(cfg.kd, dtype=float)
        model.actuator_gainprm[self.act_ids, 0] = 1.0
        model.actuator_biasprm[self.act_ids, :3] = np.stack(
            [np.zeros_like(self.kp), -self.kp, -self.kd], axis=1)
        model.actuator_ctrllimited[self.act_ids] = 0
        self.command(self.q, np.zeros(len(ARM_JOINTS)))

    @property
    def q(self) -> np.ndarray:
        """Measured joint positions (rad)."""
        return self.data.qpos[self.qpos_adr].copy()

    @property
    def qd(self) -> np.ndarray:
        """Measured joint velocities (rad/s)."""
        return self.data.qvel[self.dof_adr].copy()

    def command(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Set the joint position (rad) and velocity (rad/s) to track until the next command."""
        self.q_cmd = np.asarray(q, dtype=float).copy()
        self.qd_cmd = np.asarray(qd, dtype=float).copy()
        self.data.ctrl[self.act_ids] = self.kp * self.q_cmd + self.kd * self.qd_cmd

    def hold(self) -> None:
        """Watchdog behaviour: stay where the arm is now."""
        self.command(self.q, np.zeros(len(ARM_JOINTS)))

    def set_state(self, q: np.ndarray) -> None:
        """Teleport the arm (for resets only): position q, at rest, commanded to stay."""
        self.data.qpos[self.qpos_adr] = q
        self.data.qvel[self.dof_adr] = 0.0
        self.command(q, np.zeros_like(q))


class MujocoGripperDriver:
    """Force-limited parallel gripper whose opening moves at `speed_m_s` (until a force stops it)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, cfg: GripperConfig):
        self.model, self.data, self.cfg = model, data, cfg
        self.act_ids = np.array([model.actuator(n).id for n in FINGER_JOINTS])
        self.qpos_adr = np.array([model.joint(n).qposadr[0] for n in FINGER_JOINTS])
        model.actuator_forcerange[self.act_ids] = [-cfg.force_n, cfg.force_n]
        self.half_max = cfg.max_width_m / 2
        self._rate = cfg.speed_m_s / 2  # setpoint speed per finger (m/s)
        self._target = self.half_max
        self._setpoint = self.half_max
        data.ctrl[self.act_ids] = self._setpoint

    @property
    def width(self) -> float:
        """Measured opening between the pads (m)."""
        return float(self.data.qpos[self.qpos_adr].sum())

    @property
    def commanded_width(self) -> float:
        return 2.0 * self._target

    @property
    def is_moving(self) -> bool:
        return self._setpoint != self._target

    def open(self) -> None:
        self._target = self.half_max

    def close(self) -> None:
        self._target = 0.0

    def command_width(self, width_m: float) -> None:
        self._target = float(np.clip(width_m / 2, 0.0, self.half_max))

    def apply(self, dt_s: float) -> None:
        """Advance the setpoint ramp by one physics step."""
        step = self._rate * dt_s
        self._setpoint += float(np.clip(self._target - self._setpoint, -step, step))
        self.data.ctrl[self.act_ids] = self._setpoint

    def set_open(self) -> None:
        """Teleport fully open (resets only)."""
        self._target = self._setpoint = self.half_max
        self.data.qpos[self.qpos_adr] = self.half_max
        self.data.ctrl[self.act_ids] = self.half_max
