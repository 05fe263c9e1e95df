"""`dyngrasp bench motion`: servo tick time, IK success, TCP tracking error, limit violations and
the simulation's real-time factor."""

from __future__ import annotations

import gc
import math
import time

import numpy as np

from dyngrasp.config import CellConfig
from dyngrasp.control.ik import DifferentialIK
from dyngrasp.control.servo import JointCommand, Servo
from dyngrasp.output import progress
from dyngrasp.exceptions import InvalidTargetError
from dyngrasp.geometry import make_T, top_down_R
from robots.model import RobotModel

CIRCLE_CENTER = np.array([0.43, 0.0, -0.10])  # 5 cm above the water, tank centre
CIRCLE_RADIUS_M = 0.15
CIRCLE_SPEED_MPS = 0.2


def circle_target(t_s: float) -> tuple[np.ndarray, np.ndarray]:
    """TCP pose and twist of a target moving at 0.2 m/s on a circle over the tank."""
    w = CIRCLE_SPEED_MPS / CIRCLE_RADIUS_M
    c, s = np.cos(w * t_s), np.sin(w * t_s)
    p = CIRCLE_CENTER + CIRCLE_RADIUS_M * np.array([c, s, 0.0])
    twist = np.array([-s * CIRCLE_SPEED_MPS, c * CIRCLE_SPEED_MPS, 0.0, 0.0, 0.0, 0.0])
    return make_T(top_down_R(0.3), p), twist


def command_violates(robot: RobotModel, servo: Servo, cmd: JointCommand) -> bool:
    """Independent check of one command against the hard joint limits."""
    return bool((cmd.q < robot.q_min - 1e-12).any() or (cmd.q > robot.q_max + 1e-12).any()
                or (abs(cmd.qd) > robot.v_max * (1 + 1e-6)).any()
                or (abs(cmd.qdd) > servo.a_max * (1 + 1e-3)).any())


def bench_servo_tick(cfg: CellConfig, ticks: int) -> dict[str, float]:
    robot = RobotModel(cfg.robot)
    servo = Servo(robot, cfg.servo, cfg.ik)
    times = np.empty(ticks)
    gc.collect()
    gc.disable()  # a real-time servo process runs with the collector frozen
    try:
        for k in range(ticks):
            t = k * servo.dt_s
            T, twist = circle_target(t)
            servo.set_target(T, t, twist)
            a = time.perf_counter()
            servo.tick(t)
            times[k] = time.perf_counter() - a
    finally:
        gc.enable()
    us = times * 1e6
    return {"servo_tick_us_median": float(np.median(us)), "servo_tick_us_p99": float(np.percentile(us, 99))}


def bench_ik(cfg: CellConfig, n: int, seed: int) -> dict[str, float]:
    robot = RobotModel(cfg.robot)
    ik = DifferentialIK(robot, cfg.ik)
    rng = np.random.default_rng(seed)
    ok, errors = 0, []
    for _ in range(n):
        q_true = robot.random_configuration(rng, margin=cfg.ik.joint_margin_rad + 0.05)
        res = ik.solve_with_restarts(robot.base_T_tcp(q_true), robot.q_ready, rng)
        ok += res.converged
        errors.append(res.position_error_m * 1e3)
    return {"ik_success_rate": ok / n, "ik_error_mm_p99": float(np.percentile(errors, 99))}


def bench_tracking(cfg: CellConfig, duration_s: float, seed: int) -> dict[str, float]:
    from sim_fish.tank import FishTank  # the physics part is optional for pure-kinematic users

    tank = FishTank(cfg, seed=seed)
    robot = RobotModel(cfg.robot)
    servo = Servo(robot, cfg.servo, cfg.ik)
    servo.reset(tank.arm.q)
    decimation = max(1, int(round(servo.dt_s / tank.dt_s)))
    errors, violations = [], 0
    tcp = tank.data.site("tcp")
    while tank.time_s < duration_s:
        t = tank.time_s
        T, twist = circle_target(t)
        servo.set_target(T, t, twist)
        cmd = servo.tick(t)
        violations += command_violates(robot, servo, cmd)
        tank.arm.command(cmd.q, cmd.qd)
        tank.step(decimation)
        q = tank.arm.q
        violations += bool((q < robot.q_min).any() or (q > robot.q_max).any())
        if t > 4.0:  # after convergence from the ready pose
            errors.append(np.linalg.norm(tcp.xpos - circle_target(tank.time_s)[0][:3, 3]) * 1e3)
    tank.close()
    return {"tracking_error_mm_p95": float(np.percentile(errors, 95)),
            "tracking_limit_violations": violations + servo.limit_violations}


