"""Percentiles of a long-running loop's durations since start, in constant memory and time."""

from __future__ import annotations

import math

import numpy as np


class DurationHistogram:
    """Durations counted in fixed bins of `bin_width` up to `max_value` (longer ones in the
    last bin), in whatever unit they are added in: a daemon's percentiles over its whole run,
    not over a recent window, with an O(1) `add` inside a 2 ms loop."""

    def __init__(self, bin_width: float, max_value: float):
        self.bin_width = bin_width
        self.counts = np.zeros(int(np.ceil(max_value / bin_width)) + 1, dtype=np.int64)
        self.total = 0

    def add(self, value: float) -> None:
        self.counts[min(max(int(value / self.bin_width), 0), len(self.counts) - 1)] += 1
        self.total += 1

    def percentile(self, q: float) -> float | None:
        """The upper edge of the bin holding the q-th percentile; None before any add."""
        if self.total == 0:
            return None
        rank = max(1, math.ceil(q * self.total / 100 - 1e-9))   # no rank up from rounding
        k = int(np.searchsorted(np.cumsum(self.counts), rank))
        return (k + 1) * self.bin_width
