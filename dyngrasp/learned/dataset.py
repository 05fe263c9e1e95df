"""A `dyngrasp data generate` folder in memory, and the camera-frame labels of any seed.

The object labels stay compact (uint8 scores in the object's own frame) and are turned into
the camera's (view, angle) templates only for the seeds a training step samples.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from dyngrasp.config import GeometryTrainConfig
from dyngrasp.data.generate import DATA_VERSION
from dyngrasp.data.appearance import random_color
from dyngrasp.exceptions import DyngraspError
from dyngrasp.geometry import grasp_rotations
from dyngrasp.labels.views import fibonacci_views

GRASPNESS_SCALE = 0.3   # label graspness (fraction of good grasps) / this, clipped to 1


@lru_cache(maxsize=4)
def _camera_templates(views: int, angles: int) -> np.ndarray:
    return grasp_rotations(-fibonacci_views(views), angles)


def view_maps(cam_R_obj: np.ndarray, own: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each camera-frame template grasp (view m, angle n): the object's label (view, angle)
    nearest to it, (V, A) each; own: the labels' (V, A, 3, 3) rotations (object frame). Views
    are matched by approach, then angles by closing axis up to sign (a parallel grasp turned
    half a turn is the same grasp)."""
    V, A = own.shape[:2]
    q = np.einsum("ji,vajk->vaik", cam_R_obj, _camera_templates(V, A))   # in the object frame
    vi = np.argmax(q[:, 0, :, 0] @ own[:, 0, :, 0].T, axis=1)        # (V,)
    ai = np.argmax(np.abs(np.einsum("vai,vbi->vab", q[:, :, :, 1], own[vi][:, :, :, 1])), axis=2)
    return np.broadcast_to(vi[:, None], (V, A)).astype(np.int16), ai.astype(np.uint8)


@dataclass(frozen=True)
class PoolObject:
    scores: np.ndarray      # (L, V, A, D) uint8, score x 10
    widths: np.ndarray      # (L, V, A, D) uint16, m x 2000
    stable: np.ndarray      # (L, V, A) uint8, x 255
    rotations: np.ndarray   # (V, A, 3, 3) object frame
    depths: np.ndarray      # (D,)


@dataclass(frozen=True)
class Frame:
    """One view: its cloud exactly as the detector sees it (camera frame) and its labels."""

    points: np.ndarray       # (N, 3) float32
    colors: np.ndarray       # (N, 3) float32 in [0, 1]
    region: np.ndarray       # (N,) bool: where seeds may be
    obj: np.ndarray          # (N,) scene object (-1: none)
    label: np.ndarray        # (N,) nearest label point of that object
    graspness: np.ndarray    # (N,) label graspness, scaled to [0, 1]
    cam_T_world: np.ndarray
    scene: int


@dataclass(frozen=True)
class Scene:
    pool_ids: np.ndarray        # (K,)
    world_T_obj: np.ndarray     # (K, 4, 4)
    blocked: list[np.ndarray]   # per object (L, bytes): label grasps the scene blocks, bit-packed


@dataclass(frozen=True)
class SeedLabels:
    """Camera-frame labels of M seeds: (M, V, A, D) scores in [0, 1] and widths (m),
    (M, V, A) stable, (M, V) view scores (per seed scaled to a maximum of 1)."""

    scores: np.ndarray
    widths: np.ndarray
    stable: np.ndarray
    views: np.ndarray


