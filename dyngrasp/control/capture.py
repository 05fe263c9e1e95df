"""Will the jaws capture the target? The chance that a body (centre, yaw and their covariance,
base frame, horizontal) lies between a top-down parallel gripper's pads when they meet it.

Seen from above, the open jaws are a slot: `opening` wide along the closing axis, the pads'
length along the jaw. The body is an ellipse of `length` x `width` (a fish's outline); at yaw
phi to the closing axis it spans 2 sqrt((length/2)^2 cos^2 phi + (width/2)^2 sin^2 phi) along
that axis. It is captured when all of that fits inside the opening, and when its middle
(`middle_fraction` of its extent along the jaw) overlaps the pads, so that they squeeze the body
and not the tip of its tail. A body along the closing axis does not fit at all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_SAMPLES = np.random.default_rng(0).standard_normal((512, 3))   # fixed draws: repeatable answers


@dataclass(frozen=True)
class Jaws:
    """The pads at contact (base frame): TCP position xy (m), the closing axis' yaw (rad), the
    opening between the pads (m) and their length along the jaw (m)."""

    xy: np.ndarray
    closing_yaw: float
    opening_m: float
    pad_length_m: float


@dataclass(frozen=True)
class Body:
    """The target at contact: centre xy (m) and long-axis yaw (rad), their 3x3 covariance
    (m^2, m rad, rad^2), and its length and width seen from above (m)."""

    xy: np.ndarray
    yaw: float
    covariance: np.ndarray
    length_m: float
    width_m: float


def capture_probability(jaws: Jaws, body: Body, middle_fraction: float = 0.5) -> float:
    """Fraction of the body's distribution the jaws would close on (0..1)."""
    cov = 0.5 * (body.covariance + body.covariance.T)
    # A tiny floor keeps the factor real for an exact (truth) target.
    L = np.linalg.cholesky(cov + np.diag([1e-10, 1e-10, 1e-10]))
    draws = np.array([*body.xy, body.yaw]) + _SAMPLES @ L.T
    c = np.array([np.cos(jaws.closing_yaw), np.sin(jaws.closing_yaw)])
    n = np.array([-c[1], c[0]])
    d = draws[:, :2] - jaws.xy
    phi = draws[:, 2] - jaws.closing_yaw
    cos2, sin2 = np.cos(phi) ** 2, np.sin(phi) ** 2
    span_closing = np.sqrt(body.length_m ** 2 * cos2 + body.width_m ** 2 * sin2)
    span_jaw = np.sqrt(body.length_m ** 2 * sin2 + body.width_m ** 2 * cos2)
    fits = np.abs(d @ c) + 0.5 * span_closing <= 0.5 * jaws.opening_m
    on_pads = np.abs(d @ n) <= 0.5 * (jaws.pad_length_m + middle_fraction * span_jaw)
    return float(np.mean(fits & on_pads))
