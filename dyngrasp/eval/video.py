"""`--video FILE.mp4`: the tank from outside beside the wrist view, grasps drawn in.

Green dots: the grasps perception found in the wrist frame; red square: the grasp the
controller tracks. Rendered offscreen with MuJoCo, written with imageio-ffmpeg.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from dyngrasp.exceptions import DyngraspError


def _writer(path: Path, fps: float):
    try:
        import imageio.v2 as imageio
    except ImportError:
        raise DyngraspError("--video needs imageio and imageio-ffmpeg: "
                            "pip install 'dyngrasp[video]'") from None
    path.parent.mkdir(parents=True, exist_ok=True)
    return imageio.get_writer(str(path), fps=fps, codec="libx264", macro_block_size=8)


def _dots(img: np.ndarray, uv: np.ndarray, colour, half: int) -> None:
    h, w = img.shape[:2]
    for u, v in np.round(uv).astype(int):
        if 0 <= u < w and 0 <= v < h:
            img[max(v - half, 0):v + half + 1, max(u - half, 0):u + half + 1] = colour


class CatchVideo:
    """Appends one side-by-side frame per perception result."""

    def __init__(self, path: Path, model: mujoco.MjModel, lookat_xyz, fps: float, height: int = 360):
        self.height = height
        self._renderer = mujoco.Renderer(model, height, height * 4 // 3)
        self._cam = mujoco.MjvCamera()
        self._cam.lookat[:] = lookat_xyz
        self._cam.distance, self._cam.azimuth, self._cam.elevation = 1.9, 150.0, -35.0
        self._writer = _writer(path, fps)
        self.frames = 0

    def add(self, data: mujoco.MjData, rgb: np.ndarray, K: np.ndarray, grasps_cam: np.ndarray,
            tracked_cam: np.ndarray | None) -> None:
        """data: the physics now; rgb, K: the wrist frame; grasp centres in its camera frame."""
        self._renderer.update_scene(data, self._cam)
        outside = self._renderer.render()
        scale = self.height / rgb.shape[0]
        rows = (np.arange(self.height) / scale).astype(int)
        cols = (np.arange(int(rgb.shape[1] * scale)) / scale).astype(int)
        wrist = rgb[rows][:, cols].copy()

        def project(p):
            p = np.atleast_2d(p)
            p = p[p[:, 2] > 1e-3]
            return scale * np.column_stack([K[0, 0] * p[:, 0] / p[:, 2] + K[0, 2],
                                            K[1, 1] * p[:, 1] / p[:, 2] + K[1, 2]])

        if len(grasps_cam):
            _dots(wrist, project(grasps_cam), (40, 220, 60), 2)
        if tracked_cam is not None:
            _dots(wrist, project(tracked_cam), (230, 30, 30), 5)
        self._writer.append_data(np.concatenate([outside, wrist], axis=1))
        self.frames += 1

    def close(self) -> None:
        self._writer.close()
        self._renderer.close()