class GeometryDataset:
    """One or more `dyngrasp data generate` folders as one set of frames (each folder's pool
    and scenes kept apart; their label templates must agree)."""

    def __init__(self, roots: Path | str | Sequence[Path | str]):
        roots = [Path(roots)] if isinstance(roots, (str, Path)) else [Path(r) for r in roots]
        if not roots:
            raise DyngraspError("no data folder given")
        self.manifests: list[dict] = []
        self.pool: list[PoolObject] = []
        self.scenes: list[Scene] = []
        self.frames: list[Frame] = []
        for root in roots:
            self._load_folder(root)
        p0 = self.pool[0]
        self.views, self.angles, self.depth_count = p0.scores.shape[1], p0.scores.shape[2], p0.scores.shape[3]
        self.depths = p0.depths
        for root, m in zip(roots, self.manifests):
            if m["labels"] != self.manifests[0]["labels"] or m["gripper"] != self.manifests[0]["gripper"]:
                raise DyngraspError(f"{root}: its labels or gripper differ from {roots[0]}'s; "
                                    "folders trained together need the same ones")
        self.manifest = self.manifests[0]

    def _load_folder(self, root: Path) -> None:
        manifest = root / "manifest.json"
        if not manifest.exists():
            raise DyngraspError(f"{root}: no manifest.json; make the data with `dyngrasp data generate`")
        m = json.loads(manifest.read_text())
        if m.get("version") != DATA_VERSION:
            raise DyngraspError(f"{manifest}: data version {m.get('version')}, "
                                f"expected {DATA_VERSION}; generate it again")
        if m.get("labels") is None:
            raise DyngraspError(f"{root}: views without labels (its data config has labels: false); "
                                "it is a `dyngrasp train distill` folder")
        offset, frames = len(self.pool), len(self.frames)
        self.manifests.append(m)
        self.pool += [self._load_pool(root / "pool" / f"{k}.npz") for k in range(len(m["pool_objects"]))]
        for s in range(m["scenes"]):
            self._load_scene(root / "scenes" / f"{s}.npz", offset)
        if len(self.frames) == frames:
            raise DyngraspError(f"{root}: no frames")

    @staticmethod
    def _load_pool(path: Path) -> PoolObject:
        with np.load(path) as z:
            views = z["views"].astype(np.float64)
            return PoolObject(z["scores"], z["widths"], z["stable"],
                              grasp_rotations(-views, z["scores"].shape[2]), z["depths"].astype(np.float64))

    def _load_scene(self, path: Path, pool_offset: int) -> None:
        with np.load(path) as z:
            if "pool_ids" not in z.files or len(z["count"]) == 0:
                return
            s = len(self.scenes)
            self.scenes.append(Scene(z["pool_ids"].astype(np.int64) + pool_offset, z["world_T_obj"].astype(np.float64),
                                     [z[f"blocked{j}"] for j in range(len(z["pool_ids"]))]))
            ends = np.cumsum(z["count"])
            starts = ends - z["count"]
            cols = z["colors"].astype(np.float32) / 255
            g = np.clip(z["graspness"].astype(np.float32) / GRASPNESS_SCALE, 0, 1)
            for f, (a, b) in enumerate(zip(starts, ends)):
                self.frames.append(Frame(z["points"][a:b].astype(np.float32), cols[a:b],
                                         z["region"][a:b], z["obj"][a:b].astype(np.int64),
                                         z["label"][a:b].astype(np.int64), g[a:b],
                                         z["cam_T_world"][f].astype(np.float64), s))

    def augmented(self, frame: Frame, rng: np.random.Generator, cfg: GeometryTrainConfig) -> Frame:
        """The frame turned about the camera axis (labels follow), points jittered, and its
        colours: repainted per object (each object, and the background, a random colour times
        its own shading), under a random exposure, jittered, or dropped (all zero, what the
        detector is given when no colours are), so that geometry alone must tell objects."""
        turned = self.turned(frame, rng, cfg.rotate_deg, cfg.point_jitter_m)
        return replace(turned, colors=augment_colors(frame, rng, cfg))

    @staticmethod
    def turned(frame: Frame, rng: np.random.Generator, rotate_deg: float, jitter_m: float) -> Frame:
        """The frame turned about the camera axis by a random angle (its labels follow, through
        cam_T_world) and its points jittered; colours kept."""
        pts, R = turned_points(frame.points, rng, rotate_deg, jitter_m)
        T = np.eye(4)
        T[:3, :3] = R
        return replace(frame, points=pts, cam_T_world=T @ frame.cam_T_world)

    def seed_labels(self, frame: Frame, seeds: np.ndarray) -> SeedLabels:
        """Labels of object points `seeds` (indices into the frame; obj >= 0) in the frame's
        camera templates."""
        scene = self.scenes[frame.scene]
        M, V, A, D = len(seeds), self.views, self.angles, self.depth_count
        scores = np.zeros((M, V, A, D), np.float32)
        widths = np.zeros((M, V, A, D), np.float32)
        stable = np.zeros((M, V, A), np.float32)
        obj = frame.obj[seeds]
        for j in np.unique(obj):
            sel = np.flatnonzero(obj == j)
            pool = self.pool[scene.pool_ids[j]]
            cam_R_obj = frame.cam_T_world[:3, :3] @ scene.world_T_obj[j][:3, :3]
            vm, am = view_maps(cam_R_obj, pool.rotations)
            # Rows of the label points involved, then columns in template order: np.take on
            # contiguous rows is ~10x faster than one broadcast fancy index.
            va = vm.astype(np.int64).ravel() * A + am.ravel()
            k, inv = np.unique(frame.label[seeds[sel]], return_inverse=True)
            n = len(sel)
            blocked = np.unpackbits(scene.blocked[j][k], axis=1)[:, :V * A * D].reshape(len(k), V * A, D)
            blocked = np.take(blocked, va, axis=1).astype(bool)
            s = np.take(pool.scores[k].reshape(len(k), V * A, D), va, axis=1).astype(np.float32) / 10
            s[blocked] = 0
            scores[sel] = s[inv].reshape(n, V, A, D)
            w = np.take(pool.widths[k].reshape(len(k), V * A, D), va, axis=1)
            widths[sel] = (w[inv].astype(np.float32) / 2000).reshape(n, V, A, D)
            st = np.take(pool.stable[k].reshape(len(k), V * A), va, axis=1)
            stable[sel] = (st[inv].astype(np.float32) / 255).reshape(n, V, A)
        views = (scores > 0).mean(axis=(2, 3))
        views /= np.maximum(views.max(axis=1, keepdims=True), 1e-6)
        return SeedLabels(scores, widths, stable, views)


