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


def test_symmetric_eig_matches_lapack(rng):
    from dyngrasp.control.kernels import symmetric_eig

    for scale in (1.0, 1e-3, 1e-6):
        J = rng.normal(size=(6, 7)) * scale
        J[5] = J[4] + 1e-9 * scale   # a near-singular pair
        A = J @ J.T
        eig, V = symmetric_eig(A)
        ref = np.linalg.eigvalsh(A)
        np.testing.assert_allclose(eig, ref, rtol=1e-9, atol=1e-14 * ref[-1])
        np.testing.assert_allclose(V @ np.diag(eig) @ V.T, A, atol=1e-13 * ref[-1])
        np.testing.assert_allclose(V.T @ V, np.eye(6), atol=1e-12)


def test_so3_exp_and_log_match_pinocchio(rng):
    import pinocchio as pin

    from dyngrasp.control.kernels import so3_exp, so3_log

    axes = rng.normal(size=(40, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = [0.0, 1e-9, 1e-5, 0.3, 2.0, np.pi - 1e-2, np.pi - 1e-4, np.pi - 1e-7]
    for axis in axes:
        for angle in angles:
            w = axis * angle
            R = so3_exp(w)
            np.testing.assert_allclose(R, pin.exp3(w), atol=1e-12)
            np.testing.assert_allclose(so3_log(R), pin.log3(R), atol=1e-6 if angle > 3 else 1e-10)
            np.testing.assert_allclose(so3_exp(so3_log(R)), R, atol=1e-9)


def test_rotate_toward_caps_the_angle():
    import pinocchio as pin

    from dyngrasp.control.kernels import rotate_toward

    T, goal = np.eye(4), np.eye(4)
    goal[:3, :3] = pin.exp3(np.array([0.0, 0.0, 1.0]))
    w = rotate_toward(T, goal, 0.1, 0.01)
    np.testing.assert_allclose(w, [0.0, 0.0, 10.0])
    np.testing.assert_allclose(pin.log3(T[:3, :3]), [0.0, 0.0, 0.1], atol=1e-12)
    for _ in range(20):
        rotate_toward(T, goal, 0.1, 0.01)
    np.testing.assert_allclose(T, goal, atol=1e-12)
