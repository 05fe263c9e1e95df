"""A camera-frame cloud drawn onto a small virtual pinhole image, so a 2D encoder-decoder
can give every point a feature (the point reads its pixel back, bilinearly).

Any cloud in the camera frame (OpenCV: z forward) works, whatever camera made it; the
nearest point wins a pixel (a z-buffer), so points hidden behind others still read the
features of what is in front of them, as a real camera would see.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

IMAGE_CHANNELS = 7   # x, y, z - median z, r, g, b, occupied


@dataclass(frozen=True)
class VirtualCamera:
    """Pinhole of the raster: height x width pixels, vertical field of view (deg)."""

    height: int = 120
    width: int = 160
    fovy_deg: float = 60.0

    @property
    def focal(self) -> float:
        return 0.5 * self.height / np.tan(np.radians(self.fovy_deg) / 2)

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 2) continuous pixel coordinates (u right, v down) of camera-frame points."""
        z = np.maximum(points[:, 2], 1e-3)
        f = self.focal
        return np.column_stack([f * points[:, 0] / z + 0.5 * self.width,
                                f * points[:, 1] / z + 0.5 * self.height])

    def rasterize(self, points: np.ndarray, colors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(IMAGE_CHANNELS, H, W) float32 image and (N, 2) pixel coordinates of each point,
        normalised to [-1, 1] for `torch.nn.functional.grid_sample`."""
        uv = self.project(points)
        iu = np.clip(uv[:, 0].astype(np.int64), 0, self.width - 1)
        iv = np.clip(uv[:, 1].astype(np.int64), 0, self.height - 1)
        img = np.zeros((IMAGE_CHANNELS, self.height, self.width), np.float32)
        z_ref = float(np.median(points[:, 2])) if len(points) else 0.0
        # Farthest first, so the nearest point of each pixel is written last and stays.
        order = np.argsort(-points[:, 2], kind="stable")
        u, v = iu[order], iv[order]
        p = points[order]
        img[0, v, u] = p[:, 0]
        img[1, v, u] = p[:, 1]
        img[2, v, u] = p[:, 2] - z_ref
        img[3:6, v, u] = colors[order].T
        img[6, v, u] = 1.0
        grid = np.column_stack([2 * uv[:, 0] / self.width - 1, 2 * uv[:, 1] / self.height - 1])
        return img, np.clip(grid, -1, 1).astype(np.float32)
