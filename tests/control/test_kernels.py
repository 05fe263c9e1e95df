import math

import numpy as np

from dyngrasp.control.kernels import damped_pinv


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
