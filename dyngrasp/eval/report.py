"""Self-contained HTML reports of fish catching: PNG plots next to an index.html.

Success per episode, failure causes, time-to-grasp histogram, and per attempt a top-down plot
of the tracked fish's and the TCP's paths with the trigger point and the predicted grasp.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")            # files only, never a display
import matplotlib.pyplot as plt  # noqa: E402

from dyngrasp.eval.referee import FAILURE_CAUSES, EpisodeResult  # noqa: E402

MAX_ATTEMPT_PLOTS = 24

def save_figure(fig, path: Path) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path.name

def bar_chart(path: Path, labels, values, title: str, ylabel: str, colour: str = "tab:blue") -> str:
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.bar([str(x) for x in labels], values, color=colour)
    ax.set_title(title)
    ax.set_ylabel(ylabel)
    ax.tick_params(axis="x", labelrotation=30)
    return save_figure(fig, path)

def _attempt_plot(path: Path, ep: EpisodeResult, k: int) -> str:
    a = ep.attempts[k]
    t, tcp, fish = ep.trace.window(a.track_started_s, (a.closed_s or a.started_s) + 0.5)
    fig, ax = plt.subplots(figsize=(4, 4))
    if len(t):
        ax.plot(fish[:, a.fish, 0], fish[:, a.fish, 1], "-", color="tab:orange", label=f"fish {a.fish}")
        ax.plot(tcp[:, 0], tcp[:, 1], "-", color="tab:blue", label="TCP")
        ax.plot(*fish[0, a.fish], "o", color="tab:orange", ms=4)
        ax.plot(*tcp[0], "o", color="tab:blue", ms=4)
    if a.trigger_tcp_xy is not None:
        ax.plot(*a.trigger_tcp_xy, "x", color="black", ms=9, label="trigger")
    if a.goal_xy is not None:
        ax.plot(*a.goal_xy, "*", color="tab:green", ms=11, label="predicted grasp")
    outcome = "caught" if a.caught else a.cause
    ax.set_title(f"seed {ep.seed}, attempt {k + 1}: {outcome}", fontsize=9)
    ax.set_xlabel("x (m, base)")
    ax.set_ylabel("y (m, base)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7, loc="best")
    return save_figure(fig, path)

def write_catch_report(out_dir: Path, summary: dict, episodes: list[EpisodeResult]) -> Path:
    """index.html and its PNGs in out_dir; returns the index path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    per = summary["per_episode"]
    images = [
        bar_chart(out_dir / "success_per_episode.png", [e["seed"] for e in per],
              [e["attempt_success_rate"] for e in per], "attempt success per episode (by seed)", "rate"),
        bar_chart(out_dir / "failures.png", FAILURE_CAUSES, [summary["failures"][c] for c in FAILURE_CAUSES],
              "failed attempts by cause", "attempts", "tab:red"),
    ]
    ttg = [t for e in per for t in e["time_to_grasp_s"]]
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.hist(ttg, bins=max(5, min(30, len(ttg))), color="tab:green")
    ax.set_title("time to grasp (track start -> fingers closed)")
    ax.set_xlabel("s")
    images.append(save_figure(fig, out_dir / "time_to_grasp.png"))
    attempt_images = []
    for ep in episodes:
        for k in range(len(ep.attempts)):
            if len(attempt_images) < MAX_ATTEMPT_PLOTS and ep.trace is not None:
                attempt_images.append(_attempt_plot(out_dir / f"attempt_{ep.seed}_{k + 1:02d}.png", ep, k))
    keys = ["episodes", "attempts", "catches", "attempt_success_rate", "object_success_rate",
            "fish_per_min", "time_to_grasp_s_median", "time_to_grasp_s_p90", "hunt_time_s_median",
            "lost_tracks", "perception", "tracker", "predictor", "fish", "seed"]
    rows = "".join(f"<tr><th>{k}</th><td>{html.escape(fmt(summary.get(k)))}</td></tr>" for k in keys)
    imgs = "".join(f'<img src="{name}" alt="{name}">' for name in images)
    attempts = "".join(f'<img src="{name}" alt="{name}" width="320">' for name in attempt_images)
    more = len([a for e in episodes for a in e.attempts]) - len(attempt_images)
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>dyngrasp fish catching</title>
<style>body{{font-family:sans-serif;margin:2em}} td,th{{padding:2px 10px;text-align:left}} img{{margin:4px}}</style>
</head><body>
<h1>Fish catching</h1>
<table>{rows}</table>
<h2>Episodes</h2>{imgs}
<h2>Attempts (top-down, base frame)</h2>{attempts}
{f"<p>{more} more attempts not drawn.</p>" if more > 0 else ""}
<h2>Figures</h2><pre>{html.escape(json.dumps({k: v for k, v in summary.items() if k != "per_episode"}, indent=1))}</pre>
</body></html>
"""
    index = out_dir / "index.html"
    index.write_text(page)
    return index

def fmt(v) -> str:
    return f"{v:.3f}" if isinstance(v, float) else str(v)
