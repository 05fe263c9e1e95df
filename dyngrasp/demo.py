"""In-process fish-catching demo: Algorithm 1 on the servo stack in the simulated tank.

Runs one `eval catch` episode and narrates what the controller does. Perception is the
`oracle` until the grasp perception issues land; the demo says so.
"""

from __future__ import annotations

from dyngrasp.config import CellConfig
from dyngrasp.eval.catch import CatchEpisode, with_overrides
from dyngrasp.eval.reporting import emit, progress


def run_demo(cfg: CellConfig, seed: int = 0, duration_s: float = 60.0, fish: int = 3) -> int:
    """Catch `fish` fish (or stop after `duration_s` simulated seconds) and print a summary."""
    cfg = with_overrides(cfg, count=fish)
    c = cfg.controller
    progress(f"dyngrasp demo: {fish} fish, seed {seed}, perception={c.perception} "
             f"tracker={c.tracker} predictor={c.predictor}, up to {duration_s:.0f} s simulated")
    if c.perception == "oracle":
        progress("  (oracle perception reads simulator truth: an upper bound, not the product)")
    summary = CatchEpisode(cfg, seed, duration_s, narrate=True).run().summary()
    summary.pop("time_to_grasp_s")
    emit(summary, False, "demo done")
    return 0
