"""The compiled inner loop of analytic grasp labels.

For every (surface point, grasp rotation, depth) it finds the two contacts the closing pads
make on the object's points, the opening width, the centering shift, the 3-box gripper's
collision with the object and with obstacle points, and the force-closure friction
coefficient. Grasp frame: x approach, y closing, z height, origin at the surface point;
fingers span x in [depth - finger_length, depth] (`robots/gripper.py` states the grasp frame).

numba because the loop exits early per point (most points are outside the 2 cm finger
slab); vectorised numpy or torch spends 10x longer computing masks for them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

NO_GRASP = np.float32(np.inf)


@njit(cache=True, fastmath=True)
def _one_rotation(own, nrm, idx, n_own, obs, oidx, n_obs, origin, Rm, depths, finger_w, finger_l,
                  height, max_w, margin, min_points, check_collision, band, mu_out, w_out, c_out,
                  sx, sy, so):
    """Fills mu_out/w_out/c_out (D,) for one rotation; sx/sy/so are scratch buffers."""
    half_h = 0.5 * height
    reach_y = max_w + finger_w   # centering moves a pad's outer face at most this far
    n = 0
    # Own points in the finger slab (so = their index), then obstacles (so = -1).
    for k in range(n_own + n_obs):
        if k < n_own:
            q = idx[k]
            px, py, pz = own[q, 0] - origin[0], own[q, 1] - origin[1], own[q, 2] - origin[2]
        else:
            q = oidx[k - n_own]
            px, py, pz = obs[q, 0] - origin[0], obs[q, 1] - origin[1], obs[q, 2] - origin[2]
            q = -1
        z = px * Rm[0, 2] + py * Rm[1, 2] + pz * Rm[2, 2]
        if abs(z) > half_h:
            continue
        y = px * Rm[0, 1] + py * Rm[1, 1] + pz * Rm[2, 1]
        if abs(y) > reach_y:
            continue
        sx[n] = px * Rm[0, 0] + py * Rm[1, 0] + pz * Rm[2, 0]
        sy[n] = y
        so[n] = q
        n += 1
    for di in range(depths.shape[0]):
        d = depths[di]
        x_lo = d - finger_l
        lo, hi = np.inf, -np.inf
        li, hj, count = -1, -1, 0
        for j in range(n):
            if so[j] < 0:
                continue
            x, y = sx[j], sy[j]
            if x <= d and x >= x_lo and abs(y) <= 0.5 * max_w:
                count += 1
                if y < lo:
                    lo, li = y, so[j]
                if y > hi:
                    hi, hj = y, so[j]
        mu_out[di] = NO_GRASP
        w_out[di] = max_w
        c_out[di] = 0.0
        if count < min_points or hi - lo <= 0.003:
            continue
        width = hi - lo + 2.0 * margin
        if width > max_w:
            continue
        c = 0.5 * (lo + hi)
        half = 0.5 * width
        hit = False
        for j in range(n if check_collision else 0):
            x, yc = sx[j], abs(sy[j] - c)
            if yc > half + finger_w:
                continue
            if (x <= d and x >= x_lo and (yc >= half or so[j] < 0)) or \
                    (x < x_lo and x >= x_lo - finger_w):
                hit = True
                break
        if hit:
            continue
        if band <= 0.0:
            cl = abs(nrm[li, 0] * Rm[0, 1] + nrm[li, 1] * Rm[1, 1] + nrm[li, 2] * Rm[2, 1])
            cr = abs(nrm[hj, 0] * Rm[0, 1] + nrm[hj, 1] * Rm[1, 1] + nrm[hj, 2] * Rm[2, 1])
        else:
            # Each pad's contact normal: the mean over the points within `band` of its
            # contact plane (one extreme point of a noisy single view is often an edge).
            cl, cr, nl, nr = 0.0, 0.0, 0, 0
            for j in range(n):
                k = so[j]
                x, y = sx[j], sy[j]
                if k < 0 or x > d or x < x_lo or abs(y) > 0.5 * max_w:
                    continue
                cy = abs(nrm[k, 0] * Rm[0, 1] + nrm[k, 1] * Rm[1, 1] + nrm[k, 2] * Rm[2, 1])
                if y - lo <= band:
                    cl += cy
                    nl += 1
                if hi - y <= band:
                    cr += cy
                    nr += 1
            cl /= max(nl, 1)
            cr /= max(nr, 1)
        cos = max(min(cl, cr), 1e-6)
        mu_out[di] = math.sqrt(max(1.0 - cos * cos, 0.0)) / cos
        w_out[di] = width
        c_out[di] = c


@njit(parallel=True, cache=True)
def label_grasps(own, nrm, idx, n_own, obs, oidx, n_obs, origins, rotations, depths, finger_w,
                 finger_l, height, max_w, margin, min_points, check_collision=True, band=0.0):
    """Force-closure mu (inf: no grasp), width and centering shift, each (P, R, D) float32.

    own (M, 3) points and nrm (M, 3) their normals; idx (P, K): the own points near each of the
    P grasp origins (M, 3), valid up to n_own[p]; obs (Mo, 3), oidx (P, Ko), n_obs (P,): the
    same for obstacle points (other objects, the environment); check_collision=False
    skips the gripper's collision test (detection defers it to post-processing); band > 0
    averages each contact's normal over the points that close to its contact plane; rotations (R, 3, 3) with
    columns x, y, z of the grasp frame, shared by all points, or (P, R, 3, 3) per point.
    """
    P, R, D = origins.shape[0], rotations.shape[-3], depths.shape[0]
    mu = np.empty((P, R, D), np.float32)
    width = np.empty((P, R, D), np.float32)
    shift = np.empty((P, R, D), np.float32)
    cap = idx.shape[1] + oidx.shape[1]
    for p in prange(P):
        sx = np.empty(cap)
        sy = np.empty(cap)
        so = np.empty(cap, np.int64)
        for r in range(R):
            Rm = rotations[r] if rotations.ndim == 3 else rotations[p, r]
            _one_rotation(own, nrm, idx[p], n_own[p], obs, oidx[p], n_obs[p], origins[p], Rm, depths,
                          finger_w, finger_l, height, max_w, margin, min_points, check_collision, band,
                          mu[p, r], width[p, r], shift[p, r], sx, sy, so)
    return mu, width, shift
