"""Kinematic model of the 7-DoF arm (Pinocchio), loaded from the same MJCF that MuJoCo simulates."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from dyngrasp.config import RobotConfig
from robots import mjcf_path

ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("finger_left", "finger_right")
TCP_FRAME = "tcp"
CAMERA_FRAME = "wrist_cam"


class RobotModel:
    """Arm kinematics in the base frame: limits, FK and Jacobians of the TCP and the camera.

    The gripper fingers are locked out of the Pinocchio model, so q is always the 7 arm joints.
    Jacobians are 6x7, rows (linear, angular), expressed in the base frame at the frame origin.
    """

    def __init__(self, cfg: RobotConfig | None = None):
        self.cfg = cfg or RobotConfig()
        self.mjcf: Path = mjcf_path(self.cfg.mjcf)
        full = pin.buildModelFromMJCF(str(self.mjcf))
        lock = [full.getJointId(name) for name in FINGER_JOINTS]
        self.model: pin.Model = pin.buildReducedModel(full, lock, pin.neutral(full))
        self.data: pin.Data = self.model.createData()
        self.nq = self.model.nq
        self.tcp_id = self.model.getFrameId(TCP_FRAME)
        self.camera_id = self.model.getFrameId(CAMERA_FRAME)

        spec = mujoco.MjModel.from_xml_path(str(self.mjcf))
        self.q_min = self.model.lowerPositionLimit.copy()
        self.q_max = self.model.upperPositionLimit.copy()
        self.v_max = np.array(spec.numeric("joint_velocity_limits").data, dtype=float)
        self.tau_max = np.array([spec.actuator(n).forcerange[1] for n in ARM_JOINTS])
        self.q_home = np.array(self.cfg.q_home, dtype=float)
        self.q_ready = np.array(self.cfg.q_ready, dtype=float)

    def _update(self, q: np.ndarray) -> None:
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)

    def fk(self, q: np.ndarray, frame_id: int | None = None) -> np.ndarray:
        """base_T_frame (4x4) at q; the TCP by default."""
        self._update(np.asarray(q, dtype=float))
        return self.data.oMf[self.tcp_id if frame_id is None else frame_id].homogeneous.copy()

    def base_T_tcp(self, q: np.ndarray) -> np.ndarray:
        """TCP pose in the base frame."""
        return self.fk(q, self.tcp_id)

    def base_T_cam(self, q: np.ndarray) -> np.ndarray:
        """Wrist camera optical frame (OpenCV: x right, y down, z forward) in the base frame."""
        return self.fk(q, self.camera_id)

    @property
    def tcp_T_cam(self) -> np.ndarray:
        """The wrist camera's optical frame in the TCP frame: fixed by the mount."""
        q = self.q_ready
        return np.linalg.inv(self.base_T_tcp(q)) @ self.base_T_cam(q)

    def jacobian(self, q: np.ndarray, frame_id: int | None = None) -> np.ndarray:
        """6x7 frame Jacobian (linear; angular) in the base frame; the TCP by default."""
        q = np.asarray(q, dtype=float)
        fid = self.tcp_id if frame_id is None else frame_id
        return pin.computeFrameJacobian(self.model, self.data, q, fid, pin.LOCAL_WORLD_ALIGNED)

    def fk_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(base_T_tcp, 6x7 TCP Jacobian) from one kinematics pass."""
        q = np.asarray(q, dtype=float)
        J = pin.computeFrameJacobian(self.model, self.data, q, self.tcp_id, pin.LOCAL_WORLD_ALIGNED)
        pin.updateFramePlacement(self.model, self.data, self.tcp_id)
        return self.data.oMf[self.tcp_id].homogeneous.copy(), J

    def within_limits(self, q: np.ndarray, margin: float = 0.0) -> bool:
        """True when every joint is inside its position limits shrunk by margin (rad)."""
        return bool(np.all(q >= self.q_min + margin) and np.all(q <= self.q_max - margin))

    def random_configuration(self, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
        """Uniform sample inside the (shrunk) joint limits."""
        return rng.uniform(self.q_min + margin, self.q_max - margin)
