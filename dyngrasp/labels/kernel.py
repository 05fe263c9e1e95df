"""The compiled inner loop of analytic grasp labels.

For every (surface point, grasp rotation, depth) it finds the two contacts the closing pads
make on the object's points, the opening width, the centering shift, the 3-box gripper's
collision with the object and with obstacle points, and the force-closure friction
coefficient. Grasp frame: x approach, y closing, z height, origin at the surface point;
fingers span x in [depth - finger_length, depth] (DESIGN.md section 3).

numba because the loop exits early per point (most points are outside the 2 cm finger
slab); vectorised numpy or torch spends 10x longer computing masks for them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

NO_GRASP = np.float32(np.inf)


@njit(cache=True, fastmath=True)
def _one_rotation(rel, nrm, n_own, obs, n_obs, Rm, depths, finger_w, finger_l, height,
                  max_w, margin, min_points, check_collision, band, mu_out, w_out, c_out, sx, sy, so):
    """Fills mu_out/w_out/c_out (D,) for one rotation; sx/sy/so are scratch buffers."""
    half_h = 0.5 * height
    reach_y = max_w + finger_w   # centering moves a pad's outer face at most this far
    n = 0
    # Own points in the finger slab, then obstacles (so = 0 own, 1 obstacle).
    for k in range(n_own + n_obs):
        if k < n_own:
            px, py, pz = rel[k, 0], rel[k, 1], rel[k, 2]
        else:
            px, py, pz = obs[k - n_own, 0], obs[k - n_own, 1], obs[k - n_own, 2]
        z = px * Rm[0, 2] + py * Rm[1, 2] + pz * Rm[2, 2]
        if abs(z) > half_h:
            continue
        y = px * Rm[0, 1] + py * Rm[1, 1] + pz * Rm[2, 1]
        if abs(y) > reach_y:
            continue
        sx[n] = px * Rm[0, 0] + py * Rm[1, 0] + pz * Rm[2, 0]
        sy[n] = y
        so[n] = k
        n += 1
    for di in range(depths.shape[0]):
        d = depths[di]
        x_lo = d - finger_l
        lo, hi = np.inf, -np.inf
        li, hj, count = -1, -1, 0
        for j in range(n):
            if so[j] >= n_own:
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
            if (x <= d and x >= x_lo and (yc >= half or so[j] >= n_own)) or \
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
                if k >= n_own or x > d or x < x_lo or abs(y) > 0.5 * max_w:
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
def label_grasps(rel, nrm, n_own, obs, n_obs, rotations, depths, finger_w, finger_l, height,
                 max_w, margin, min_points, check_collision=True, band=0.0):
    """Force-closure mu (inf: no grasp), width and centering shift, each (P, R, D) float32.

    rel (P, K, 3): own points relative to each grasp origin, valid up to n_own[p];
    nrm (P, K, 3): their outward normals; obs (P, Ko, 3), n_obs (P,): obstacle points
    (other objects, the environment) relative to the same origins; check_collision=False
    skips the gripper's collision test (detection defers it to post-processing); band > 0
    averages each contact's normal over the points that close to its contact plane; rotations (R, 3, 3) with
    columns x, y, z of the grasp frame, shared by all points, or (P, R, 3, 3) per point.
    """
    P, R, D = rel.shape[0], rotations.shape[-3], depths.shape[0]
    mu = np.empty((P, R, D), np.float32)
    width = np.empty((P, R, D), np.float32)
    shift = np.empty((P, R, D), np.float32)
    cap = rel.shape[1] + obs.shape[1]
    for p in prange(P):
        sx = np.empty(cap)
        sy = np.empty(cap)
        so = np.empty(cap, np.int64)
        for r in range(R):
            Rm = rotations[r] if rotations.ndim == 3 else rotations[p, r]
            _one_rotation(rel[p], nrm[p], n_own[p], obs[p], n_obs[p], Rm, depths,
                          finger_w, finger_l, height, max_w, margin, min_points, check_collision, band,
                          mu[p, r], width[p, r], shift[p, r], sx, sy, so)
    return mu, width, shift
