import numpy as np
import pytest
from ruckig import RuckigError

from dyngrasp.config import ServoConfig
from dyngrasp.control.safety import ServoStatus, WorkspaceBox, singularity_scale
from dyngrasp.control.servo import Servo
from dyngrasp.eval.bench_motion import adversarial_targets, circle_target, command_violates
from dyngrasp.exceptions import InvalidTargetError
from dyngrasp.geometry import make_T, top_down_R


def run_ticks(servo, t0, n):
    cmds = []
    for k in range(n):
        cmds.append(servo.tick(t0 + k * servo.dt_s))
    return cmds


def test_follows_a_moving_target_closely(robot):
    servo = Servo(robot)
    errors = []
    for k in range(4000):
        t = k * servo.dt_s
        T, twist = circle_target(t)
        servo.set_target(T, t, twist)
        cmd = servo.tick(t)
        if t > 3.0:
            T_next, _ = circle_target(t + servo.dt_s)
            errors.append(np.linalg.norm(robot.base_T_tcp(cmd.q)[:3, 3] - T_next[:3, 3]))
    assert np.percentile(errors, 95) < 2e-3
    assert servo.limit_violations == 0


def test_nan_target_is_refused_and_the_arm_holds(robot):
    servo = Servo(robot)
    servo.set_target(make_T(top_down_R(0.0), [0.45, 0.1, 0.0]), 0.0)
    run_ticks(servo, 0.0, 100)
    bad = make_T(top_down_R(0.0), [0.45, 0.1, 0.0])
    bad[1, 3] = np.nan
    with pytest.raises(InvalidTargetError, match="arm holds"):
        servo.set_target(bad, 0.2)
    cmds = run_ticks(servo, 0.2, 500)
    assert all(np.isfinite(c.q).all() for c in cmds)
    assert cmds[-1].status is ServoStatus.NO_TARGET
    assert np.abs(cmds[-1].qd).max() == 0.0
    assert np.abs(cmds[-1].q - cmds[-2].q).max() == 0.0


def test_stale_target_decelerates_then_holds(robot):
    servo = Servo(robot)
    T, twist = circle_target(0.0)
    for k in range(500):
        servo.set_target(*circle_target(k * servo.dt_s)[:1], k * servo.dt_s,
                         circle_target(k * servo.dt_s)[1])
        servo.tick(k * servo.dt_s)
    t_last = 499 * servo.dt_s
    moving = np.abs(servo.qd).max()
    assert moving > 0.05
    cmds = run_ticks(servo, t_last + servo.dt_s, 400)
    stale = [c for c in cmds if c.status is ServoStatus.STALE_TARGET]
    assert stale, "a target older than stale_timeout_s must be reported stale"
    speeds = [np.abs(c.qd).max() for c in stale]
    assert speeds[-1] == pytest.approx(0.0, abs=1e-9)
    assert max(np.diff(speeds)) <= 1e-9  # monotone braking
    for c in cmds:
        assert np.all(np.abs(c.qdd) <= servo.a_max * (1 + 1e-3))


def test_adversarial_targets_never_break_limits(robot):
    servo = Servo(robot)
    rng = np.random.default_rng(3)
    t = 0.0
    for T, twist in adversarial_targets(rng, 150):
        try:
            servo.set_target(T, t, twist)
        except InvalidTargetError:
            pass
        for _ in range(20):
            cmd = servo.tick(t)
            assert not command_violates(robot, servo, cmd)
            t += servo.dt_s
    assert servo.limit_violations == 0


def test_ruckig_error_recovers_with_a_stop(robot, monkeypatch):
    servo = Servo(robot)
    T, twist = circle_target(0.0)
    for k in range(300):
        servo.set_target(*circle_target(k * servo.dt_s)[:1], k * servo.dt_s,
                         circle_target(k * servo.dt_s)[1])
        servo.tick(k * servo.dt_s)
    real_update = servo._otg.update
    calls = {"n": 0}

    def failing_once(inp, out):
        calls["n"] += 1
        if calls["n"] == 1:
            raise RuckigError("injected")
        return real_update(inp, out)

    monkeypatch.setattr(servo, "_otg", type("O", (), {"update": staticmethod(failing_once)})())
    t = 300 * servo.dt_s
    servo.set_target(*circle_target(t)[:1], t, circle_target(t)[1])
    cmd = servo.tick(t)
    assert cmd.status is ServoStatus.RUCKIG_RECOVERY
    assert not command_violates(robot, servo, cmd)
    assert calls["n"] == 2  # the failed plan, then the stop trajectory
    servo.set_target(*circle_target(t + servo.dt_s)[:1], t + servo.dt_s,
                     circle_target(t + servo.dt_s)[1])
    assert servo.tick(t + servo.dt_s).status is ServoStatus.NO_WARNING


def test_workspace_clamp_reports_and_holds_inside(robot):
    servo = Servo(robot)
    box = WorkspaceBox(servo.cfg.workspace)
    T = make_T(top_down_R(0.0), [2.0, 0.0, 0.1])
    for k in range(3000):
        servo.set_target(T, k * servo.dt_s)
        cmd = servo.tick(k * servo.dt_s)
    assert cmd.status is ServoStatus.WORKSPACE_CLAMP
    p = robot.base_T_tcp(cmd.q)[:3, 3]
    assert box.contains(p + np.array([-1e-3, 0, 0]))
    assert p[0] == pytest.approx(servo.cfg.workspace.max_xyz[0], abs=2e-3)


def test_singularity_scaling_follows_moveit():
    cfg = ServoConfig()
    assert singularity_scale(10.0, 9.0, cfg) == (1.0, ServoStatus.NO_WARNING)
    s, status = singularity_scale(23.5, 20.0, cfg)
    assert s == pytest.approx(0.5) and status is ServoStatus.DECELERATE_FOR_APPROACHING_SINGULARITY
    assert singularity_scale(31.0, 29.0, cfg)[1] is ServoStatus.HALT_FOR_SINGULARITY
    # leaving the singularity relaxes both thresholds
    s, status = singularity_scale(31.0, 33.0, cfg)
    assert status is ServoStatus.NO_WARNING and s == 1.0
    assert singularity_scale(np.inf, 1.0, cfg)[1] is ServoStatus.HALT_FOR_SINGULARITY


def test_halts_when_driven_into_the_upright_singularity(robot):
    servo = Servo(robot)
    servo.reset(np.array([0.0, 0.05, 0.0, 0.05, 0.0, 0.05, 0.0]))
    up = make_T(np.eye(3), [0.0, 0.0, 1.2])
    statuses = set()
    for k in range(2000):
        servo.set_target(up, k * servo.dt_s)
        cmd = servo.tick(k * servo.dt_s)
        statuses.add(cmd.status)
        assert not command_violates(robot, servo, cmd)
    assert ServoStatus.HALT_FOR_SINGULARITY in statuses or \
        ServoStatus.DECELERATE_FOR_APPROACHING_SINGULARITY in statuses
