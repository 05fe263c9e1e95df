"""Approach views on the unit sphere (GraspNet's 300 Fibonacci views)."""

from __future__ import annotations

import numpy as np


def fibonacci_views(n: int = 300) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere; a grasp's approach is -view."""
    if n < 1:
        raise ValueError(f"need at least one view, got {n}")
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(1.0 - z * z)
    phi = i * np.pi * (3.0 - np.sqrt(5.0))
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
