"""The servo loop: Cartesian TCP targets -> IK -> Ruckig -> safe joint commands, one tick at a time."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ruckig import (ControlInterface, InputParameter, OutputParameter, Result, Ruckig, RuckigError,
                    Synchronization)

from dyngrasp.config import IKConfig, ServoConfig
from dyngrasp.control.ik import DifferentialIK
from dyngrasp.control.kernels import (extrapolated_goal, is_valid_target, scale_uniformly,
                                      velocity_reference, within_limits)
from dyngrasp.control.reference import CartesianReference
from dyngrasp.control.safety import ServoStatus, WorkspaceBox, singularity_scale
from dyngrasp.exceptions import InvalidTargetError
from robots.model import RobotModel


@dataclass(frozen=True)
class CartesianTarget:
    """TCP target in the base frame, with its twist (linear m/s; angular rad/s, base frame)."""

    base_T_tcp: np.ndarray
    twist: np.ndarray
    stamp_s: float


@dataclass(frozen=True)
class JointCommand:
    """What the servo sends to the robot on one tick (rad, rad/s, rad/s^2)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    status: ServoStatus


class Servo:
    """Follows a moving TCP target smoothly within joint position/velocity/acceleration/jerk limits.

    Each tick: extrapolate the target to now with its twist, clamp it into the workspace, move a
    Cartesian reference toward it within linear/angular speed limits, take IK steps on the
    reference warm-started from the last solution, and steer the commanded joint state toward
    that solution with a velocity reference = feed-forward (J^+ twist) + P gain x error. Ruckig's
    velocity interface turns the reference into a jerk-limited command. (Replanning a
    time-optimal position trajectory every tick chatters on a moving target; this does not.)
    The commanded state is fed back; measured state only seeds `reset`.
    """

    def __init__(self, robot: RobotModel, cfg: ServoConfig | None = None,
                 ik_cfg: IKConfig | None = None):
        self.robot = robot
        self.cfg = cfg or ServoConfig()
        self.dt_s = 1.0 / self.cfg.rate_hz
        self.ik = DifferentialIK(robot, ik_cfg)
        n = robot.nq
        self.v_max = robot.v_max * self.cfg.velocity_scale
        self.a_max = np.asarray(self.cfg.max_acceleration, dtype=float)
        self._a_ff_max = 0.5 * self.a_max
        self.workspace = WorkspaceBox(self.cfg.workspace)
        # Where braking must have stopped a joint: halfway into the IK margin.
        self._q_stop_lo = robot.q_min + 0.5 * self.ik.cfg.joint_margin_rad
        self._q_stop_hi = robot.q_max - 0.5 * self.ik.cfg.joint_margin_rad
        self._otg = Ruckig(n, self.dt_s)
        self._inp = InputParameter(n)
        self._out = OutputParameter(n)
        self._inp.control_interface = ControlInterface.Velocity
        self._inp.synchronization = Synchronization.No
        self._inp.max_acceleration = self.a_max
        self._inp.max_jerk = np.asarray(self.cfg.max_jerk, dtype=float)
        self._speed_scale = math.nan  # the v_max scale last given to Ruckig
        self._zeros = np.zeros(n)
        self._posture_gain_per_step = (self.cfg.posture_gain_per_s * self.dt_s
                                       / self.cfg.ik_iterations_per_tick)
        self.limit_violations = 0
        self.reference = CartesianReference(
            robot.base_T_tcp(robot.q_ready), self.dt_s, self.cfg.max_linear_speed_mps,
            self.cfg.max_linear_acceleration_mps2, self.cfg.max_angular_speed_rps)
        self.reset(robot.q_ready)

    # --- inputs -------------------------------------------------------------------------------

    def reset(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """(Re)start from the measured joint state; forgets the target."""
        self.q = np.asarray(q, dtype=float).copy()
        self.qd = self._zeros.copy() if qd is None else np.asarray(qd, dtype=float).copy()
        self.qdd = self._zeros.copy()
        self._state_is_ruckigs = False
        self.q_ik = np.clip(self.q, self.ik.q_lo, self.ik.q_hi)
        self._target: CartesianTarget | None = None
        self.reference.reset(self.robot.base_T_tcp(self.q_ik))

    def set_target(self, base_T_tcp: np.ndarray, stamp_s: float,
                   twist: np.ndarray | None = None) -> None:
        """Servo toward a TCP pose (base frame). A non-finite target is refused and the arm holds."""
        base_T_tcp = np.asarray(base_T_tcp, dtype=float)
        twist = self._zeros[:6].copy() if twist is None else np.asarray(twist, dtype=float)
        if (base_T_tcp.shape != (4, 4) or twist.shape != (6,) or not math.isfinite(stamp_s)
                or not is_valid_target(base_T_tcp, twist)):
            self._target = None
            raise InvalidTargetError(
                "servo target refused: base_T_tcp must be a finite rigid 4x4 transform and the "
                "twist a finite 6-vector; the arm holds until a valid target arrives")
        self._target = CartesianTarget(base_T_tcp.copy(), twist.copy(), float(stamp_s))

    def hold(self) -> None:
        """Drop the target: decelerate and hold position."""
        self._target = None

    @property
    def target(self) -> CartesianTarget | None:
        return self._target

    # --- the tick -----------------------------------------------------------------------------

    def tick(self, now_s: float) -> JointCommand:
        """One servo cycle at time now_s (s); returns the joint command for the next dt."""
        tgt = self._target
        if tgt is None:
            return self._decelerate(ServoStatus.NO_TARGET)
        age = now_s - tgt.stamp_s
        if age > self.cfg.stale_timeout_s:
            return self._decelerate(ServoStatus.STALE_TARGET)

        base_T_goal, goal_velocity, clamped = extrapolated_goal(
            tgt.base_T_tcp, tgt.twist, age, self.workspace.lo, self.workspace.hi)
        status = ServoStatus.WORKSPACE_CLAMP if clamped else ServoStatus.NO_WARNING
        ref = self.reference
        ref.step(base_T_goal, goal_velocity)
        twist = ref.twist

        q_ik = self.q_ik
        for _ in range(self.cfg.ik_iterations_per_tick):
            q_ik, _, lin = self.ik.step(q_ik, ref.T, self._posture_gain_per_step)
        self.q_ik = q_ik

        speed_scale, v_max = 1.0, self.v_max   # well conditioned: singularity_scale's answer
        if lin.cond > self.cfg.singularity_slowdown_cond:
            # Approaching or leaving is judged by where this step goes, not by the last tick:
            # after a halt the arm stands still and only the step can show the way out.
            cond_next = self.ik.linearize(q_ik).cond
            scale, sing_status = singularity_scale(cond_next, lin.cond, self.cfg)
            if sing_status is ServoStatus.HALT_FOR_SINGULARITY:
                return self._escape_singularity()
            if sing_status is not ServoStatus.NO_WARNING:
                status = sing_status
            speed_scale = max(scale, 1e-3)
            v_max = self.v_max * speed_scale

        # The posture pull is part of how q_ik moves, so it is part of the feed-forward.
        qd_ref, qdd_ref, at_bound, in_deadband = velocity_reference(
            self.q, self.qd, q_ik, self.ik.q_lo, self.ik.q_hi, lin.J_pinv, lin.N, twist, ref.a,
            self.ik.posture, self.cfg.posture_gain_per_s, v_max,
            self._a_ff_max, self.cfg.position_gain_per_s, self.cfg.deadband_rad, self.a_max,
            self._q_stop_lo, self._q_stop_hi)
        if at_bound:
            status = ServoStatus.JOINT_BOUND
        if in_deadband:
            return self._emit(ServoStatus.DEADBAND_HOLD, self.q, self._zeros, self._zeros)
        return self._plan(qd_ref, qdd_ref, speed_scale, status)

    # --- helpers ------------------------------------------------------------------------------

    def _plan(self, qd_ref: np.ndarray, qdd_ref: np.ndarray, speed_scale: float,
              status: ServoStatus) -> JointCommand:
        """Ruckig's next state toward the velocity reference, within speed_scale x v_max."""
        inp, out = self._inp, self._out
        if self._state_is_ruckigs:
            out.pass_to_input(inp)
        else:
            inp.current_position = self.q
            inp.current_velocity = self.qd
            inp.current_acceleration = self.qdd
        if speed_scale != self._speed_scale:
            inp.max_velocity = self.v_max * speed_scale
            self._speed_scale = speed_scale
        inp.target_velocity = qd_ref.tolist()   # pybind takes lists 5x faster than arrays
        inp.target_acceleration = qdd_ref.tolist()
        try:
            result = self._otg.update(inp, out)
        except RuckigError:
            result = Result.Error
        if result not in (Result.Working, Result.Finished):
            self._state_is_ruckigs = False   # a failed update leaves no output to hand back
            if status is ServoStatus.RUCKIG_RECOVERY:
                # Even the stop failed: freeze the commanded position rather than extrapolate.
                return self._emit(status, self.q, self._zeros, self._zeros)
            return self._decelerate(ServoStatus.RUCKIG_RECOVERY)
        new = np.array((out.new_position, out.new_velocity, out.new_acceleration))
        return self._emit(status, new[0], new[1], new[2], from_ruckig=True)

    def _escape_singularity(self) -> JointCommand:
        """Halted at a singularity the Cartesian step cannot leave: move in joint space toward
        the ready posture (well conditioned) at a tenth of the speed limits, so that an
        autonomous loop never deadlocks there; Cartesian servoing resumes once it is clear."""
        to_ready = self.robot.q_ready - self.q
        qd_ref = scale_uniformly(to_ready / self.dt_s, 0.1 * self.v_max)
        self.q_ik = np.clip(self.q, self.ik.q_lo, self.ik.q_hi)
        self.reference.reset(self.robot.base_T_tcp(self.q_ik))
        return self._plan(qd_ref, self._zeros, 1.0, ServoStatus.HALT_FOR_SINGULARITY)

    def _decelerate(self, status: ServoStatus) -> JointCommand:
        """Brake to zero velocity within the acceleration/jerk limits, then hold."""
        if abs(self.qd).max() < 1e-9 and abs(self.qdd).max() < 1e-9:
            # Stopped: hold exactly (Ruckig leaves ~1e-17 rad/s residuals that drift).
            cmd = self._emit(status, self.q, self._zeros, self._zeros)
        else:
            cmd = self._plan(self._zeros, self._zeros, 1.0, status)
        self.q_ik = np.clip(self.q, self.ik.q_lo, self.ik.q_hi)
        self.reference.reset(self.robot.base_T_tcp(self.q_ik))
        return cmd

    def _emit(self, status: ServoStatus, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
              from_ruckig: bool = False) -> JointCommand:
        """Final guard, then remember the command: it is never beyond the hard limits."""
        robot = self.robot
        # Ruckig's own output can be handed back to it as the next input without conversions.
        self._state_is_ruckigs = from_ruckig
        if not within_limits(q, qd, qdd, robot.q_min, robot.q_max, robot.v_max, self.a_max):
            self._state_is_ruckigs = from_ruckig = False
            self.limit_violations += 1
            q = np.clip(q, robot.q_min, robot.q_max)
            qd = np.clip(qd, -robot.v_max, robot.v_max)
            qdd = np.clip(qdd, -self.a_max, self.a_max)
        if not from_ruckig:   # Ruckig's arrays are fresh; the others may be the servo's own
            q, qd, qdd = q.copy(), qd.copy(), qdd.copy()
        for a in (q, qd, qdd):   # shared by the command and the servo's state
            a.flags.writeable = False
        self.q, self.qd, self.qdd = q, qd, qdd
        return JointCommand(q, qd, qdd, status)
