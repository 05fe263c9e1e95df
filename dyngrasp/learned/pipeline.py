"""The steps between the network's parts, shared by training and inference: raster and
encode, and the grasp head at one view per seed (cylinder grouping in between).
Camera frame throughout; a view's grasps approach along minus the view (labels' convention)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from dyngrasp.labels.views import fibonacci_views
from dyngrasp.learned.network import GeometryNet
from dyngrasp.learned.raster import VirtualCamera
from dyngrasp.learned.sampling import cylinder_groups, group_cloud, view_frames


@dataclass
class Encoded:
    """One cloud through the backbone."""

    points: np.ndarray            # (N, 3)
    feats: torch.Tensor           # (N, F)
    objectness: torch.Tensor      # (N, 2) logits
    graspness: torch.Tensor       # (N,)
    group_idx: np.ndarray         # the group cloud, indices into points


def templates(views: int) -> np.ndarray:
    """(V, 3) the template views; grasp approach = -view."""
    return fibonacci_views(views)


def encode(net: GeometryNet, camera: VirtualCamera, points: np.ndarray, colors: np.ndarray) -> Encoded:
    img, grid = camera.rasterize(points, colors)
    xyz = torch.from_numpy(np.ascontiguousarray(points, np.float32))
    feats, obj, gness = net.encode(torch.from_numpy(img)[None], torch.from_numpy(grid), xyz)
    gidx = group_cloud(points)
    return Encoded(points, feats, obj, gness, gidx)


def grasp_head(net: GeometryNet, enc: Encoded, seeds: np.ndarray, approaches: np.ndarray):
    """Scores (M, A, D), widths (M, A, D), stable logits (M, A) for seeds (indices) each
    approaching along approaches (M, 3); the view frames used (M, 3, 3); and the grasp
    features (M, 256) the association module reads."""
    frames = view_frames(approaches)
    nb, local = cylinder_groups(enc.points, enc.group_idx, enc.points[seeds], frames,
                                net.shape.group_points)
    group_feats = net.group_in(enc.feats[torch.from_numpy(enc.group_idx)])
    gf = group_feats[torch.from_numpy(nb.reshape(-1))].reshape(len(seeds), nb.shape[1], -1)
    scores, widths, stable, hidden = net.grasps_and_features(
        torch.from_numpy(local), gf, enc.feats[torch.from_numpy(seeds)])
    return scores, widths, stable, frames, hidden
