"""Objects in a single-view cloud: connected segments, and per grasp the observed centre and
long axis of the segment it lies on (camera frame).

A tracked grasp's object is measured here rather than from the grasps around it: dense grasps
gather where an object is graspable (a fish's tail fin), and which of them a frame returns
changes, so their centre slides along the body by centimetres from frame to frame; the points
of the segment do not (`docs/benchmarks.md`, session 9).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

OBJECT_DIM = 6   # per grasp: centre xyz, then the unit long axis (zeros: not elongated)


def cluster(points: np.ndarray, tree: cKDTree, radius_m: float) -> np.ndarray:
    """(N,) object labels: connected components of the radius-neighbour graph."""
    pairs = tree.query_pairs(radius_m, output_type="ndarray")
    n = len(points)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def grasp_objects(points: np.ndarray, grasp_centres: np.ndarray, radius_m: float,
                  elongation: float = 4.0, tree: cKDTree | None = None) -> np.ndarray:
    """(G, 6) per grasp: the centroid of the observed segment nearest its centre, and the
    segment's principal axis (unit, sign arbitrary) where the segment is at least `elongation`
    times longer than wide (variance ratio), else zeros. Same frame as the inputs."""
    out = np.zeros((len(grasp_centres), OBJECT_DIM))
    if len(grasp_centres) == 0 or len(points) == 0:
        out[:, :3] = np.nan
        return out
    tree = tree or cKDTree(points)
    labels = cluster(points, tree, radius_m)
    _, nearest = tree.query(grasp_centres)
    own = labels[nearest]
    for label in np.unique(own):
        seg = points[labels == label]
        centre = seg.mean(axis=0)
        rows = own == label
        out[rows, :3] = centre
        if len(seg) >= 3:
            w, v = np.linalg.eigh(np.cov(seg.T))
            if w[-1] >= elongation * max(w[-2], 1e-12):
                out[rows, 3:] = v[:, -1]
    return out
