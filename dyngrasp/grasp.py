"""Grasp / GraspGroup in graspnetAPI's layout, without depending on graspnetAPI.

Row of 17 floats: [score, width, height, depth, R (9, row-major), t (3), object_id].
Grasp frame: x = approach, y = closing (width), z = height; t is the grasp point and the
fingertips reach `depth` further along x. Executing a grasp: robots/gripper.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


GRASP_ARRAY_LEN = 17


class GraspGroup:
    """N grasps as an (N, 17) float array, with graspnetAPI's accessors."""

    def __init__(self, array: np.ndarray | None = None):
        array = np.zeros((0, GRASP_ARRAY_LEN)) if array is None else np.asarray(array, np.float64)
        if array.ndim != 2 or array.shape[1] != GRASP_ARRAY_LEN:
            raise ValueError(f"GraspGroup needs an (N, {GRASP_ARRAY_LEN}) array, got {array.shape}")
        self.grasp_group_array = array

    @classmethod
    def from_poses(cls, poses: np.ndarray, scores, widths, depths, heights=0.02,
                   object_ids=-1) -> GraspGroup:
        """Build from (N, 4, 4) grasp poses and per-grasp scalars (or broadcastable scalars)."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
        n = len(poses)
        arr = np.zeros((n, GRASP_ARRAY_LEN))
        arr[:, 0] = np.broadcast_to(scores, n)
        arr[:, 1] = np.broadcast_to(widths, n)
        arr[:, 2] = np.broadcast_to(heights, n)
        arr[:, 3] = np.broadcast_to(depths, n)
        arr[:, 4:13] = poses[:, :3, :3].reshape(n, 9)
        arr[:, 13:16] = poses[:, :3, 3]
        arr[:, 16] = np.broadcast_to(object_ids, n)
        return cls(arr)

    def __len__(self) -> int:
        return len(self.grasp_group_array)

    def __getitem__(self, index) -> GraspGroup:
        if isinstance(index, (int, np.integer)):
            return GraspGroup(self.grasp_group_array[index][None])
        return GraspGroup(self.grasp_group_array[index])

    def __repr__(self) -> str:
        return f"GraspGroup({len(self)} grasps)"

    @property
    def scores(self) -> np.ndarray:
        return self.grasp_group_array[:, 0]

    @property
    def widths(self) -> np.ndarray:
        return self.grasp_group_array[:, 1]

    @property
    def heights(self) -> np.ndarray:
        return self.grasp_group_array[:, 2]

    @property
    def depths(self) -> np.ndarray:
        return self.grasp_group_array[:, 3]

    @property
    def rotation_matrices(self) -> np.ndarray:
        return self.grasp_group_array[:, 4:13].reshape(-1, 3, 3)

    @property
    def translations(self) -> np.ndarray:
        return self.grasp_group_array[:, 13:16]

    @property
    def object_ids(self) -> np.ndarray:
        return self.grasp_group_array[:, 16].astype(int)

    def pose_params(self) -> np.ndarray:
        """(N, 12) R row-major then t: the pose part of graspnetAPI's row."""
        return self.grasp_group_array[:, 4:16]

    def poses(self) -> np.ndarray:
        """(N, 4, 4) grasp poses in the frame the group is expressed in."""
        T = np.tile(np.eye(4), (len(self), 1, 1))
        T[:, :3, :3] = self.rotation_matrices
        T[:, :3, 3] = self.translations
        return T

    def transform(self, a_T_b: np.ndarray) -> GraspGroup:
        """The same grasps expressed in frame a, given in frame b."""
        arr = self.grasp_group_array.copy()
        R, t = a_T_b[:3, :3], a_T_b[:3, 3]
        arr[:, 4:13] = (R[None] @ self.rotation_matrices).reshape(-1, 9)
        arr[:, 13:16] = self.translations @ R.T + t
        return GraspGroup(arr)

    def sort_by_score(self, reverse: bool = False) -> GraspGroup:
        """Highest score first (lowest first with reverse=True), as graspnetAPI."""
        order = np.argsort(self.scores)
        if not reverse:
            order = order[::-1]
        return GraspGroup(self.grasp_group_array[order])

    def nms_indices(self, translation_thresh: float = 0.03,
                    rotation_thresh: float = np.radians(30), max_keep: int | None = None) -> np.ndarray:
        """Indices (into self, best first) that greedy NMS keeps: the best grasp of every
        3 cm / 30 deg cluster, as graspnetAPI's nms."""
        order = np.argsort(-self.scores, kind="stable")
        R = self.rotation_matrices[order].reshape(-1, 9)
        t = self.translations[order]
        cos_thresh = 2.0 * np.cos(rotation_thresh) + 1.0   # trace(Ri^T Rj) above: closer
        suppressed = np.zeros(len(order), dtype=bool)
        keep: list[int] = []
        for i in range(len(order)):
            if suppressed[i]:
                continue
            keep.append(i)
            if max_keep is not None and len(keep) >= max_keep:
                break
            # Everything this grasp covers is suppressed at once: one pass per kept grasp.
            suppressed |= (np.linalg.norm(t - t[i], axis=1) <= translation_thresh) \
                & (R @ R[i] >= cos_thresh)
        return order[np.asarray(keep, dtype=int)]

    def nms(self, translation_thresh: float = 0.03, rotation_thresh: float = np.radians(30)) -> GraspGroup:
        """Greedy non-maximum suppression: keep the best grasp of every 3 cm / 30 deg cluster."""
        return self[self.nms_indices(translation_thresh, rotation_thresh)]

    def save_npy(self, path: str | Path) -> None:
        np.save(path, self.grasp_group_array)

    @classmethod
    def from_npy(cls, path: str | Path) -> GraspGroup:
        return cls(np.load(path))
