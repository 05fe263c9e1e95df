"""L515-like depth noise, applied to a clean planar depth image (m). Seeded through the caller's rng."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from dyngrasp.config import CameraNoiseConfig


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
        clean = np.ascontiguousarray(depth, dtype=np.float32)
        if not cfg.enabled:
            return clean.copy()
        below = np.zeros(clean.shape, dtype=np.bool_) if below_water is None else below_water
        # numpy draws the random fields (fast in bulk); the kernel does the per-pixel rest.
        u_edge = rng.random(clean.shape, dtype=np.float32)
        u_drop = rng.random(clean.shape, dtype=np.float32)
        gauss = rng.standard_normal(clean.shape, dtype=np.float32)
        bias = float(rng.normal(0.0, cfg.bias_sigma_m))
        return _noisy(clean, np.ascontiguousarray(below), u_edge, u_drop, gauss,
                      float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]),
                      cfg.sigma_base_m, cfg.sigma_quadratic, bias,
                      float(np.cos(np.radians(cfg.grazing_dropout_deg))), cfg.random_dropout,
                      cfg.water_dropout, cfg.flying_pixel_prob, cfg.edge_threshold_m)


@njit(cache=True)
def _noisy(clean, below, u_edge, u_drop, gauss, fx, fy, cx, cy, sigma_base, sigma_quadratic,
           bias, cos_grazing, random_dropout, water_dropout, flying_prob, edge_threshold):
    """One pass over the pixels (numba: as numpy temporaries this took 4 ms a frame).

    Incidence from planar depth Z(u, v) and its right and lower neighbours: with the ray
    r = ((u-cx)/fx, (v-cy)/fy, 1) the (scaled) normal is n = (-fx Zu, -fy Zv, Z + fx Zu rx +
    fy Zv ry) and n . r = Z, so |cos| = Z / (|n| |r|). Flying pixels: where the
    depth jumps to the left or upper neighbour, the return may mix this pixel's depth with its
    left neighbour's. One uniform per pixel decides a flying pixel and its mix (u / p is
    uniform given u < p), another the low-return then the under-water dropout."""
    h, w = clean.shape
    out = np.zeros_like(clean)
    for v in range(h):
        ry = (v - cy) / fy
        for u in range(w):
            z = clean[v, u]
            if z <= 0.0:
                continue
            rx = (u - cx) / fx
            a = fx * (clean[v, u + 1] - z) if u + 1 < w else 0.0
            b = fy * (clean[v + 1, u] - z) if v + 1 < h else 0.0
            nz = z + a * rx + b * ry
            cos = abs(z / math.sqrt((a * a + b * b + nz * nz) * (rx * rx + ry * ry + 1.0)))
            r = u_drop[v, u]
            if cos < cos_grazing or r < random_dropout:
                continue
            if below[v, u] and (r - random_dropout) / (1.0 - random_dropout) < water_dropout:
                continue
            left = clean[v, u - 1] if u > 0 else z
            up = clean[v - 1, u] if v > 0 else z
            e = u_edge[v, u]
            if max(abs(z - left), abs(z - up)) > edge_threshold and e < flying_prob:
                near, far = min(z, left), max(z, left)
                z = near + (e / flying_prob) * (far - near)
            out[v, u] = z + gauss[v, u] * (sigma_base + sigma_quadratic * z * z) + bias
    return out
