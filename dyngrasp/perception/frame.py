"""The RGB-D frame every perception consumes, whether from the simulator or a real camera."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RGBDFrame:
    """One wrist-camera frame. depth is planar z (m, 0 = no return), OpenCV camera frame."""

    rgb: np.ndarray          # HxWx3 uint8
    depth: np.ndarray        # HxW float32 (m)
    K: np.ndarray            # 3x3 intrinsics (pixels)
    base_T_cam: np.ndarray   # 4x4 camera pose at capture (from the joint encoders)
    stamp_ns: int
    camera: str = "wrist"
