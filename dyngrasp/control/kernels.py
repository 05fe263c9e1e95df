"""Compiled arithmetic of the servo tick (goal extrapolation, Cartesian reference, IK step,
joint velocity reference).

numba because each piece is a few dozen operations on 6- and 7-vectors: as numpy calls they
cost a microsecond each in dispatch, which put the tick's p99 several times over its 100 us
budget. Kinematics (Pinocchio) and the trajectory (Ruckig) stay in their libraries. The SO(3)
exponential and logarithm are here too (tested against pin.exp3/log3): Pinocchio's own calls
are fast, but the slicing and products around each call from Python cost more than the
arithmetic. These functions take and return plain arrays in the base frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def rotation_product(A, B, transpose_b=False):
    """A[:3, :3] @ B[:3, :3] (or @ B[:3, :3].T) of two rotations or poses, as loops: BLAS is
    slower than the 27 products on 3x3 blocks of 4x4 arrays."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += A[i, k] * (B[j, k] if transpose_b else B[k, j])
            C[i, j] = acc
    return C


@njit(cache=True)
def so3_exp(w):
    """Rotation matrix of the rotation vector w (rad): Rodrigues' formula."""
    theta = math.sqrt(w @ w)
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if theta < 1e-8:
        return np.eye(3) + K + 0.5 * (K @ K)
    return (np.eye(3) + (math.sin(theta) / theta) * K
            + ((1.0 - math.cos(theta)) / (theta * theta)) * (K @ K))


@njit(cache=True)
def so3_log(R):
    """Rotation vector (rad, angle in [0, pi]) of the rotation matrix R."""
    cos_theta = min(max(0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0), -1.0), 1.0)
    theta = math.acos(cos_theta)
    vee = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if theta < 1e-6:
        return vee  # sin(theta) ~ theta
    if theta < math.pi - 1e-3:
        return vee * (theta / math.sin(theta))
    # Near pi the antisymmetric part vanishes: the axis comes from the symmetric part,
    # n n^T = (sym(R) - cos(theta) I) / (1 - cos(theta)), its sign from the antisymmetric part.
    nnT = (0.5 * (R + R.T) - cos_theta * np.eye(3)) / (1.0 - cos_theta)
    k = np.argmax(np.diag(nnT))
    n = nnT[:, k] / math.sqrt(max(nnT[k, k], 1e-300))
    if n @ vee < 0.0:
        n = -n
    return n * theta


@njit(cache=True)
def is_valid_target(T, twist):
    """True for a finite 4x4 T whose rotation is orthonormal with determinant +1 (tolerance
    1e-6) and a finite twist."""
    for i in range(4):
        for j in range(4):
            if not math.isfinite(T[i, j]):
                return False
    for i in range(twist.size):
        if not math.isfinite(twist[i]):
            return False
    RtR = rotation_product(T, T, True)
    for i in range(3):
        for j in range(3):
            if abs(RtR[i, j] - (1.0 if i == j else 0.0)) >= 1e-6:
                return False
    return (T[0, 0] * (T[1, 1] * T[2, 2] - T[1, 2] * T[2, 1])
            - T[0, 1] * (T[1, 0] * T[2, 2] - T[1, 2] * T[2, 0])
            + T[0, 2] * (T[1, 0] * T[2, 1] - T[1, 1] * T[2, 0])) > 0.0


@njit(cache=True)
def pose_error(base_T_tcp, base_T_target):
    """6-vector (linear m; angular rad) that moves the TCP onto the target, in the base frame."""
    err = np.empty(6)
    err[:3] = base_T_target[:3, 3] - base_T_tcp[:3, 3]
    err[3:] = so3_log(rotation_product(base_T_target, base_T_tcp, True))
    return err


@njit(cache=True)
def extrapolated_goal(base_T_target, twist, age, box_lo, box_hi):
    """The target moved on by its twist (base frame) for age s and clamped into the workspace
    box: (base_T_goal, goal linear velocity (zero when clamped), clamped)."""
    goal = base_T_target.copy()
    if age > 0.0:
        goal[:3, 3] += twist[:3] * age
        goal[:3, :3] = rotation_product(so3_exp(twist[3:] * age), goal)
    clamped = False
    for i in range(3):
        p = min(max(goal[i, 3], box_lo[i]), box_hi[i])
        if p != goal[i, 3]:
            clamped = True
            goal[i, 3] = p
    velocity = np.zeros(3) if clamped else twist[:3].copy()
    return goal, velocity, clamped


@njit(cache=True)
def damped_pinv(J, damping_min, damping_max, manipulability_threshold):
    """(J_pinv 7x6, nullspace projector I - J_pinv J, condition number) of a 6x7 Jacobian.

    Damping lambda^2 grows as the manipulability sqrt(det(J J^T)) falls below its threshold
    (Nakamura-Hanafusa); one eigendecomposition of J J^T gives it, the conditioning and the
    damped inverse.
    """
    JJt = J @ J.T
    eig, Q = np.linalg.eigh(JJt)
    lam_min = eig[0]
    if lam_min > 0.0:
        manip = math.sqrt(np.prod(eig))
        cond = math.sqrt(eig[-1] / lam_min)
    else:
        manip, cond = 0.0, math.inf
    lam2 = damping_min
    if manip < manipulability_threshold:
        lam2 = damping_min + damping_max * (1.0 - manip / manipulability_threshold) ** 2
    inv = (Q / (eig + lam2)) @ Q.T
    J_pinv = J.T @ inv
    N = np.eye(J.shape[1]) - J_pinv @ J
    return J_pinv, N, cond


