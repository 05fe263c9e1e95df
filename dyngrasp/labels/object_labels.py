"""Analytic grasp labels of one object mesh, in the mesh's own frame.

For each of `points` surface samples: `views` approach directions x `angles` in-plane turns x
`depths`, each with the force-closure score (1.1 - the smallest friction coefficient on the
grid that holds, GraspNet's score; 0 = no grasp: nothing between the fingers, too wide, or the
gripper hits the object), the opening width, and the paper's stable score (distance from the
uniform-density centre of mass to the gripper plane, divided by the object's largest).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from dyngrasp.config import GripperGeometryConfig, LabelConfig
from dyngrasp.exceptions import PerceptionInputError
from dyngrasp.geometry import grasp_rotations
from dyngrasp.labels.kernel import label_grasps
from dyngrasp.labels.views import fibonacci_views

LABEL_VERSION = 2

# Even sampling returns fewer points than asked for by design (it drops ones too close) and
# says so at WARNING on every call.
logging.getLogger("trimesh.sample").setLevel(logging.ERROR)


def cache_dir() -> Path:
    """Where labels are cached: $DYNGRASP_CACHE/labels, else ~/.cache/dyngrasp/labels."""
    root = os.environ.get("DYNGRASP_CACHE") or Path.home() / ".cache" / "dyngrasp"
    return Path(root) / "labels"


@dataclass(frozen=True)
class ObjectLabels:
    """Labels of one mesh; arrays are float32, frames the mesh's."""

    points: np.ndarray    # (N, 3) labelled surface points
    normals: np.ndarray   # (N, 3) outward
    views: np.ndarray     # (V, 3) unit; a grasp approaches along -view
    depths: np.ndarray    # (D,)
    scores: np.ndarray    # (N, V, A, D) in {0} U [0.1, 1.0]
    widths: np.ndarray    # (N, V, A, D) m
    shifts: np.ndarray    # (N, V, A, D) m along the closing axis: where the pads' middle is
    stable: np.ndarray    # (N, V, A) in [0, 1]; 0 = the gripper plane through the centre of mass
    center_of_mass: np.ndarray  # (3,)

    @property
    def angles(self) -> int:
        return self.scores.shape[2]

    def rotations(self) -> np.ndarray:
        """(V, A, 3, 3) grasp rotations (columns x approach, y closing, z height)."""
        return grasp_rotations(-self.views.astype(np.float64), self.angles)

    def graspness(self) -> np.ndarray:
        """(N,) fraction of each point's view x angle x depth grasps that hold (GSNet)."""
        return (self.scores > 0).reshape(len(self.points), -1).mean(axis=1)

    def save(self, path: Path) -> None:
        np.savez_compressed(path, version=LABEL_VERSION, points=self.points, normals=self.normals,
                            views=self.views, depths=self.depths,
                            scores=np.round(self.scores * 10).astype(np.uint8),
                            widths=np.round(self.widths * 2000).astype(np.uint16),
                            shifts=np.round(self.shifts * 2000).astype(np.int16),
                            stable=np.round(self.stable * 255).astype(np.uint8),
                            center_of_mass=self.center_of_mass)

    @classmethod
    def load(cls, path: Path) -> ObjectLabels:
        with np.load(path) as z:
            if int(z["version"]) != LABEL_VERSION:
                raise ValueError(f"{path}: label version {int(z['version'])}, expected {LABEL_VERSION}")
            return cls(z["points"], z["normals"], z["views"], z["depths"],
                       z["scores"].astype(np.float32) / 10, z["widths"].astype(np.float32) / 2000,
                       z["shifts"].astype(np.float32) / 2000,
                       z["stable"].astype(np.float32) / 255, z["center_of_mass"])