def adversarial_targets(rng: np.random.Generator, n: int):
    """Targets that a careless client sends: outside the workspace, through the upright
    singularity, far jumps, NaN and garbage."""
    for k in range(n):
        kind = k % 5
        if kind == 0:
            yield make_T(top_down_R(rng.uniform(-np.pi, np.pi)), rng.uniform(-2, 2, 3)), None
        elif kind == 1:
            yield make_T(np.eye(3), [0.0, 0.0, rng.uniform(0.9, 1.2)]), rng.uniform(-1, 1, 6)
        elif kind == 2:
            T = make_T(top_down_R(0.0), [0.4, 0.0, 0.0])
            T[0, 3] = np.nan
            yield T, None
        elif kind == 3:
            yield make_T(top_down_R(rng.uniform(-3, 3)), rng.uniform([0.1, -0.5, -0.3],
                                                                     [0.8, 0.7, 0.6])), \
                rng.uniform(-3, 3, 6)
        else:
            yield np.full((4, 4), np.inf), np.array([np.nan] * 6)


def bench_adversarial(cfg: CellConfig, seed: int, targets: int = 400,
                      ticks_per_target: int = 25) -> dict[str, float]:
    robot = RobotModel(cfg.robot)
    servo = Servo(robot, cfg.servo, cfg.ik)
    rng = np.random.default_rng(seed)
    violations, refused, t = 0, 0, 0.0
    for T, twist in adversarial_targets(rng, targets):
        try:
            servo.set_target(T, t, twist)
        except InvalidTargetError:
            refused += 1
        for _ in range(ticks_per_target):
            violations += command_violates(robot, servo, servo.tick(t))
            t += servo.dt_s
    return {"adversarial_limit_violations": violations + servo.limit_violations,
            "adversarial_refused_targets": refused}


def bench_realtime_factor(cfg: CellConfig, duration_s: float, seed: int) -> dict[str, float | str]:
    from sim_fish.tank import FishTank

    tank = FishTank(cfg, seed=seed)
    frame_period = 1.0 / cfg.robot.camera.rate_hz
    next_frame = 0.0
    start = time.perf_counter()
    while tank.time_s < duration_s:
        if tank.time_s >= next_frame:
            tank.capture()
            next_frame += frame_period
        # The arm's 1 kHz loop runs inside mj_step: step straight to the next frame.
        tank.step(max(1, math.ceil((min(next_frame, duration_s) - tank.time_s) / tank.dt_s - 1e-6)))
    wall = time.perf_counter() - start
    mode = tank.camera.mode
    tank.close()
    return {"realtime_factor": duration_s / wall, "camera_renderer": mode}


def run(cfg: CellConfig, ticks: int = 10_000, ik_targets: int = 500, track_s: float = 12.0,
        rtf_s: float = 10.0, seed: int = 0) -> dict:
    """All motion figures in one dict (the JSON keys of the issue plus details)."""
    progress(f"servo tick: {ticks} ticks ...")
    out: dict = dict(bench_servo_tick(cfg, ticks))
    progress(f"IK: {ik_targets} random reachable targets ...")
    out.update(bench_ik(cfg, ik_targets, seed))
    progress(f"tracking: {track_s:.0f} s on a 0.2 m/s circle in MuJoCo ...")
    out.update(bench_tracking(cfg, track_s, seed))
    progress("adversarial targets ...")
    out.update(bench_adversarial(cfg, seed))
    out["limit_violations"] = out["tracking_limit_violations"] + out["adversarial_limit_violations"]
    progress(f"real-time factor: {rtf_s:.0f} s of the tank with {cfg.sim.fish.count} fish ...")
    out.update(bench_realtime_factor(cfg, rtf_s, seed))
    out["seed"] = seed
    return out