def turned_points(points: np.ndarray, rng: np.random.Generator, rotate_deg: float,
                  jitter_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Camera-frame points turned by a random angle (up to rotate_deg) about the camera axis,
    then jittered; and the turn (3, 3)."""
    R = Rotation.from_rotvec([0, 0, np.radians(rng.uniform(-rotate_deg, rotate_deg))]).as_matrix()
    pts = points @ R.T.astype(np.float32)
    return pts + rng.normal(0, jitter_m, pts.shape).astype(np.float32), R


def augment_colors(frame: Frame, rng: np.random.Generator, cfg: GeometryTrainConfig) -> np.ndarray:
    """A frame's colours after the recipe's colour augmentations (see `augmented`)."""
    if rng.uniform() < cfg.color_dropout_p:
        return np.zeros_like(frame.colors)
    cols = frame.colors
    if rng.uniform() < cfg.repaint_p:
        shade = cols.max(axis=1, keepdims=True)   # HSV value: the light's share of the colour
        groups, inv = np.unique(frame.obj, return_inverse=True)
        paint = np.array([random_color(rng) for _ in groups], np.float32)
        cols = shade * paint[inv] / np.maximum(paint[inv].max(axis=1, keepdims=True), 1e-3)
    lo, hi = cfg.exposure
    cols = cols * rng.uniform(lo, hi) * (1 + rng.uniform(-cfg.color_jitter, cfg.color_jitter, 3))
    cols = cols + rng.normal(0, cfg.color_jitter / 4, cols.shape)
    return np.clip(cols, 0, 1).astype(np.float32)
