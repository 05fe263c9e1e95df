"""L515-like depth noise, applied to a clean planar depth image (m). Seeded through the caller's rng."""

from __future__ import annotations

import numpy as np

from dyngrasp.config import CameraNoiseConfig


def incidence_cos(depth: np.ndarray, K: np.ndarray) -> np.ndarray:
    """|cos| of the angle between each pixel's viewing ray and the surface normal.

    From planar depth Z(u, v): with ray r = ((u-cx)/fx, (v-cy)/fy, 1) the (scaled) normal is
    n = (-fx Zu, -fy Zv, Z + fx Zu rx + fy Zv ry) and n . r = Z, so cos = Z / (|n| |r|).
    """
    h, w = depth.shape
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    rx = ((np.arange(w, dtype=np.float32) - cx) / fx)[None, :]
    ry = ((np.arange(h, dtype=np.float32) - cy) / fy)[:, None]
    zu = np.zeros_like(depth)
    zv = np.zeros_like(depth)
    zu[:, :-1] = depth[:, 1:] - depth[:, :-1]
    zv[:-1] = depth[1:] - depth[:-1]
    a, b = fx * zu, fy * zv
    nz = depth + a * rx + b * ry
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = depth / np.sqrt((a * a + b * b + nz * nz) * (rx * rx + ry * ry + 1.0))
    return np.nan_to_num(np.abs(cos), nan=0.0)


class L515Noise:
    """Distance-dependent Gaussian noise, per-frame bias, grazing/low-return/water dropouts and
    flying pixels at depth edges. Dropped pixels read 0, as on the real sensor."""

    def __init__(self, cfg: CameraNoiseConfig, rng: np.random.Generator):
        self.cfg, self.rng = cfg, rng

    def apply(self, depth: np.ndarray, K: np.ndarray,
              below_water: np.ndarray | None = None) -> np.ndarray:
        """Noisy copy of a clean depth image (m; 0 = no return). below_water masks pixels whose
        surface lies under the water (they return weakly)."""
        cfg, rng = self.cfg, self.rng
        out = depth.astype(np.float32).copy()
        if not cfg.enabled:
            return out
        valid = out > 0
        cos = incidence_cos(out, K)

        # Flying pixels: at a depth edge the return mixes both sides.
        dz = np.maximum(np.abs(np.diff(out, axis=1, prepend=out[:, :1])),
                        np.abs(np.diff(out, axis=0, prepend=out[:1, :])))
        edge = valid & (dz > cfg.edge_threshold_m)
        fly = edge & (rng.random(out.shape, dtype=np.float32) < cfg.flying_pixel_prob)
        if fly.any():
            near = np.minimum(out, np.roll(out, 1, axis=1))
            far = np.maximum(out, np.roll(out, 1, axis=1))
            mix = rng.random(int(fly.sum())).astype(np.float32)
            out[fly] = near[fly] + mix * (far[fly] - near[fly])

        sigma = cfg.sigma_base_m + cfg.sigma_quadratic * out ** 2
        out += rng.standard_normal(out.shape, dtype=np.float32) * sigma.astype(np.float32)
        out += np.float32(rng.normal(0.0, cfg.bias_sigma_m))

        drop = rng.random(out.shape, dtype=np.float32) < cfg.random_dropout
        drop |= cos < np.cos(np.radians(cfg.grazing_dropout_deg))
        if below_water is not None:
            drop |= below_water & (rng.random(out.shape, dtype=np.float32) < cfg.water_dropout)
        out[drop | ~valid] = 0.0
        return out
