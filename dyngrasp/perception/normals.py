"""Surface normals of a single-view cloud (camera frame, the camera at the origin)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def estimate_normals(points: np.ndarray, k: int = 12, tree: cKDTree | None = None) -> np.ndarray:
    """(N, 3) unit normals by PCA over k neighbours, turned toward the camera at the origin."""
    tree = tree or cKDTree(points)
    k = min(k, len(points))
    _, idx = tree.query(points, k=k)
    nb = points[idx.reshape(len(points), k)]
    centred = nb - nb.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", centred, centred)
    _, vecs = np.linalg.eigh(cov)
    normals = vecs[:, :, 0]
    flip = (normals * points).sum(axis=1) > 0
    normals[flip] *= -1.0
    return normals
