"""The cell's one loop: perception results and robot state in, a joint command out.

`Cell` holds Algorithm 1 (`control/algorithm1.py`) and the servo (`control/servo.py`), built
from a `CellConfig` whose `task` section says where targets may lie, where they are dropped and
which surface they are lifted above. `dyngrasp eval catch` steps it in lockstep with the
simulator and `dyngrasp control` once per robot state over Zenoh: the two differ only in their
clock and transport.

    cell = Cell(cfg)
    cell.reset(q_measured)
    cell.perceive(result, t, q)                       # per perception result
    command = cell.step(t, q, gripper_width_m)        # per robot state
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from dyngrasp.config import CellConfig, WorkspaceConfig
from dyngrasp.control.algorithm1 import ControllerOutput, DynamicGraspController, Event, State
from dyngrasp.control.predictors import make_predictor
from dyngrasp.control.safety import WorkspaceBox
from dyngrasp.control.servo import Servo
from dyngrasp.control.trackers import make_tracker
from dyngrasp.exceptions import InvalidTargetError
from dyngrasp.geometry import make_T, top_down_R
from dyngrasp.perception.base import PerceptionResult
from robots.model import RobotModel

# Servo statuses that mean the arm could not follow its goal during a grasp.
LIMITED = ("JOINT_BOUND", "WORKSPACE_CLAMP", "HALT_FOR_SINGULARITY")


@dataclass(frozen=True)
class CellCommand:
    """One tick's answer: the joint command (rad, rad/s, rad/s^2), the gripper opening it
    commands (m), the servo's status and what Algorithm 1 decided (`controller`)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    gripper_width_m: float
    servo_status: str
    controller: ControllerOutput

    @property
    def gripper_action(self) -> str | None:
        """"close" or "open" on the tick the controller changes the gripper, else None."""
        return self.controller.gripper_action


def make_controller(cfg: CellConfig, robot: RobotModel,
                    on_event: Callable[[Event], None] | None = None) -> DynamicGraspController:
    """Algorithm 1 configured for the cell: tracker, predictor, its task, the ready pose."""
    c, task = cfg.controller, cfg.task
    region = WorkspaceBox(WorkspaceConfig(min_xyz=task.target_region.min_xyz,
                                          max_xyz=task.target_region.max_xyz))
    return DynamicGraspController(
        c, cfg.robot.gripper,
        make_tracker(c.tracker, c.nearest_max_jump_m, c.association, c.nearest_rotation_weight_m),
        make_predictor(c.predictor, c.buffer_size, c.kalman, c.imm),
        region, robot.base_T_tcp(robot.q_ready), make_T(top_down_R(0.0), task.drop_xyz),
        task.surface_z, on_event=on_event)


class Cell:
    """Algorithm 1 and the servo of one cell; its events go to `on_event`."""

    def __init__(self, cfg: CellConfig, robot: RobotModel | None = None,
                 on_event: Callable[[Event], None] | None = None):
        self.cfg = cfg
        self.robot = robot or RobotModel(cfg.robot)
        self.servo = Servo(self.robot, cfg.servo, cfg.ik)
        self._on_event = on_event or (lambda e: None)
        self.controller = make_controller(cfg, self.robot, self._on_event)
        self.gripper_width_m = cfg.robot.gripper.max_width_m
        self.refused_targets = 0
        self.base_T_tcp_now: np.ndarray | None = None   # the measured TCP pose of the last step
        self._limited_reported = False

    def reset(self, q: np.ndarray, qd: np.ndarray | None = None,
              gripper_width_m: float | None = None) -> None:
        """Start (again) from the measured joint state."""
        self.servo.reset(q, qd)
        if gripper_width_m is not None:
            self.gripper_width_m = gripper_width_m

    def perceive(self, result: PerceptionResult, now_s: float, q: np.ndarray | None = None) -> None:
        """A perception result at now_s with the arm at q; without q, at the TCP pose the last
        `step` measured (no kinematics: a thread beside the servo loop must not share their
        scratch data with it)."""
        tcp = self.base_T_tcp_now if q is None else self.robot.base_T_tcp(q)
        self.controller.on_perception(result, now_s, tcp)

    def step(self, now_s: float, q: np.ndarray, gripper_width_m: float, periods: int = 1,
             hold: bool = False) -> CellCommand:
        """Algorithm 1's timed transitions, then `periods` servo ticks ending at now_s (more
        than one when robot states were skipped); `hold` keeps the arm where it is."""
        ctrl = self.controller
        self.base_T_tcp_now = self.robot.base_T_tcp(q)
        out = ctrl.step(now_s, self.base_T_tcp_now, gripper_width_m)
        goal = out.goal
        self.gripper_width_m = out.gripper_width_m
        if hold:
            self.servo.hold()
        else:
            try:
                self.servo.set_target(goal.base_T_tcp, now_s, goal.twist)
            except InvalidTargetError:   # a NaN goal is refused: the arm keeps its last target
                self.refused_targets += 1
        cmd = self._servo_ticks(now_s, periods)
        status = cmd.status.name
        if out.state is State.GRASPING:
            if status in LIMITED and not self._limited_reported:
                self._limited_reported = True
                self._on_event(Event("servo_limited", now_s, {"status": status.lower()}))
        else:
            self._limited_reported = False
        return CellCommand(cmd.q, cmd.qd, cmd.qdd, self.gripper_width_m, status, out)

    def servo_step(self, now_s: float, periods: int = 1, hold: bool = False):
        """The servo alone, toward the goal it last had (`hold`: where it is), for a tick
        that must not wait on Algorithm 1; the servo's command (`control/servo.py`). The goal's
        twist carries it on; without a full step for the servo's stale timeout it brakes."""
        if hold:
            self.servo.hold()
        return self._servo_ticks(now_s, periods)

    def _servo_ticks(self, now_s: float, periods: int):
        for k in range(periods - 1, -1, -1):
            cmd = self.servo.tick(now_s - k * self.servo.dt_s)
        return cmd

    def abort(self, now_s: float, reason: str) -> None:
        self.controller.abort(now_s, reason)
