"""`dyngrasp train distill`: a geometry module taught by frozen geometry modules on views
without labels, and by labels where a folder has them.

Each folder of views has its teacher (weights, and whether it reads the views' colours). The
student reads no colours (the bin-picking preset's geometry only) and learns every head the
detector uses from its teacher's outputs on the same cloud: objectness (soft cross-entropy),
graspness on the teacher's object points, view scores at the teacher's seeds, and at each
seed's chosen view the grasp scores, widths and stable scores. Why: a teacher trained on one
look carries a skill that later mixed data diluted (`geometry_v2` on procedural bins in its
palette); given that look, it can hand the skill to a student that never sees colours. A
folder with labels can teach by them instead (`LabelTeacher`: `train geometry`'s losses), so
that the ground truth of new shapes corrects what the teachers got wrong.
Camera frame throughout, as `pipeline`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from dyngrasp.config import DistillTrainConfig, LearnedDetectorConfig, TeacherConfig
from dyngrasp.exceptions import CheckpointError, DyngraspError
from dyngrasp.learned.checkpoint import load_weights, same_depths, save_weights
from dyngrasp.learned.dataset import GeometryDataset, turned_points
from dyngrasp.learned.network import GeometryNet, NetworkShape
from dyngrasp.learned.pipeline import encode, grasp_head, templates
from dyngrasp.learned.raster import VirtualCamera
from dyngrasp.learned.sampling import farthest_points
from dyngrasp.learned.train import fit, frame_losses, start_run

# Inference's seed thresholds: the student learns the grasps the teacher would sample.
_DETECTOR = LearnedDetectorConfig()
WIDTH_SCORE = 0.1   # a teacher's width is taught where its grasp scores at least this


@dataclass(frozen=True)
class View:
    """One unlabelled view: its cloud as the detector sees it (camera frame)."""

    points: np.ndarray   # (N, 3) float32
    colors: np.ndarray   # (N, 3) float32 in [0, 1]
    region: np.ndarray   # (N,) bool: where seeds may be


def load_views(root: Path) -> list[View]:
    """The views of a `data generate` folder (labels or not)."""
    manifest = root / "manifest.json"
    if not manifest.exists():
        raise DyngraspError(f"{root}: no manifest.json; make the views with `dyngrasp data generate`")
    views = []
    for s in range(json.loads(manifest.read_text())["scenes"]):
        with np.load(root / "scenes" / f"{s}.npz") as z:
            if len(z["count"]) == 0:
                continue
            ends = np.cumsum(z["count"])
            pts, cols, reg = z["points"], z["colors"], z["region"]
            for a, b in zip(ends - z["count"], ends):
                views.append(View(pts[a:b].astype(np.float32), cols[a:b].astype(np.float32) / 255,
                                  reg[a:b].copy()))
    if not views:
        raise DyngraspError(f"{root}: no views")
    return views


class Teacher:
    """A frozen geometry module and the views it teaches on."""

    def __init__(self, cfg: TeacherConfig):
        self.cfg = cfg
        net, meta = load_weights(cfg.weights)
        self.net, self.depths_m = net.for_inference(), meta.get("depths_m")
        self.views = load_views(Path(cfg.data).expanduser())
        self.name = cfg.weights

    def __len__(self) -> int:
        return len(self.views)

    def shape_for(self, student: NetworkShape) -> NetworkShape:
        """The network shape a student needs to learn from this teacher."""
        return self.net.shape

    def colors(self, view: View) -> np.ndarray:
        return np.zeros_like(view.colors) if self.cfg.colors == "none" else view.colors

    def losses(self, student: GeometryNet, i: int, cfg: DistillTrainConfig, rng: np.random.Generator,
               camera: VirtualCamera, train: bool) -> dict[str, torch.Tensor]:
        """The student's losses on view i, turned and jittered when `train` (teacher and
        student see the same cloud)."""
        view = self.views[i]
        if train:
            view = View(turned_points(view.points, rng, cfg.rotate_deg, cfg.point_jitter_m)[0],
                        view.colors, view.region)
        return distill_losses(student, self, view, cfg.seeds, cfg.explore_view_p if train else 0.0,
                              rng, camera, cfg.rank_temperature)


class LabelTeacher:
    """A labelled folder's analytic labels as the teacher: `train geometry`'s losses, the
    student given no colours."""

    def __init__(self, cfg: TeacherConfig):
        self.cfg = cfg
        root = Path(cfg.data).expanduser()
        manifest = root / "manifest.json"
        if manifest.exists() and json.loads(manifest.read_text()).get("labels") is None:
            raise DyngraspError(f"{cfg.data}: a teacher with weights: null teaches by its folder's "
                                "labels, and this folder has none (labels: false); name the "
                                "teacher's weights, or generate the folder with labels")
        self.data = GeometryDataset(root)
        self.depths_m = self.data.depths.tolist()
        self.name = f"{cfg.data}'s labels"

    def __len__(self) -> int:
        return len(self.data.frames)

    def shape_for(self, student: NetworkShape) -> NetworkShape:
        """The student's shape with the labels' views, angles and depths."""
        return replace(student, views=self.data.views, angles=self.data.angles, depths=self.data.depth_count)

    def losses(self, student: GeometryNet, i: int, cfg: DistillTrainConfig, rng: np.random.Generator,
               camera: VirtualCamera, train: bool) -> dict[str, torch.Tensor]:
        """The student's label losses on frame i (camera frame), turned and jittered when
        `train`, its colours zeroed."""
        frame = self.data.frames[i]
        if train:
            frame = self.data.turned(frame, rng, cfg.rotate_deg, cfg.point_jitter_m)
        frame = replace(frame, colors=np.zeros_like(frame.colors))
        return frame_losses(student, self.data, frame, cfg.seeds, cfg.explore_view_p if train else 0.0,
                            rng, camera)


def make_teacher(cfg: TeacherConfig) -> Teacher | LabelTeacher:
    return LabelTeacher(cfg) if cfg.weights is None else Teacher(cfg)


def best_grasp(scores: torch.Tensor, stable_logits: torch.Tensor) -> torch.Tensor:
    """(M,) each seed's best grasp by the detector's ranking, score x (1 - stable)."""
    return (scores * (1 - torch.sigmoid(stable_logits))[:, :, None]).amax(dim=(1, 2))


def distill_losses(student: GeometryNet, teacher: Teacher, view: View, seeds_n: int, explore_p: float,
                   rng: np.random.Generator, camera: VirtualCamera, temperature: float = 0.05
                   ) -> dict[str, torch.Tensor]:
    """The student's losses against the teacher's outputs on one view; "rank" is the KL
    divergence of the seeds' softmax by best grasp (`best_grasp` / temperature), the
    teacher's from the student's: which grasp a frame ranks first is what a pick executes."""
    with torch.no_grad():
        t = encode(teacher.net, camera, view.points, teacher.colors(view))
        t_obj = torch.softmax(t.objectness, 1)[:, 1]
    s = encode(student, camera, view.points, np.zeros_like(view.colors))
    out = {"objectness": F.cross_entropy(s.objectness, torch.stack([1 - t_obj, t_obj], 1))}
    is_obj = t_obj > _DETECTOR.objectness_thresh
    out["graspness"] = F.smooth_l1_loss(s.graspness[is_obj], t.graspness[is_obj]) if is_obj.any() \
        else s.graspness.sum() * 0
    ok = is_obj.numpy() & (t.graspness.numpy() > _DETECTOR.graspness_thresh) & view.region
    cand = np.flatnonzero(ok)
    if len(cand) == 0:
        return out
    seeds = cand[farthest_points(view.points[cand], seeds_n, rng)]
    idx = torch.from_numpy(seeds)
    with torch.no_grad():
        t_views = teacher.net.views(t.feats[idx])
    out["view"] = F.smooth_l1_loss(student.views(s.feats[idx]), t_views)
    chosen = t_views.argmax(dim=1).numpy()
    for i in np.flatnonzero(rng.uniform(size=len(seeds)) < explore_p):
        p = torch.clamp(t_views[i], min=0).numpy() ** 2
        if p.sum() > 0:
            chosen[i] = rng.choice(len(p), p=p / p.sum())
    approaches = -templates(student.shape.views)[chosen]
    with torch.no_grad():
        ts, tw, tst, _, _ = grasp_head(teacher.net, t, seeds, approaches)
    ss, sw, sst, _, _ = grasp_head(student, s, seeds, approaches)
    ts = ts.clamp(0, 1)
    out["score"] = F.smooth_l1_loss(ss, ts)
    holds = ts > WIDTH_SCORE
    out["width"] = F.smooth_l1_loss(sw[holds] * 10, tw[holds] * 10) if holds.any() else sw.sum() * 0
    out["stable"] = F.smooth_l1_loss(torch.sigmoid(sst), torch.sigmoid(tst))
    out["rank"] = F.kl_div(torch.log_softmax(best_grasp(ss, sst) / temperature, 0),
                           torch.softmax(best_grasp(ts, tst) / temperature, 0), reduction="sum")
    return out


def distill(cfg: DistillTrainConfig, progress: bool = True, export: Path | None = None) -> dict:
    """Trains the student from `cfg.init` (resuming from out/last.pt when there), writes
    out/metrics.jsonl and checkpoints and, with `export`, the inference weights there.
    Returns the last metrics."""
    teachers = [make_teacher(t) for t in cfg.teachers]
    start, meta = load_weights(cfg.init)
    for t in teachers:   # a teacher's grasps must be the student's, bin for bin
        if (need := t.shape_for(start.shape)) != start.shape:
            raise CheckpointError(f"{t.name}: network shape {need} differs from "
                                  f"the student's ({cfg.init}) {start.shape}")
        if not same_depths(t.depths_m, meta["depths_m"]):
            raise CheckpointError(f"{t.name}: grasp depths {t.depths_m} differ from "
                                  f"the student's ({cfg.init}) {meta['depths_m']}")
    out, net = start_run(cfg, cfg.init, start.shape)
    camera = VirtualCamera()
    rng = np.random.default_rng(cfg.seed)
    held = [rng.permutation(len(t)) for t in teachers]
    n_val = [min(cfg.validation_frames, len(h) - 1) for h in held]
    share = np.array([t.cfg.share for t in teachers])
    share = share / share.sum()
    if progress:
        for t in teachers:
            who = "labels" if t.cfg.weights is None else f"{t.cfg.weights} (colours: {t.cfg.colors or 'given'})"
            print(f"teacher {who}: {len(t)} views of {t.cfg.data}", flush=True)

    def step_losses(r: np.random.Generator) -> dict[str, torch.Tensor]:
        k = int(r.choice(len(teachers), p=share))
        f = held[k][n_val[k] + r.integers(len(held[k]) - n_val[k])]
        return teachers[k].losses(net, int(f), cfg, r, camera, train=True)

    def validate() -> dict[str, float]:
        sums: dict[str, float] = {}
        r = np.random.default_rng(0)
        for k, t in enumerate(teachers):
            for f in held[k][: n_val[k]]:
                for name, v in t.losses(net, int(f), cfg, r, camera, train=False).items():
                    sums[f"{k}_{name}"] = sums.get(f"{k}_{name}", 0.0) + float(v) / max(n_val[k], 1)
        return sums

    metrics = fit(net, cfg, out, step_losses, validate, rng, progress, {"rank": cfg.rank_weight})
    if export is not None:
        save_weights(export, net, {"depths_m": meta["depths_m"], "recipe": cfg.model_dump(mode="json"),
                                   "teachers": [t.cfg.model_dump(mode="json") for t in teachers],
                                   "frames": sum(len(t) for t in teachers), "metrics": metrics})
    return metrics
