"""Whole-run percentiles of the daemon's loop durations."""

import numpy as np

from dyngrasp.service.durations import DurationHistogram


def test_percentiles_match_numpys_within_a_bin_and_the_tail_is_kept():
    rng = np.random.default_rng(0)
    values = rng.lognormal(np.log(250.0), 0.5, 20_000)
    h = DurationHistogram(bin_width=10.0, max_value=50_000.0)
    for v in values:
        h.add(v)
    for q in (50, 99):
        assert abs(h.percentile(q) - np.percentile(values, q)) <= 10.0
    h.add(1e9)                      # beyond the range: counted in the last bin, not lost
    assert h.total == 20_001 and h.percentile(100) >= 50_000.0


def test_no_percentile_before_the_first_value():
    assert DurationHistogram(1.0, 10.0).percentile(99) is None
