import numpy as np
import pytest

from dyngrasp.control.ik import DifferentialIK
from dyngrasp.exceptions import IKError
from dyngrasp.geometry import make_T, top_down_R


def test_converges_on_reachable_targets(robot, rng):
    ik = DifferentialIK(robot)
    ok = 0
    for _ in range(60):
        q_true = robot.random_configuration(rng, margin=0.15)
        res = ik.solve_with_restarts(robot.base_T_tcp(q_true), robot.q_ready, rng)
        ok += res.converged
        if res.converged:
            assert res.position_error_m <= 1e-4 and res.rotation_error_rad <= 1e-3
            assert robot.within_limits(res.q)
    assert ok >= 57


def test_whole_water_surface_is_reachable_top_down(robot, cfg):
    ik = DifferentialIK(robot)
    tank = cfg.sim.tank
    (cx, cy), (sx, sy) = tank.center_xy, tank.size_xy
    for x in np.linspace(cx - sx / 2 + 0.03, cx + sx / 2 - 0.03, 5):
        for y in np.linspace(cy - sy / 2 + 0.03, cy + sy / 2 - 0.03, 5):
            for yaw in (0.0, np.pi / 2, -np.pi / 2):
                res = ik.solve(make_T(top_down_R(yaw), [x, y, tank.water_z - 0.02]), robot.q_ready)
                assert res.converged, (x, y, yaw)


def test_stays_inside_limits_for_unreachable_targets(robot):
    ik = DifferentialIK(robot)
    res = ik.solve(make_T(np.eye(3), [3.0, 0.0, 0.0]), robot.q_ready, max_iterations=100)
    assert not res.converged
    assert robot.within_limits(res.q, margin=ik.cfg.joint_margin_rad - 1e-9)


def test_refuses_non_finite_targets(robot):
    T = make_T(np.eye(3), [np.nan, 0, 0])
    with pytest.raises(IKError):
        DifferentialIK(robot).solve(T, robot.q_ready)
