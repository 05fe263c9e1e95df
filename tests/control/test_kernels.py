import math

import numpy as np
import pinocchio as pin

from dyngrasp.control.kernels import (damped_pinv, extrapolated_goal, is_valid_target, pose_error,
                                      so3_exp, so3_log)


def test_damped_pinv_matches_the_textbook_formula(rng):
    for scale in (1.0, 1e-2, 1e-4):   # far from, near and at a singularity
        J = rng.normal(size=(6, 7)) * scale
        JJt = J @ J.T
        eig = np.linalg.eigvalsh(JJt)
        manip = math.sqrt(max(eig.prod(), 0.0))
        lam2 = 1e-4 if manip >= 0.01 else 1e-4 + 0.02 * (1 - manip / 0.01) ** 2
        J_pinv_ref = J.T @ np.linalg.inv(JJt + lam2 * np.eye(6))
        J_pinv, N, cond = damped_pinv(J, 1e-4, 0.02, 0.01)
        np.testing.assert_allclose(J_pinv, J_pinv_ref, rtol=1e-8, atol=1e-12 / scale)
        np.testing.assert_allclose(N, np.eye(7) - J_pinv_ref @ J, atol=1e-9)
        assert math.isclose(cond, math.sqrt(eig[-1] / eig[0]), rel_tol=1e-8)


def test_a_rank_deficient_jacobian_has_infinite_condition():
    J = np.zeros((6, 7))
    J[:5, :5] = np.eye(5)
    J_pinv, _, cond = damped_pinv(J, 1e-4, 0.02, 0.01)
    assert math.isinf(cond) and np.isfinite(J_pinv).all()


def _random_rotation_vectors(rng):
    axes = rng.normal(size=(200, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, np.pi, 150), [0.0, 1e-9, 1e-7, 1e-5, 1e-3],
                             np.pi - np.array([0.0, 1e-9, 1e-7, 1e-5, 1e-4, 1e-3, 2e-3]),
                             rng.uniform(np.pi - 1e-2, np.pi, 38)])
    return axes * angles[:, None]


def test_so3_exp_and_log_match_pinocchio(rng):
    for w in _random_rotation_vectors(rng):
        R = so3_exp(w)
        np.testing.assert_allclose(R, pin.exp3(w), atol=1e-12)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        w_back = so3_log(R)
        # At pi the axis sign is arbitrary: compare the rotations, and the vectors elsewhere.
        np.testing.assert_allclose(so3_exp(w_back), R, atol=1e-9)
        if np.linalg.norm(w) < np.pi - 1e-6:
            np.testing.assert_allclose(w_back, pin.log3(R), atol=1e-9)


def test_pose_error_is_zero_on_target_and_points_at_it(rng):
    T = np.eye(4)
    T[:3, :3] = so3_exp(np.array([0.1, -0.2, 0.3]))
    T[:3, 3] = [0.4, 0.0, 0.1]
    np.testing.assert_allclose(pose_error(T, T), np.zeros(6), atol=1e-12)
    target = T.copy()
    target[:3, 3] += [0.01, 0.0, -0.02]
    target[:3, :3] = so3_exp(np.array([0.0, 0.0, 0.05])) @ T[:3, :3]
    np.testing.assert_allclose(pose_error(T, target), [0.01, 0.0, -0.02, 0.0, 0.0, 0.05],
                               atol=1e-12)


def test_extrapolated_goal_moves_with_the_twist_and_clamps_into_the_box():
    T = np.eye(4)
    T[:3, 3] = [0.4, 0.0, 0.1]
    twist = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.5])
    lo, hi = np.array([0.0, -0.3, 0.0]), np.array([0.5, 0.3, 0.3])
    goal, v, clamped = extrapolated_goal(T, twist, 0.2, lo, hi)
    np.testing.assert_allclose(goal[:3, 3], [0.42, 0.0, 0.1])
    np.testing.assert_allclose(goal[:3, :3], pin.exp3(np.array([0.0, 0.0, 0.1])), atol=1e-12)
    np.testing.assert_allclose(v, [0.1, 0.0, 0.0])
    assert not clamped and T[0, 3] == 0.4   # the target itself is left alone
    goal, v, clamped = extrapolated_goal(T, twist, 2.0, lo, hi)
    assert clamped and goal[0, 3] == 0.5 and not v.any()


def test_a_valid_target_is_finite_and_rigid():
    T = np.eye(4)
    T[:3, :3] = so3_exp(np.array([0.3, -0.1, 2.0]))
    twist = np.zeros(6)
    assert is_valid_target(T, twist)
    mirrored = T.copy()
    mirrored[:3, 0] *= -1.0          # orthonormal, determinant -1
    scaled = T.copy()
    scaled[:3, :3] *= 1.001
    nan = T.copy()
    nan[2, 3] = np.nan
    for bad in (mirrored, scaled, nan):
        assert not is_valid_target(bad, twist)
    assert not is_valid_target(T, np.array([0.0, 0.0, np.inf, 0.0, 0.0, 0.0]))
