"""Labels of a whole scene: object labels made collision-aware against every other object and
the environment, per-point graspness and objectness, and a judge that scores any grasp on the
true meshes (evaluation's precision@k). Everything here is in the world frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from dyngrasp.config import GripperGeometryConfig, LabelConfig
from dyngrasp.grasp import GraspGroup
from dyngrasp.labels.collision import scene_collisions
from dyngrasp.labels.object_labels import ObjectLabels, contact_model, reach_m, run_kernel


@dataclass(frozen=True)
class SceneObject:
    """One object as placed: its mesh (own frame), pose and its contact model in the world."""

    mesh: trimesh.Trimesh
    world_T_obj: np.ndarray
    model: np.ndarray          # (M, 3) world
    model_normals: np.ndarray  # (M, 3) world

    @classmethod
    def place(cls, mesh: trimesh.Trimesh, world_T_obj: np.ndarray, spacing_m: float,
              seed: int = 0) -> SceneObject:
        pts, nrm = contact_model(mesh, spacing_m, seed)
        R, t = world_T_obj[:3, :3], world_T_obj[:3, 3]
        return cls(mesh, np.asarray(world_T_obj, float), pts @ R.T + t, nrm @ R.T)


@dataclass(frozen=True)
class SceneObjectLabels:
    """An object's labels with the scene's collisions removed (world frame)."""

    points: np.ndarray     # (N, 3)
    scores: np.ndarray     # (N, V, A, D), 0 where the grasp fails or collides in the scene
    widths: np.ndarray
    stable: np.ndarray     # (N, V, A)
    graspness: np.ndarray  # (N,)


class SceneLabeler:
    """Collision-aware labels and per-point graspness for objects placed among obstacles."""

    def __init__(self, cfg: LabelConfig | None = None, gripper: GripperGeometryConfig | None = None):
        self.cfg = cfg or LabelConfig()
        self.gripper = gripper or GripperGeometryConfig()

    def label(self, objects: list[SceneObject], labels: list[ObjectLabels],
              environment: np.ndarray) -> list[SceneObjectLabels]:
        """labels[i] belong to objects[i] (mesh frame); environment: (E, 3) world points of
        the bin, table or tank the gripper must not hit."""
        out = []
        for i, (obj, lab) in enumerate(zip(objects, labels)):
            R, t = obj.world_T_obj[:3, :3], obj.world_T_obj[:3, 3]
            pts = lab.points.astype(np.float64) @ R.T + t
            obstacles = np.concatenate([o.model for j, o in enumerate(objects) if j != i]
                                       + [np.asarray(environment, float).reshape(-1, 3)])
            rot = np.einsum("ij,vajk->vaik", R, lab.rotations())
            # The object's own labels stay the reference: the scene can only remove grasps.
            flat = (len(pts), -1, len(lab.depths))
            hit = scene_collisions(obstacles, pts, rot, lab.depths, lab.scores.reshape(flat) > 0,
                                   lab.widths.reshape(flat), lab.shifts.reshape(flat),
                                   self.gripper, self.cfg.neighbours).reshape(lab.scores.shape)
            scores = np.where(hit, 0.0, lab.scores).astype(np.float32)
            widths = np.where(scores > 0, lab.widths, 0.0).astype(np.float32)
            graspness = (scores > 0).reshape(len(pts), -1).mean(axis=1)
            out.append(SceneObjectLabels(pts, scores, widths, lab.stable, graspness))
        return out


def point_labels(cloud: np.ndarray, scene: list[SceneObjectLabels],
                 radius_m: float = 0.005) -> tuple[np.ndarray, np.ndarray]:
    """Per observed point (world): objectness (bool) and graspness, from the nearest label
    point of any object within radius_m."""
    cloud = np.asarray(cloud, float).reshape(-1, 3)
    if not scene:
        return np.zeros(len(cloud), bool), np.zeros(len(cloud))
    pts = np.concatenate([s.points for s in scene])
    gness = np.concatenate([s.graspness for s in scene])
    dist, idx = cKDTree(pts).query(cloud, distance_upper_bound=radius_m)
    near = np.isfinite(dist)
    return near, np.where(near, gness[np.minimum(idx, len(pts) - 1)], 0.0)


class GraspJudge:
    """Scores grasps on the true scene: force-closure mu on the object the pads close on,
    with the gripper colliding with nothing (inf: the grasp fails)."""

    def __init__(self, objects: list[SceneObject], environment: np.ndarray,
                 gripper: GripperGeometryConfig | None = None, neighbours: int = 512,
                 min_points: int = 4):
        self.objects = objects
        self.environment = np.asarray(environment, float).reshape(-1, 3)
        self.gripper = gripper or GripperGeometryConfig()
        self.neighbours, self.min_points = neighbours, min_points
        self._trees = [cKDTree(o.model) for o in objects]
        # What object i's grasps must not touch: every other object and the environment.
        self._obstacles = [np.concatenate([o.model for j, o in enumerate(objects) if j != i]
                                          + [self.environment]) for i in range(len(objects))]

    def judge(self, gg: GraspGroup) -> tuple[np.ndarray, np.ndarray]:
        """(G,) force-closure mu (inf: nothing between the pads, too wide, or a collision)
        and the object the pads close on (-1: none), for grasps in the world frame."""
        mu = np.full(len(gg), np.inf)
        held = np.full(len(gg), -1)
        reach = reach_m(self.gripper)
        for gi in range(len(gg)):
            t, R, d = gg.translations[gi], gg.rotation_matrices[gi], gg.depths[gi]
            # The object whose surface lies nearest the middle of the closing region.
            centre = t + R[:, 0] * (d - self.gripper.finger_length_m / 4)
            near = [(tree.query(centre)[0], i) for i, tree in enumerate(self._trees)]
            dist, i = min(near) if near else (np.inf, -1)
            if dist > reach:
                continue
            m, _, _ = run_kernel(self.objects[i].model, self.objects[i].model_normals, self._obstacles[i],
                                 t[None], R[None], np.array([d], float), self.neighbours,
                                 self.gripper, self.min_points)
            mu[gi] = float(m[0, 0, 0])
            held[gi] = i if np.isfinite(mu[gi]) else -1
        return mu, held


def precision_at_k(mu_sorted: np.ndarray, ks=(1, 10, 50),
                   thresholds=(0.2, 0.4, 0.6, 0.8, 1.0, 1.2)) -> dict[str, float]:
    """GraspNet's AP idea: fraction of the top-k grasps (best first) that hold at friction mu,
    averaged over the mu thresholds. A list shorter than k counts the missing as failures."""
    out = {}
    for k in ks:
        top = np.asarray(mu_sorted[:k], float)
        hits = [(top <= th).sum() / k for th in thresholds]
        out[str(k)] = float(np.mean(hits))
    return out
