"""Objects in a single-view cloud: connected segments, and per grasp the observed centre and
long axis of the segment it lies on (camera frame).

A tracked grasp's object is measured here rather than from the grasps around it: dense grasps
gather where an object is graspable (a fish's tail fin), and which of them a frame returns
changes, so their centre slides along the body by centimetres from frame to frame; the points
of the segment do not (`docs/history.md`).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from dyngrasp.perception.object_row import AXIS, CUT, EXTENT, OBJECT_DIM


def cluster(points: np.ndarray, tree: cKDTree, radius_m: float) -> np.ndarray:
    """(N,) object labels: connected components of the radius-neighbour graph."""
    pairs = tree.query_pairs(radius_m, output_type="ndarray")
    n = len(points)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def grasp_objects(points: np.ndarray, grasp_centres: np.ndarray, radius_m: float,
                  elongation: float = 4.0, tree: cKDTree | None = None,
                  at_edge: np.ndarray | None = None, end_band_m: float = 0.01) -> np.ndarray:
    """(G, OBJECT_DIM) per grasp: the centroid of the observed segment nearest its centre; where
    the segment is at least `elongation` times longer than wide (variance ratio), its principal
    axis (unit, sign arbitrary), its extent along it and, with `at_edge` (bool per point: at
    the edge of view), whether a point within `end_band_m` of each end is there: that end may
    go on unseen. Same frame as the inputs."""
    out = np.zeros((len(grasp_centres), OBJECT_DIM))
    if len(grasp_centres) == 0 or len(points) == 0:
        out[:, :3] = np.nan
        return out
    tree = tree or cKDTree(points)
    labels = cluster(points, tree, radius_m)
    _, nearest = tree.query(grasp_centres)
    own = labels[nearest]
    for label in np.unique(own):
        mine = labels == label
        seg = points[mine]
        centre = seg.mean(axis=0)
        rows = own == label
        out[rows, :3] = centre
        if len(seg) < 3:
            continue
        w, v = np.linalg.eigh(np.cov(seg.T))
        if w[-1] < elongation * max(w[-2], 1e-12):
            continue
        axis = v[:, -1]
        s = (seg - centre) @ axis
        lo, hi = s.min(), s.max()
        out[rows, AXIS] = axis
        out[rows, EXTENT] = lo, hi
        if at_edge is not None:
            edge = at_edge[mine]
            out[rows, CUT] = float(edge[s <= lo + end_band_m].any()), float(edge[s >= hi - end_band_m].any())
    return out


def at_edge_of_view(points_cam: np.ndarray, K: np.ndarray, width_px: int, height_px: int,
                    min_range_m: float, range_margin_m: float = 0.01, border_px: float = 3.0) -> np.ndarray:
    """(N,) bool: camera-frame points near the minimum range or the image border, where an
    object can go on unseen."""
    z = points_cam[:, 2]
    u = K[0, 0] * points_cam[:, 0] / z + K[0, 2]
    v = K[1, 1] * points_cam[:, 1] / z + K[1, 2]
    return (z < min_range_m + range_margin_m) | (u < border_px) | (u > width_px - 1 - border_px) \
        | (v < border_px) | (v > height_px - 1 - border_px)