def center_of_mass(mesh: trimesh.Trimesh) -> np.ndarray:
    """Uniform-density centre of mass; the area-weighted centroid when the mesh is not closed."""
    if mesh.is_watertight and mesh.volume > 0:
        return np.asarray(mesh.center_mass, dtype=np.float64)
    return np.asarray(mesh.triangles_center.T @ mesh.area_faces / mesh.area, dtype=np.float64)


def surface_samples(mesh: trimesh.Trimesh, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(count, 3) points and outward normals sampled uniformly by area."""
    pts, faces = trimesh.sample.sample_surface(mesh, count, seed=seed)
    return np.asarray(pts), np.asarray(mesh.face_normals[faces])


def contact_model(mesh: trimesh.Trimesh, spacing_m: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Surface points about spacing_m apart with their normals: what the pads can touch."""
    count = int(np.clip(mesh.area / spacing_m ** 2 * 1.2, 200, 20000))
    pts, faces = trimesh.sample.sample_surface_even(mesh, count, radius=0.7 * spacing_m, seed=seed)
    return np.asarray(pts), np.asarray(mesh.face_normals[faces])


def neighbourhoods(model: np.ndarray, origins: np.ndarray, k: int, radius: float,
                   tree: cKDTree | None = None):
    """Model points near each origin: (P, K) indices padded with 0, and how many are real."""
    tree = tree or cKDTree(model)
    k = min(k, len(model))
    _, idx = tree.query(origins, k=k, distance_upper_bound=radius)
    idx = idx.reshape(len(origins), k)
    # The tree returns neighbours nearest first and pads the missing at the end, so the
    # kernel reads the first n_own entries of each row.
    present = idx < len(model)
    idx = np.where(present, idx, 0)
    return idx, present.sum(axis=1)


def reach_m(g: GripperGeometryConfig) -> float:
    """Farthest a point touching the gripper can be from the grasp origin: the pads' outer
    faces are at most max_width + finger_width off the axis (centering shifts them by up to
    half the width), the palm finger_length + finger_width behind the tips."""
    return float(np.linalg.norm([g.max_width_m + g.finger_width_m,
                                 g.finger_length_m + g.finger_width_m, g.height_m / 2]))


def friction_scores(mu: np.ndarray, grid: tuple[float, ...]) -> np.ndarray:
    """1.1 - the smallest grid value >= mu (0 where none is)."""
    grid_a = np.asarray(sorted(grid), dtype=np.float32)
    i = np.searchsorted(grid_a, mu.astype(np.float32) - 1e-6)
    ok = i < len(grid_a)
    return np.where(ok, 1.1 - grid_a[np.minimum(i, len(grid_a) - 1)], 0.0).astype(np.float32)


def run_kernel(own: np.ndarray, own_normals: np.ndarray, obstacles: np.ndarray | None,
               origins: np.ndarray, rotations: np.ndarray, depths: np.ndarray,
               neighbours: int, gripper: GripperGeometryConfig, min_points: int,
               per_origin: bool = False, check_collision: bool = True,
               tree: cKDTree | None = None, contact_band_m: float = 0.0):
    """mu, width, shift (P, R, D) of grasps at `origins` with every rotation and depth.
    rotations: (..., 3, 3) shared by all origins, or with per_origin (P, ..., 3, 3) a set each.
    tree: a KD-tree of `own`, when the caller has one. contact_band_m: see `label_grasps`."""
    g = gripper
    radius = reach_m(g)
    origins = np.ascontiguousarray(origins, dtype=np.float64)
    idx, n_own = neighbourhoods(own, origins, neighbours, radius, tree)
    if obstacles is not None and len(obstacles):
        oidx, n_obs = neighbourhoods(obstacles, origins, neighbours, radius)
    else:
        obstacles = np.zeros((1, 3))
        oidx, n_obs = np.zeros((len(origins), 0), np.int64), np.zeros(len(origins), np.int64)
    f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    return label_grasps(f64(own), f64(own_normals), idx.astype(np.int64), n_own.astype(np.int64),
                        f64(obstacles), oidx.astype(np.int64), n_obs.astype(np.int64), origins,
                        np.ascontiguousarray(rotations.reshape(len(origins), -1, 3, 3) if per_origin
                                             else rotations.reshape(-1, 3, 3)),
                        np.asarray(depths, np.float64), g.finger_width_m, g.finger_length_m,
                        g.height_m, g.max_width_m, g.width_margin_m, min_points, check_collision,
                        contact_band_m)


class ObjectLabeler:
    """Labels meshes, caching each result on disk under the hash of mesh, config and seed."""

    def __init__(self, cfg: LabelConfig | None = None, gripper: GripperGeometryConfig | None = None,
                 cache: Path | None | bool = True, progress: bool = False):
        """cache: a folder, True for `cache_dir()`, False for none."""
        self.cfg = cfg or LabelConfig()
        self.gripper = gripper or GripperGeometryConfig()
        self.cache = cache_dir() if cache is True else (Path(cache) if cache else None)
        self.progress = progress
        self.last_rate_per_s = 0.0   # grasps labelled per second by the last uncached call

    def key(self, mesh: trimesh.Trimesh, seed: int) -> str:
        h = hashlib.sha1()
        h.update(np.round(np.asarray(mesh.vertices), 6).astype(np.float64).tobytes())
        h.update(np.asarray(mesh.faces, dtype=np.int64).tobytes())
        h.update(json.dumps([LABEL_VERSION, self.cfg.model_dump(), self.gripper.model_dump(), seed],
                            sort_keys=True).encode())
        return h.hexdigest()[:20]

    def label(self, mesh: trimesh.Trimesh, seed: int = 0) -> ObjectLabels:
        if len(mesh.faces) == 0 or mesh.area <= 0:
            raise PerceptionInputError("mesh has no surface to label")
        path = self.cache / f"{self.key(mesh, seed)}.npz" if self.cache else None
        if path is not None and path.exists():
            return ObjectLabels.load(path)
        labels = self._compute(mesh, seed)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".tmp.npz")
            labels.save(tmp)
            tmp.replace(path)
        return labels

    def _compute(self, mesh: trimesh.Trimesh, seed: int) -> ObjectLabels:
        cfg = self.cfg
        t0 = time.perf_counter()
        points, normals = surface_samples(mesh, cfg.points, seed)
        model, model_normals = contact_model(mesh, cfg.model_spacing_m, seed + 1)
        views = fibonacci_views(cfg.views)
        R = grasp_rotations(-views, cfg.angles)                       # (V, A, 3, 3)
        depths = np.asarray(cfg.depths_m, dtype=np.float64)
        mu, width, shift = run_kernel(model, model_normals, None, points, R, depths, cfg.neighbours,
                                      self.gripper, cfg.min_points)
        shape = (len(points), cfg.views, cfg.angles, len(depths))
        scores = friction_scores(mu, cfg.friction_grid).reshape(shape)
        widths = np.where(scores > 0, width.reshape(shape), 0.0).astype(np.float32)
        shifts = np.where(scores > 0, shift.reshape(shape), 0.0).astype(np.float32)
        cog = center_of_mass(mesh)
        # The gripper plane contains x and y through the grasp point; its normal is z.
        dist = np.abs(np.einsum("vaj,nj->nva", R[..., 2], cog - points))
        stable = (dist / max(dist.max(), 1e-9)).astype(np.float32)
        dt = time.perf_counter() - t0
        self.last_rate_per_s = scores.size / max(dt, 1e-9)
        if self.progress:
            print(f"labelled {len(points)} points x {cfg.views} views x {cfg.angles} angles x "
                  f"{len(depths)} depths in {dt:.1f} s ({self.last_rate_per_s / 1e6:.2f} M grasps/s)",
                  flush=True)
        return ObjectLabels(points.astype(np.float32), normals.astype(np.float32),
                            views.astype(np.float32), depths.astype(np.float32), scores, widths,
                            shifts, stable, cog)
