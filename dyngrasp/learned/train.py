"""`dyngrasp train geometry`: GSNet's losses on the synthetic data, resumable.

Losses (GSNet): cross-entropy objectness; smooth-L1 graspness (object points), view scores,
grasp scores, widths (where a grasp holds) and stable scores (where any depth holds). Seeds
are drawn by FPS from the label-graspable points (the network's own graspness is not yet
worth following early on); the grasp head trains at each seed's predicted best view, or with
`explore_view_p` at a view drawn in proportion to its label, so it also learns views it does
not yet rank first.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Callable

import numpy as np
import torch
import torch.nn.functional as F

from dyngrasp.config import GeometryRecipeConfig, GeometryTrainConfig
from dyngrasp.exceptions import CheckpointError
from dyngrasp.learned.checkpoint import load_weights, resume_training, save_training_state, save_weights
from dyngrasp.learned.dataset import Frame, GeometryDataset
from dyngrasp.learned.network import GeometryNet, NetworkShape
from dyngrasp.learned.pipeline import encode, grasp_head, templates
from dyngrasp.learned.raster import VirtualCamera
from dyngrasp.learned.sampling import farthest_points

WEIGHTS = {"objectness": 1.0, "graspness": 10.0, "view": 10.0, "score": 15.0, "width": 10.0,
           "stable": 5.0}
SEED_GRASPNESS = 0.1   # label graspness (scaled) a training seed needs


def frame_losses(net: GeometryNet, data: GeometryDataset, frame: Frame, seeds_n: int,
                 explore_p: float, rng: np.random.Generator, camera: VirtualCamera) -> dict[str, torch.Tensor]:
    enc = encode(net, camera, frame.points, frame.colors)
    is_obj = torch.from_numpy(frame.obj >= 0)
    out = {"objectness": F.cross_entropy(enc.objectness, is_obj.long())}
    g = torch.from_numpy(frame.graspness)
    out["graspness"] = F.smooth_l1_loss(enc.graspness[is_obj], g[is_obj]) if is_obj.any() \
        else enc.graspness.sum() * 0
    cand = np.flatnonzero((frame.obj >= 0) & frame.region & (frame.graspness >= SEED_GRASPNESS))
    if len(cand) == 0:
        return out
    seeds = cand[farthest_points(frame.points[cand], seeds_n, rng)]
    lab = data.seed_labels(frame, seeds)
    views = net.views(enc.feats[torch.from_numpy(seeds)])
    out["view"] = F.smooth_l1_loss(views, torch.from_numpy(lab.views))
    chosen = views.detach().argmax(dim=1).numpy()
    explore = rng.uniform(size=len(seeds)) < explore_p
    for i in np.flatnonzero(explore):
        p = lab.views[i] ** 2
        if p.sum() > 0:
            chosen[i] = rng.choice(len(p), p=p / p.sum())
    approaches = -templates(data.views)[chosen]
    scores, widths, stable, _, _ = grasp_head(net, enc, seeds, approaches)
    m = np.arange(len(seeds))
    ls = torch.from_numpy(lab.scores[m, chosen])        # (M, A, D)
    lw = torch.from_numpy(lab.widths[m, chosen])
    lst = torch.from_numpy(lab.stable[m, chosen])       # (M, A)
    out["score"] = F.smooth_l1_loss(scores, ls)
    holds = ls > 0
    out["width"] = F.smooth_l1_loss(widths[holds] * 10, lw[holds] * 10) if holds.any() else widths.sum() * 0
    any_d = holds.any(dim=2)
    out["stable"] = F.smooth_l1_loss(torch.sigmoid(stable[any_d]), lst[any_d]) if any_d.any() \
        else stable.sum() * 0
    return out


def _total(losses: dict[str, torch.Tensor], weights: dict[str, float]) -> torch.Tensor:
    return sum(weights[k] * v for k, v in losses.items())


def evaluate(net: GeometryNet, data: GeometryDataset, frames: list[int], seeds_n: int,
             camera: VirtualCamera) -> dict[str, float]:
    """Mean losses on frames (no augmentation, predicted views only); `fit` calls it in eval
    mode without gradients."""
    sums: dict[str, float] = {}
    rng = np.random.default_rng(0)
    for f in frames:
        for k, v in frame_losses(net, data, data.frames[f], seeds_n, 0.0, rng, camera).items():
            sums[k] = sums.get(k, 0.0) + float(v)
    return {k: v / max(len(frames), 1) for k, v in sums.items()}


def fit(net: GeometryNet, cfg: GeometryRecipeConfig, out: Path, step_losses: Callable[[np.random.Generator], dict[str, torch.Tensor]],
        validate: Callable[[], dict[str, float]], rng: np.random.Generator, progress: bool = True,
        extra_weights: dict[str, float] | None = None) -> dict:
    """The training loop `train geometry` and `train distill` share: Adam at cfg.lr with poly
    decay over cfg.steps, one frame's losses (`step_losses(rng)`) a step, resuming from
    out/last.pt (rng then reseeded by the step), metrics to out/metrics.jsonl (validation at
    each checkpoint). The total loss weighs GSNet's terms by WEIGHTS and any others by
    extra_weights. Returns the last metrics."""
    weights = {**WEIGHTS, **(extra_weights or {})}
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: max(1 - s / cfg.steps, 0.0) ** cfg.poly_power)
    last = out / "last.pt"
    step = resume_training(last, net, opt, sched, progress)
    if step:
        rng = np.random.default_rng([cfg.seed, step])
    log = (out / "metrics.jsonl").open("a")
    t0 = time.perf_counter()
    running: dict[str, float] = {}
    metrics: dict = {}
    net.train()
    while step < cfg.steps:
        losses = step_losses(rng)
        loss = _total(losses, weights)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        step += 1
        for k, v in losses.items():
            running[k] = running.get(k, 0.0) + float(v.detach())
        running["n"] = running.get("n", 0) + 1
        if step % cfg.log_every == 0 or step == cfg.steps:
            n = running.pop("n")
            metrics = {"step": step, "lr": sched.get_last_lr()[0], "elapsed_s": time.perf_counter() - t0,
                       **{f"train_{k}": v / n for k, v in running.items()}}
            running = {}
            if step % cfg.checkpoint_every == 0 or step == cfg.steps:
                net.eval()
                with torch.no_grad():
                    metrics.update({f"val_{k}": v for k, v in validate().items()})
                net.train()
                save_training_state(last, net, opt, sched, step)
            log.write(json.dumps(metrics) + "\n")
            log.flush()
            if progress:
                shown = " ".join(f"{k[6:]} {v:.4f}" for k, v in metrics.items() if k.startswith("train_"))
                print(f"step {step}/{cfg.steps} ({metrics['elapsed_s']:.0f} s) {shown}", flush=True)
    log.close()
    return metrics


def start_run(cfg: GeometryRecipeConfig, init: str | None, shape: NetworkShape) -> tuple[Path, GeometryNet]:
    """The run folder (its config.json written) and the network, from `init`'s weights when
    given (their shape must be `shape`)."""
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    out = Path(cfg.out).expanduser()
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(cfg.model_dump(mode="json"), indent=2))
    net = GeometryNet(shape)
    if init is not None:
        start, _ = load_weights(init)
        if start.shape != shape:
            raise CheckpointError(f"{init}: network shape {start.shape} differs from the data's {shape}")
        net.load_state_dict(start.state_dict())
    return out, net


def train(cfg: GeometryTrainConfig, progress: bool = True, export: Path | None = None) -> dict:
    """Trains (from `cfg.init`'s weights when given; resuming from out/last.pt when there),
    writes out/metrics.jsonl and checkpoints, and, with `export`, the inference weights there.
    Returns the last metrics."""
    data = GeometryDataset([Path(d).expanduser() for d in cfg.data])
    camera = VirtualCamera()
    out, net = start_run(cfg, cfg.init, NetworkShape(views=data.views, angles=data.angles,
                                                     depths=data.depth_count))
    rng = np.random.default_rng(cfg.seed)
    order = rng.permutation(len(data.frames))
    val = order[: min(cfg.validation_frames, len(order) - 1)].tolist()
    train_frames = order[len(val):]

    def step_losses(rng: np.random.Generator) -> dict[str, torch.Tensor]:
        f = data.frames[int(train_frames[rng.integers(len(train_frames))])]
        return frame_losses(net, data, data.augmented(f, rng, cfg), cfg.seeds, cfg.explore_view_p,
                            rng, camera)

    metrics = fit(net, cfg, out, step_losses, lambda: evaluate(net, data, val, cfg.seeds, camera),
                  rng, progress)
    if export is not None:
        save_weights(export, net, {"depths_m": data.depths.tolist(),
                                   "data": [m.get("data") for m in data.manifests],
                                   "frames": len(data.frames),
                                   "recipe": cfg.model_dump(mode="json"), "metrics": metrics})
    return metrics
