"""Cylinder grouping against a direct reading of its rule: of the 4k group points nearest the
seed (within reach), those inside the cylinder, nearest first, every other one, padded with
the nearest inside; an empty cylinder gives the nearest point at the seed's place."""

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from dyngrasp.learned.sampling import (GROUP_AHEAD_M, GROUP_BEHIND_M, GROUP_RADIUS_M,
                                       cylinder_groups)


def reference(points, group_idx, seeds, frames, k):
    gp = points[group_idx].astype(np.float64)
    kk = min(4 * k, len(gp))
    dist, near = cKDTree(gp).query(seeds, k=kk, distance_upper_bound=GROUP_RADIUS_M + GROUP_AHEAD_M)
    nb, local = np.zeros((len(seeds), k), int), np.zeros((len(seeds), k, 3))
    for m in range(len(seeds)):
        found = np.atleast_1d(near[m])[np.isfinite(np.atleast_1d(dist[m]))]
        if len(found) == 0:
            continue
        x = (gp[found] - seeds[m]) @ frames[m]
        ok = (x[:, 0] >= -GROUP_BEHIND_M) & (x[:, 0] <= GROUP_AHEAD_M) & \
            (np.hypot(x[:, 1], x[:, 2]) <= GROUP_RADIUS_M)
        if not ok.any():
            nb[m] = found[0]
            continue
        keep = np.flatnonzero(ok)[::2][:k]
        keep = np.r_[keep, np.repeat(keep[:1], k - len(keep))]
        nb[m], local[m] = found[keep], x[keep] / GROUP_RADIUS_M
    return nb, local


def test_cylinder_groups_follow_their_rule_on_random_clouds():
    rng = np.random.default_rng(3)
    for trial in range(12):
        points = (rng.uniform(-0.08, 0.08, (int(rng.integers(3, 600)), 3)) + [0, 0, 0.5]).astype(np.float32)
        group_idx = np.flatnonzero(rng.random(len(points)) < 0.6)
        if len(group_idx) == 0:
            continue
        seeds = points[rng.integers(0, len(points), 40)] + rng.normal(0, 0.02, (40, 3)).astype(np.float32)
        frames = Rotation.random(40, random_state=trial).as_matrix()
        for k in (4, 16):
            nb, local = cylinder_groups(points, group_idx, seeds, frames, k)
            ref_nb, ref_local = reference(points, group_idx, seeds.astype(np.float64), frames, k)
            assert nb.shape == (40, k) and local.dtype == np.float32
            assert (nb == ref_nb).all()
            assert np.allclose(local, ref_local, atol=1e-5)


def test_a_seed_with_nothing_in_reach_groups_index_zero_at_its_place():
    points = np.array([[0.0, 0.0, 0.5], [0.01, 0.0, 0.5]], np.float32)
    nb, local = cylinder_groups(points, np.arange(2), np.array([[0.0, 0.0, 2.0]], np.float32),
                                np.eye(3)[None], 4)
    assert (nb == 0).all() and (local == 0).all()
