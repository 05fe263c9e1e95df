"""Scripted grasps that use ground truth: test fixtures for the catch detector, not product code."""

from __future__ import annotations

import numpy as np

from dyngrasp.control.servo import Servo
from dyngrasp.control.predictors import unwrap_half_turn
from dyngrasp.geometry import make_T, top_down_R, tool_yaw
from robots.model import RobotModel
from sim_fish.tank import FishTank


class ScriptedArm:
    """Drives the simulated arm through the real servo toward poses given in the world frame."""

    def __init__(self, tank: FishTank, robot: RobotModel):
        self.tank, self.robot = tank, robot
        self.servo = Servo(robot, tank.cfg.servo, tank.cfg.ik)
        self.servo.reset(tank.arm.q)
        self.decimation = max(1, int(round(self.servo.dt_s / tank.dt_s)))

    def move(self, world_T_tcp: np.ndarray, duration_s: float) -> None:
        end = self.tank.time_s + duration_s
        while self.tank.time_s < end:
            t = self.tank.time_s
            self.servo.set_target(world_T_tcp, t)
            cmd = self.servo.tick(t)
            self.tank.arm.command(cmd.q, cmd.qd)
            self.tank.step(self.decimation)

    def wait(self, duration_s: float) -> None:
        self.move(self.robot.base_T_tcp(self.servo.q), duration_s)


def fish_grasp_pose(tank: FishTank, fish_id: int, lateral_offset_m: float = 0.0,
                    height_offset_m: float = 0.0) -> np.ndarray:
    """Top-down TCP pose that closes across the fish's width at its centre (ground truth)."""
    fish = tank.truth.fish()[fish_id]
    T = fish.world_T_fish
    # The gripper is symmetric: of yaw and yaw + pi, take the one nearer the wrist at ready.
    yaw = unwrap_half_turn(tool_yaw(T[:3, :3]), 0.0)
    side = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    p = T[:3, 3] + side * lateral_offset_m + np.array([0.0, 0.0, -0.012 + height_offset_m])
    return make_T(top_down_R(yaw), p)


def scripted_catch(tank: FishTank, robot: RobotModel, fish_id: int, lateral_offset_m: float = 0.0,
                   drop_after_s: float | None = None, hold_s: float = 1.6) -> ScriptedArm:
    """Stop a fish, approach from above, close, lift 15 cm and hold; with drop_after_s, open
    the gripper once the fish has been 5 cm above the water for that long."""
    # Still fish: the scripted grasp has no prediction, and no other fish may bump the target.
    for i in range(tank.school.n):
        tank.school.stop(i)
    arm = ScriptedArm(tank, robot)
    arm.wait(0.3)
    for duration in (2.0, 0.6):  # the second pass corrects for drift of the floating fish
        above = fish_grasp_pose(tank, fish_id, lateral_offset_m)
        above[2, 3] += 0.08
        arm.move(above, duration)
    arm.move(fish_grasp_pose(tank, fish_id, lateral_offset_m), 1.0)
    tank.gripper.close()
    arm.wait(0.5)
    lift = robot.base_T_tcp(arm.servo.q)
    lift[2, 3] = tank.cfg.sim.tank.water_z + 0.15
    water_z = tank.cfg.sim.tank.water_z
    above_since = None
    end = tank.time_s + 1.2 + hold_s
    while tank.time_s < end:
        arm.move(lift, 0.02)
        fish = tank.truth.fish()[fish_id]
        bottom = fish.world_T_fish[2, 3] - fish.half_size[2]
        if above_since is None and bottom >= water_z + 0.05:
            above_since = tank.time_s
        if drop_after_s is not None and above_since is not None \
                and tank.time_s - above_since >= drop_after_s:
            tank.gripper.open()
    return arm
