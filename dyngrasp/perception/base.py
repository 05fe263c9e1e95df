"""The perception interface: an RGB-D frame in, grasps and one feature vector per grasp out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from dyngrasp.grasp import GraspGroup
from dyngrasp.perception.frame import RGBDFrame
from dyngrasp.perception.object_row import AXIS


POSE_DIM = 12   # every feature row ends with its grasp's pose: R row-major, then t


@dataclass(frozen=True)
class PerceptionResult:
    """Grasps in the camera frame (OpenCV) of the frame they came from, one feature row each."""

    grasps: GraspGroup
    features: np.ndarray      # (N, C)
    stamp_ns: int             # capture time of the frame
    base_T_cam: np.ndarray    # camera pose at capture
    compute_s: float = 0.0    # time perception took
    objects: np.ndarray | None = None   # (N, OBJECT_DIM) per grasp: its object (objects.py)

    def grasps_in_base(self) -> GraspGroup:
        return self.grasps.transform(self.base_T_cam)

    def objects_in_base(self) -> np.ndarray | None:
        """(N, OBJECT_DIM) per grasp, base frame: its object's observed centre, unit long axis
        (zeros where not elongated), extent and cut ends (`perception.objects`); None when the
        perception measures no objects."""
        if self.objects is None:
            return None
        R, t = self.base_T_cam[:3, :3], self.base_T_cam[:3, 3]
        return np.column_stack([self.objects[:, :3] @ R.T + t, self.objects[:, AXIS] @ R.T,
                                self.objects[:, AXIS.stop:]])


class Perception(Protocol):
    """Anything that turns a frame into grasps: oracle, analytic, learned."""

    name: str

    def detect(self, frame: RGBDFrame) -> PerceptionResult: ...
