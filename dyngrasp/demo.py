"""In-process demo of the motion stack in the fish tank (until the Zenoh service lands)."""

from __future__ import annotations

import numpy as np

from dyngrasp.config import CellConfig
from dyngrasp.control.servo import Servo
from dyngrasp.eval.bench_motion import circle_target
from dyngrasp.eval.reporting import progress
from robots.model import RobotModel
from sim_fish.tank import FishTank


def run_demo(cfg: CellConfig, seed: int = 0, duration_s: float = 20.0) -> int:
    """Follow a moving target over the swimming fish and report the tracking error."""
    tank = FishTank(cfg, seed=seed)
    robot = RobotModel(cfg.robot)
    servo = Servo(robot, cfg.servo, cfg.ik)
    servo.reset(tank.arm.q)
    decimation = max(1, int(round(servo.dt_s / tank.dt_s)))
    tcp = tank.data.site("tcp")
    errors = []
    next_report = 0.0
    while tank.time_s < duration_s:
        t = tank.time_s
        T, twist = circle_target(t)
        servo.set_target(T, t, twist)
        cmd = servo.tick(t)
        tank.arm.command(cmd.q, cmd.qd)
        tank.step(decimation)
        if t > 4.0:
            errors.append(np.linalg.norm(tcp.xpos - circle_target(tank.time_s)[0][:3, 3]) * 1e3)
        if t >= next_report:
            err = f"{np.percentile(errors, 95):.2f} mm" if errors else "converging"
            progress(f"t={t:5.1f} s  servo={cmd.status.name:<12} tracking p95={err}")
            next_report += 2.0
    tank.close()
    print(f"demo done: {duration_s:.0f} s simulated, tracking error p95 "
          f"{np.percentile(errors, 95):.2f} mm, limit violations {servo.limit_violations}")
    return 0