@njit(cache=True)
def dls_step(q, J_pinv, N, err, posture, posture_gain, max_step, q_lo, q_hi):
    """q after one damped step toward the 6-vector pose error (base frame) plus a nullspace
    posture pull, its largest joint change capped at max_step (rad), clamped to [q_lo, q_hi]."""
    dq = J_pinv @ err + N @ (posture_gain * (posture - q))
    peak = np.abs(dq).max()
    if peak > max_step:
        dq *= max_step / peak
    return np.minimum(np.maximum(q + dq, q_lo), q_hi)


@njit(cache=True)
def ik_step(q, base_T_tcp, J, base_T_target, posture, posture_gain, max_step, q_lo, q_hi,
            damping_min, damping_max, manipulability_threshold):
    """One DLS step from q, whose TCP pose and Jacobian are given:
    (q_next, pose error before the step, J_pinv, nullspace projector, condition number)."""
    J_pinv, N, cond = damped_pinv(J, damping_min, damping_max, manipulability_threshold)
    err = pose_error(base_T_tcp, base_T_target)
    q_next = dls_step(q, J_pinv, N, err, posture, posture_gain, max_step, q_lo, q_hi)
    return q_next, err, J_pinv, N, cond


@njit(cache=True)
def chase(T, v, goal_T, goal_v, dt, v_max, a_max, gain):
    """One tick of an acceleration-limited chase of a moving point: moves the translation of
    the 4x4 pose T and the velocity v (m, m/s) in place toward goal_T's translation moving at
    goal_v; returns the acceleration used (m/s^2)."""
    dp = goal_T[:3, 3] - T[:3, 3]
    dist = math.sqrt(dp @ dp)
    approach = min(gain * dist, math.sqrt(2.0 * a_max * dist) * 0.9)
    v_des = goal_v.copy()
    if dist > 1e-12:
        v_des += dp * (approach / dist)
    speed = math.sqrt(v_des @ v_des)
    if speed > v_max:
        v_des *= v_max / speed
    dv = v_des - v
    dv_norm = math.sqrt(dv @ dv)
    if dv_norm > a_max * dt:
        dv *= a_max * dt / dv_norm
    v += dv
    T[:3, 3] += v * dt
    return dv / dt


@njit(cache=True)
def reference_step(T, v, goal_T, goal_v, dt, v_max, a_max, w_max, gain):
    """One tick of the Cartesian reference, in place on the pose T and linear velocity v:
    the translation chases goal_T's (see chase), the rotation takes a geodesic step toward
    goal_T's of at most w_max dt. Returns (linear acceleration used, the reference's twist
    (v, w))."""
    a = chase(T, v, goal_T, goal_v, dt, v_max, a_max, gain)
    dr = so3_log(rotation_product(goal_T, T, True))
    ang = math.sqrt(dr @ dr)
    step = w_max * dt
    if ang > step:
        dr *= step / ang
    T[:3, :3] = rotation_product(so3_exp(dr), T)
    twist = np.empty(6)
    twist[:3] = v
    twist[3:] = dr / dt
    return a, twist


@njit(cache=True)
def scale_uniformly(v, v_max):
    """v scaled by one factor so every |v_i| <= v_max_i (keeps the direction of motion)."""
    ratio = (np.abs(v) / v_max).max()
    return v / ratio if ratio > 1.0 else v


@njit(cache=True)
def velocity_reference(q, qd, q_ik, q_lo, q_hi, J_pinv, N, twist, ref_a, posture, posture_gain,
                       v_max, a_ff_max, position_gain, deadband, a_max, q_stop_lo, q_stop_hi):
    """Joint velocity and acceleration references that steer the commanded state q toward the
    IK solution q_ik: feed-forward J^+ twist plus the nullspace posture pull, then a P term.

    Returns (qd_ref, qdd_ref, at_joint_bound, in_deadband). A feed-forward pushing past the IK
    bounds is dropped; both velocities are scaled uniformly (direction kept) within 0.95 v_max;
    the velocity is capped so that each joint can still brake before its stop (the velocity
    interface knows no position limits; 0.5 a_max leaves room for the jerk-limited ramp).
    """
    qd_ff = J_pinv @ twist + N @ (posture_gain * (posture - q_ik))
    at_bound = False
    for i in range(q.size):
        lo = q_ik[i] <= q_lo[i] + 1e-9
        hi = q_ik[i] >= q_hi[i] - 1e-9
        if lo or hi:
            at_bound = True
            if (lo and qd_ff[i] < 0.0) or (hi and qd_ff[i] > 0.0):
                qd_ff[i] = 0.0
    qd_ff = scale_uniformly(qd_ff, 0.95 * v_max)
    a6 = np.zeros(6)
    a6[:3] = ref_a  # the reference's linear acceleration only
    qdd_ff = np.minimum(np.maximum(J_pinv @ a6, -a_ff_max), a_ff_max)
    error = q_ik - q
    if (np.abs(error).max() < deadband and np.abs(qd_ff).max() < deadband
            and np.abs(qd).max() < deadband):
        return qd_ff, qdd_ff, at_bound, True
    qd_ref = scale_uniformly(qd_ff + position_gain * error, 0.95 * v_max)
    brake_lo = np.sqrt(np.maximum(q - q_stop_lo, 0.0) * a_max)
    brake_hi = np.sqrt(np.maximum(q_stop_hi - q, 0.0) * a_max)
    return np.minimum(np.maximum(qd_ref, -brake_lo), brake_hi), qdd_ff, at_bound, False


@njit(cache=True)
def within_limits(q, qd, qdd, q_min, q_max, v_max, a_max):
    """True when a joint command is inside the hard position, velocity and acceleration limits."""
    for i in range(q.size):
        if (q[i] < q_min[i] or q[i] > q_max[i] or abs(qd[i]) > v_max[i] * (1 + 1e-6)
                or abs(qdd[i]) > a_max[i] * (1 + 1e-3)):
            return False
    return True
