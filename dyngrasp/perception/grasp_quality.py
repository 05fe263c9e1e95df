"""What a parallel-jaw grasp does to the observed points: which lie between the fingers, where
the pads touch, force closure, collision of the 3-box gripper, and centering.

All functions work on points already expressed in candidate grasp frames (x approach, y closing,
z height; origin at the grasp point), batched as (G, K, 3) with a (G, K) validity mask, so that
one call scores many candidates. Fingers span x in [depth - finger_length, depth].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dyngrasp.config import GripperGeometryConfig


@dataclass(frozen=True)
class GraspEvaluation:
    """Per candidate (G,): usable, force-closure mu, opening width, centering shift along y,
    and the indices (into K) of the two contact points."""

    valid: np.ndarray
    mu: np.ndarray
    width: np.ndarray
    center_y: np.ndarray
    left: np.ndarray
    right: np.ndarray


def between_fingers(local: np.ndarray, mask: np.ndarray, depth: np.ndarray,
                    g: GripperGeometryConfig) -> np.ndarray:
    """(G, K) points inside the closing region of the fully opened gripper."""
    x, y, z = local[..., 0], local[..., 1], local[..., 2]
    d = depth[:, None]
    return (mask & (x <= d) & (x >= d - g.finger_length_m) & (np.abs(z) <= g.height_m / 2)
            & (np.abs(y) <= g.max_width_m / 2))


def collides(local: np.ndarray, mask: np.ndarray, depth: np.ndarray, width: np.ndarray,
             center_y: np.ndarray, g: GripperGeometryConfig) -> np.ndarray:
    """(G,) True when any point lies in a finger (placed at the grasp width, centred) or in the
    palm box behind the fingers."""
    x, z = local[..., 0], local[..., 2]
    y = local[..., 1] - center_y[:, None]
    d, half = depth[:, None], width[:, None] / 2
    fw = g.finger_width_m
    slab = mask & (np.abs(z) <= g.height_m / 2)
    along = (x <= d) & (x >= d - g.finger_length_m)
    finger = along & (np.abs(y) >= half) & (np.abs(y) <= half + fw)
    palm = (x < d - g.finger_length_m) & (x >= d - g.finger_length_m - fw) & (np.abs(y) <= half + fw)
    return (slab & (finger | palm)).any(axis=1)


def force_closure_mu(normals_local: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """(G,) smallest friction coefficient at which the two pads, squeezing along y, hold.

    A pad pushes along the closing axis; the contact holds when that force lies inside the
    friction cone about the surface normal: mu >= tan(angle(normal, y)). Normals are unsigned
    (a single view cannot tell inside from outside at a silhouette), so |cos| is used.
    """
    g = np.arange(len(left))
    cos_l = np.abs(normals_local[g, left, 1])
    cos_r = np.abs(normals_local[g, right, 1])
    cos = np.clip(np.minimum(cos_l, cos_r), 1e-6, 1.0)
    return np.sqrt(1.0 - cos * cos) / cos


def evaluate(local: np.ndarray, normals_local: np.ndarray, mask: np.ndarray, depth: np.ndarray,
             g: GripperGeometryConfig, min_points: int = 4,
             check_collision: bool = True) -> GraspEvaluation:
    """Contacts, width, centering and force closure of G candidates at once."""
    inside = between_fingers(local, mask, depth, g)
    count = inside.sum(axis=1)
    y = local[..., 1]
    y_lo = np.where(inside, y, np.inf)
    y_hi = np.where(inside, y, -np.inf)
    left, right = y_lo.argmin(axis=1), y_hi.argmax(axis=1)
    rows = np.arange(len(local))
    lo, hi = y[rows, left], y[rows, right]
    width = hi - lo + 2 * g.width_margin_m
    center_y = 0.5 * (lo + hi)          # gripper centering: both pads travel the same distance
    ok = (count >= min_points) & (width <= g.max_width_m) & (hi - lo > 0.003)
    width = np.where(ok, width, g.max_width_m)
    center_y = np.where(ok, center_y, 0.0)
    if check_collision:
        ok &= ~collides(local, mask, depth, width, center_y, g)
    mu = np.where(ok, force_closure_mu(normals_local, left, right), np.inf)
    return GraspEvaluation(ok, mu, width, center_y, left, right)
