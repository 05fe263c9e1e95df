"""Synthetic clouds with known answers, for perception tests."""

import numpy as np


def fish_cloud(half_size=(0.05, 0.013, 0.015), depth_m=0.35, n=(160, 80)):
    """The camera-facing surface of an ellipsoid 'fish' lying along camera x, depth_m ahead of a
    camera looking down at it (camera frame); grazing returns dropped as a depth camera does."""
    a, b, c = half_size
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n[0]), np.linspace(0, np.pi, n[1]))
    P = np.stack([a * np.cos(u) * np.sin(v), b * np.sin(u) * np.sin(v), c * np.cos(v)], -1).reshape(-1, 3)
    N = P / np.array([a * a, b * b, c * c])
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    P_cam, N_cam = P * [1, 1, -1] + [0, 0, depth_m], N * [1, 1, -1]
    seen = (N_cam * P_cam).sum(1) < -0.1 * np.linalg.norm(P_cam, axis=1)
    return P_cam[seen].astype(np.float32)
