"""The perception interface: an RGB-D frame in, grasps and one feature vector per grasp out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from dyngrasp.grasp import GraspGroup
from dyngrasp.perception.frame import RGBDFrame


POSE_DIM = 12   # every feature row ends with its grasp's pose: R row-major, then t


@dataclass(frozen=True)
class PerceptionResult:
    """Grasps in the camera frame (OpenCV) of the frame they came from, one feature row each."""

    grasps: GraspGroup
    features: np.ndarray      # (N, C)
    stamp_ns: int             # capture time of the frame
    base_T_cam: np.ndarray    # camera pose at capture
    compute_s: float = 0.0    # time perception took

    def grasps_in_base(self) -> GraspGroup:
        return self.grasps.transform(self.base_T_cam)


class Perception(Protocol):
    """Anything that turns a frame into grasps: oracle, analytic, learned."""

    name: str

    def detect(self, frame: RGBDFrame) -> PerceptionResult: ...
