"""The cell's one loop (`dyngrasp/cell.py`): controller and servo per robot state."""

import numpy as np

from dyngrasp.cell import Cell
from dyngrasp.config import CellConfig
from dyngrasp.control.algorithm1 import MotionGoal, State


def test_a_step_answers_with_a_safe_command_and_a_nan_goal_is_refused():
    cfg = CellConfig()
    events = []
    cell = Cell(cfg, on_event=events.append)
    q = np.array(cfg.robot.q_ready)
    cell.reset(q)
    cmd = cell.step(0.0, q, cfg.robot.gripper.max_width_m)
    assert cmd.controller.state is State.READY and np.isfinite(cmd.q).all()
    assert cmd.gripper_width_m == cfg.robot.gripper.max_width_m
    # A NaN goal (a broken estimate) is refused: the arm holds its last target, counted.
    bad = np.full((4, 4), np.nan)
    cell.controller.goal = MotionGoal(bad, np.zeros(6))
    for k in range(1, 5):
        cmd = cell.step(k * cell.servo.dt_s, cmd.q, cfg.robot.gripper.max_width_m)
        assert np.isfinite(cmd.q).all() and np.allclose(cmd.q, q, atol=1e-3)
    assert cell.refused_targets == 4


def _two_cells_with_a_goal_5cm_away():
    """Two cells at the ready pose, each with the same goal 5 cm along x, and that pose."""
    cfg = CellConfig()
    cells = Cell(cfg), Cell(cfg)
    q = np.array(cfg.robot.q_ready)
    for cell in cells:
        cell.reset(q)
        cell.controller.goal = MotionGoal(cell.robot.base_T_tcp(q), np.zeros(6))
        cell.controller.goal.base_T_tcp[0, 3] += 0.05
    return (*cells, q)


def test_skipped_robot_states_tick_the_servo_through_the_time_that_passed():
    a, b, q = _two_cells_with_a_goal_5cm_away()
    dt = a.servo.dt_s
    for k in range(1, 7):
        ca = a.step(k * dt, q, 0.085)
    cb = b.step(6 * dt, q, 0.085, periods=6)
    assert not np.allclose(ca.q, q, atol=1e-6)   # it moved toward the goal
    assert np.allclose(ca.q, cb.q, atol=1e-9)


def test_a_servo_only_tick_goes_on_toward_the_last_goal_and_hold_stops_it():
    a, b, q = _two_cells_with_a_goal_5cm_away()
    dt = a.servo.dt_s
    for k in range(1, 7):
        ca = a.step(k * dt, q, 0.085)
    b.step(dt, q, 0.085)
    for k in range(2, 7):   # Algorithm 1 busy: the servo alone, toward the same goal
        cb = b.servo_step(k * dt)
    assert not np.allclose(cb.q, q, atol=1e-6) and np.allclose(ca.q, cb.q, atol=1e-9)
    held = [b.servo_step(k * dt, hold=True) for k in range(7, 400)]
    assert np.abs(held[-1].qd).max() < 1e-6      # decelerated to rest
