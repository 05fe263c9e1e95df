"""`dyngrasp train association`: the paper's recipe with the geometry module frozen. Its dense
grasps on every training cloud are computed once (out/pairs.npz), then the association network
trains on pairs of them with the supervised contrastive loss.

Augmentations act on what the frozen module already produced: objects removed from both clouds
of a pair, the pair turned and moved together, colours jittered per cloud.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from dyngrasp.data.association_pairs import PairSet, build_pairs, load_pairs, save_pairs
from dyngrasp.association.distance import grasp_distances
from dyngrasp.association.embedder import FORMAT
from dyngrasp.association.inputs import AssociationInputs
from dyngrasp.association.loss import correspondence, supervised_contrastive
from dyngrasp.association.network import AssociationNet, AssociationShape
from dyngrasp.config import AssociationTrainConfig, CellConfig
from dyngrasp.learned.checkpoint import resume_training, save_training_state, save_weights

PAIR_KEYS = ("data", "geometry_weights", "fish_sequences", "fish_duration_s", "fish_colors", "seed")


def pairs_for(cfg: AssociationTrainConfig, cell: CellConfig, progress: bool) -> PairSet:
    """The cached pairs in out/pairs.npz when they were made from the same inputs, else new ones."""
    out = Path(cfg.out).expanduser()
    path, key_path = out / "pairs.npz", out / "pairs.json"
    key = {k: getattr(cfg, k) for k in PAIR_KEYS}
    if path.exists() and key_path.exists() and json.loads(key_path.read_text()) == key:
        return load_pairs(path)
    t0 = time.perf_counter()
    ps = build_pairs(cfg, cell, progress)
    save_pairs(path, ps)
    key_path.write_text(json.dumps(key))
    if progress:
        print(f"{len(ps.pairs)} pairs from {len(ps.sets)} clouds in {time.perf_counter() - t0:.0f} s "
              f"-> {path}", flush=True)
    return ps


def _tensors(x: AssociationInputs):
    t = torch.from_numpy
    return t(x.seed), t(x.grasp), t(x.color), t(x.pose)


def _augment(x: AssociationInputs, R: np.ndarray, shift: np.ndarray, color_jitter: float,
             rng: np.random.Generator) -> AssociationInputs:
    pose = x.pose.copy()
    Rg = R @ pose[:, :9].reshape(-1, 3, 3)
    pose[:, :9] = Rg.reshape(-1, 9)
    pose[:, 9:] = pose[:, 9:] @ R.T + shift
    color = x.color.copy()
    color[..., 3:] = np.clip(color[..., 3:] * (1 + rng.uniform(-color_jitter, color_jitter, 3)), 0, 1)
    return AssociationInputs(x.seed, x.grasp, color, pose.astype(np.float32))


def pair_batch(ps: PairSet, pair: np.ndarray, cfg: AssociationTrainConfig,
               rng: np.random.Generator | None):
    """(inputs A, inputs B, positives (NA, NB) bool) of one pair; rng None: no augmentation."""
    a, b = ps.sets[pair[0]], ps.sets[pair[1]]
    keep_a, keep_b = np.ones(len(a.obj), bool), np.ones(len(b.obj), bool)
    if rng is not None:
        objs = np.union1d(a.obj[a.obj >= 0], b.obj[b.obj >= 0])
        gone = objs[rng.random(len(objs)) < cfg.remove_object_p]
        if len(gone) < len(objs):
            keep_a, keep_b = ~np.isin(a.obj, gone), ~np.isin(b.obj, gone)
    ia, ib = np.flatnonzero(keep_a), np.flatnonzero(keep_b)
    r = rng or np.random.default_rng(0)
    ia = ia if len(ia) <= cfg.max_grasps else np.sort(r.choice(ia, cfg.max_grasps, replace=False))
    ib = ib if len(ib) <= cfg.max_grasps else np.sort(r.choice(ib, cfg.max_grasps, replace=False))
    xa, xb = a.inputs[ia], b.inputs[ib]
    if rng is not None:
        R = Rotation.from_rotvec([0, 0, np.radians(rng.uniform(-cfg.rotate_deg, cfg.rotate_deg))]).as_matrix()
        shift = rng.uniform(-cfg.translate_m, cfg.translate_m, 3)
        xa = _augment(xa, R, shift, cfg.color_jitter, rng)
        xb = _augment(xb, R, shift, cfg.color_jitter, rng)
    d = grasp_distances(a.obj_T_grasp[ia], a.obj[ia], b.obj_T_grasp[ib], b.obj[ib], cfg.w_max_m, cfg.gamma)
    return xa, xb, torch.from_numpy(d <= cfg.sigma), (a.obj[ia], b.obj[ib])


def pair_loss(net: AssociationNet, xa, xb, positive, tau: float) -> torch.Tensor:
    fa, fb = net(*_tensors(xa)), net(*_tensors(xb))
    return 0.5 * (supervised_contrastive(fa, fb, positive, tau)
                  + supervised_contrastive(fb, fa, positive.T, tau))


def evaluate(net: AssociationNet, ps: PairSet, pairs: np.ndarray, cfg: AssociationTrainConfig) -> dict:
    """Over anchors with a positive: the best-corresponding grasp is a positive (top1) / on the
    same object (same_object), and the nearest grasp in the camera frame is a positive
    (nearest_top1, the heuristic); per source; and the validation loss."""
    net.eval()
    hits = {k: [0, 0, 0, 0] for k in ("static", "fish")}   # anchors, top1, same object, nearest
    losses = []
    with torch.no_grad():
        for p in pairs:
            xa, xb, pos, (oa, ob) = pair_batch(ps, ps.pairs[p], cfg, None)
            if len(xa) == 0 or len(xb) == 0:
                continue
            losses.append(float(pair_loss(net, xa, xb, pos, cfg.tau)))
            s = correspondence(net(*_tensors(xa)), net(*_tensors(xb))).numpy()
            has = pos.numpy().any(1)
            best = s.argmax(1)
            h = hits["fish" if ps.source[p] else "static"]
            h[0] += int(has.sum())
            h[1] += int(pos.numpy()[np.arange(len(best)), best][has].sum())
            h[2] += int((ob[best] == oa)[has].sum())
            # The heuristic on the same grasps: nearest in the camera frame.
            near = np.linalg.norm(xa.pose[:, None, 9:] - xb.pose[None, :, 9:], axis=2).argmin(1)
            h[3] += int(pos.numpy()[np.arange(len(near)), near][has].sum())
    net.train()
    out: dict = {"loss": float(np.mean(losses)) if losses else float("nan")}
    for k, (n, t1, so, nt) in hits.items():
        out[f"{k}_top1"] = t1 / n if n else float("nan")
        out[f"{k}_same_object"] = so / n if n else float("nan")
        out[f"{k}_nearest_top1"] = nt / n if n else float("nan")
        out[f"{k}_anchors"] = n
    return out


def train(cfg: AssociationTrainConfig, cell: CellConfig | None = None, progress: bool = True,
          export: Path | None = None) -> dict:
    """Trains (resuming from out/last.pt when there), writes metrics.jsonl and checkpoints, and,
    with `export`, the inference weights there. Returns the last metrics."""
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    cell = cell or CellConfig()
    out = Path(cfg.out).expanduser()
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(cfg.model_dump(mode="json"), indent=2))
    ps = pairs_for(cfg, cell, progress)
    if len(ps.pairs) < 2:
        raise ValueError(f"{len(ps.pairs)} training pairs: give data or fish_sequences")
    every = max(2, len(ps.pairs) // max(cfg.validation_pairs, 1))
    val = np.arange(0, len(ps.pairs), every)[: cfg.validation_pairs]
    train_pairs = np.setdiff1d(np.arange(len(ps.pairs)), val)
    net = AssociationNet(AssociationShape(seed_features=ps.sets[0].inputs.seed.shape[1],
                                          grasp_features=ps.sets[0].inputs.grasp.shape[1]))
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: max(1 - s / cfg.steps, 0.0) ** cfg.poly_power)
    last = out / "last.pt"
    step = resume_training(last, net, opt, sched, progress)
    rng = np.random.default_rng([cfg.seed, step]) if step else np.random.default_rng(cfg.seed)
    log = (out / "metrics.jsonl").open("a")
    t0, running, n, metrics = time.perf_counter(), 0.0, 0, {}
    net.train()
    while step < cfg.steps:
        loss = torch.zeros(())
        for p in rng.choice(train_pairs, cfg.pairs_per_step):
            xa, xb, pos, _ = pair_batch(ps, ps.pairs[p], cfg, rng)
            if len(xa) and len(xb):
                loss = loss + pair_loss(net, xa, xb, pos, cfg.tau) / cfg.pairs_per_step
        opt.zero_grad()
        if loss.requires_grad:
            loss.backward()
            opt.step()
        sched.step()
        step += 1
        running, n = running + float(loss.detach()), n + 1
        if step % cfg.log_every == 0 or step == cfg.steps:
            metrics = {"step": step, "lr": sched.get_last_lr()[0],
                       "elapsed_s": time.perf_counter() - t0, "train_loss": running / n}
            running, n = 0.0, 0
            if step % cfg.checkpoint_every == 0 or step == cfg.steps:
                metrics.update({f"val_{k}": v for k, v in evaluate(net, ps, val, cfg).items()})
                save_training_state(last, net, opt, sched, step)
            log.write(json.dumps(metrics) + "\n")
            log.flush()
            if progress:
                shown = " ".join(f"{k} {v:.3f}" for k, v in metrics.items()
                                 if k.startswith(("train_loss", "val_loss", "val_static_top1", "val_fish_top1")))
                print(f"step {step}/{cfg.steps} ({metrics['elapsed_s']:.0f} s) {shown}", flush=True)
    log.close()
    if export is not None:
        save_weights(export, net, {"recipe": cfg.model_dump(mode="json"), "metrics": metrics,
                                   "pairs": int(len(ps.pairs)), "clouds": len(ps.sets)}, fmt=FORMAT)
    return metrics
