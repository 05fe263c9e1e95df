"""Compiled arithmetic of the 1 kHz servo tick (IK linearization, DLS step, Cartesian chase,
joint velocity reference).

numba because each piece is a few dozen operations on 6- and 7-vectors: as numpy calls they
cost a microsecond each in dispatch, which put the tick's p99 several times over its 100 us
budget. Kinematics (Pinocchio), rotations (pin.log3/exp3) and the trajectory (Ruckig) stay in
their libraries; these functions take and return plain arrays in the base frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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
