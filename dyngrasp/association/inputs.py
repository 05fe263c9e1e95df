"""What the association network reads per grasp, gathered from one pass of the geometry
module: seed feature, grasp feature, colour cylinder group, pose. Camera frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dyngrasp.grasp import GraspGroup
from dyngrasp.learned.sampling import cylinder_groups


@dataclass(frozen=True)
class AssociationInputs:
    """Per grasp: seed (M, 64), grasp (M, 256), color (M, K, 6: xyz in the grasp frame /
    GROUP_RADIUS_M, rgb in [0, 1]), pose (M, 12: R row-major, t in m); float32."""

    seed: np.ndarray
    grasp: np.ndarray
    color: np.ndarray
    pose: np.ndarray

    def __len__(self) -> int:
        return len(self.pose)

    def __getitem__(self, idx) -> AssociationInputs:
        return AssociationInputs(self.seed[idx], self.grasp[idx], self.color[idx], self.pose[idx])

    @staticmethod
    def empty(seed: int = 64, grasp: int = 256, k: int = 16) -> AssociationInputs:
        z = np.zeros
        return AssociationInputs(z((0, seed), np.float32), z((0, grasp), np.float32),
                                 z((0, k, 6), np.float32), z((0, 12), np.float32))


def pose_rows(grasps: GraspGroup) -> np.ndarray:
    """(M, 12) R row-major then t, float32."""
    return grasps.pose_params().astype(np.float32)


def color_groups(points: np.ndarray, colors: np.ndarray, group_idx: np.ndarray,
                 grasps: GraspGroup, k: int) -> np.ndarray:
    """(M, k, 6) the paper's colour grouping: the k group-cloud points in a cylinder along each
    grasp's approach, their offsets in the grasp frame and their colours."""
    if len(grasps) == 0:
        return np.zeros((0, k, 6), np.float32)
    nb, local = cylinder_groups(points, group_idx, grasps.translations,
                                grasps.rotation_matrices, k)
    rgb = colors[group_idx[nb]].astype(np.float32)
    return np.concatenate([local, rgb], axis=2)
