"""Self-contained HTML report of `eval grasps`: PNG plots next to an index.html.

Success per object kind, how the bins ended, and per bin the first frame's cloud seen from
above with its grasps drawn as closing segments (colour = score) and the executed one marked.
"""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

import numpy as np

from dyngrasp.eval.report import bar_chart, fmt, plt, save_figure

MAX_EXAMPLES = 12


def _kind(name: str) -> str:
    return re.sub(r"\d+$", "", name)


def _example_plot(path: Path, example, title: str) -> str:
    """Top-down (world x, y) view of a cloud with its grasps."""
    cloud, gg, k = example.cloud, example.grasps, example.executed
    fig, ax = plt.subplots(figsize=(4.5, 3.8))
    ax.scatter(cloud[:, 0], cloud[:, 1], c=np.clip(cloud[:, 3:6], 0, 1), s=2, linewidths=0)
    scores = gg.scores
    cmap = plt.get_cmap("viridis")
    top = scores.max() if len(scores) else 1.0
    for i in range(len(gg)):
        t, y, w = gg.translations[i], gg.rotation_matrices[i][:, 1], gg.widths[i]
        a, b = t - y * w / 2, t + y * w / 2
        ax.plot([a[0], b[0]], [a[1], b[1]], color=cmap(scores[i] / max(top, 1e-9)),
                lw=3.0 if i == k else 1.2, zorder=3 if i == k else 2)
    if 0 <= k < len(gg):
        ax.scatter(*gg.translations[k][:2], marker="x", color="red", s=60, zorder=4, label="executed")
        ax.legend(loc="upper right", fontsize=7)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return save_figure(fig, path)


def write_grasps_report(out_dir: Path, summary: dict, examples: list) -> Path:
    """index.html and its PNGs in out_dir; examples: (scene, GraspExample, success) triples."""
    out_dir.mkdir(parents=True, exist_ok=True)
    log = summary["attempt_log"]
    kinds = sorted({_kind(a["target"]) for a in log if a["target"]} | {"(nothing)"})
    tried = {k: 0 for k in kinds}
    won = {k: 0 for k in kinds}
    for a in log:
        k = _kind(a["target"]) if a["target"] else "(nothing)"
        tried[k] += 1
        won[k] += int(a["success"])
    images = [
        bar_chart(out_dir / "success_per_object.png", kinds, [won[k] / max(tried[k], 1) for k in kinds],
                  "attempt success by the object between the pads", "rate"),
        bar_chart(out_dir / "scene_endings.png", list(summary["scene_endings"]),
                  list(summary["scene_endings"].values()), "how each bin ended", "bins", "tab:orange"),
    ]
    shots = [_example_plot(out_dir / f"scene_{s:03d}.png", ex,
                           f"bin {s}: first attempt {'picked' if ok else 'failed'}")
             for s, ex, ok in examples[:MAX_EXAMPLES]]
    keys = ["detector", "object_source", "scenes", "objects", "attempts", "top1_success_rate",
            "attempt_success_rate", "object_success_rate", "completion_rate", "grasps_per_scene",
            "in_water", "seed"]
    rows = "".join(f"<tr><th>{k}</th><td>{html.escape(fmt(summary.get(k)))}</td></tr>" for k in keys)
    table = "".join(
        f"<tr><td>{k}</td><td>{tried[k]}</td><td>{won[k]}</td></tr>" for k in kinds)
    figures = {k: v for k, v in summary.items() if k != "attempt_log"}
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>dyngrasp grasp evaluation</title>
<style>body{{font-family:sans-serif;margin:2em}} td,th{{padding:2px 10px;text-align:left}} img{{margin:4px}}</style>
</head><body>
<h1>Grasp evaluation (bin picking)</h1>
<table>{rows}</table>
<h2>Per object kind</h2><table><tr><th>object</th><th>attempts</th><th>picked</th></tr>{table}</table>
{"".join(f'<img src="{n}" alt="{n}">' for n in images)}
<h2>First frame of each bin: grasps on the cloud (top-down, world frame)</h2>
{"".join(f'<img src="{n}" alt="{n}">' for n in shots)}
<h2>Figures</h2><pre>{html.escape(json.dumps(figures, indent=1))}</pre>
</body></html>
"""
    index = out_dir / "index.html"
    index.write_text(page)
    return index
