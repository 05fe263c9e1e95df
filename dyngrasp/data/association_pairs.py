"""Association training pairs: the frozen geometry module's dense grasps on two clouds, each
grasp with its object and its pose in that object's frame (the labels' truth).

Two sources, as the issue asks: adjacent viewpoints of the static scenes of `dyngrasp data
generate` (the paper's trick), and consecutive frames of swimming fish (`fish_sequences`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from tqdm import tqdm

from dyngrasp.association.inputs import AssociationInputs
from dyngrasp.config import AssociationTrainConfig, CellConfig
from dyngrasp.data.appearance import Appearance
from dyngrasp.eval.fish_sequences import SequenceSpec, fish_of, fish_sequence, fish_T_points
from dyngrasp.geometry import in_own_frames, inv_T
from dyngrasp.learned.dataset import GeometryDataset
from dyngrasp.learned.detector import LearnedDetector
from dyngrasp.perception.frame_perception import FramePerception
from robots.model import RobotModel
from sim_fish.scene import FISH_SHAPES

FISH_SEED_BASE = 1_000_000   # training sequences' seeds: never those `eval tracking` uses


@dataclass(frozen=True)
class GraspSet:
    """The dense grasps of one cloud: inputs, object id (-1: none), object-frame pose."""

    inputs: AssociationInputs
    obj: np.ndarray          # (M,)
    obj_T_grasp: np.ndarray  # (M, 4, 4)


@dataclass(frozen=True)
class PairSet:
    sets: list[GraspSet]
    pairs: np.ndarray        # (P, 2) indices into sets
    source: np.ndarray       # (P,) 0 static views, 1 swimming fish


def _dense(detector: LearnedDetector, points, colors, approach=None, thresh=None):
    return detector.detect(points, colors, approach, thresh, collision_detection=False,
                           dense_grasp=True)


def static_sets(data: GeometryDataset, detector: LearnedDetector, progress: bool):
    """Grasp sets of every stored view; pairs of the adjacent views the generator made."""
    sets, pairs = [], []
    frames = data.frames
    for i, f in enumerate(tqdm(frames, desc="static views", disable=not progress, unit="frame")):
        gg, x = _dense(detector, f.points, f.colors)
        obj = f.obj[cKDTree(f.points).query(gg.translations)[1]].astype(np.int64)
        world_T_g = inv_T(f.cam_T_world)[None] @ gg.poses()
        sets.append(GraspSet(x, obj, in_own_frames(world_T_g, obj, data.scenes[f.scene].world_T_obj)))
        if i % 2 == 1 and frames[i - 1].scene == f.scene:
            pairs.append((i - 1, i))
    return sets, pairs


def fish_sets(cfg: CellConfig, count: int, duration_s: float, detector: LearnedDetector,
              progress: bool, offset: int, colors: str = "own"):
    """Grasp sets of `count` training sequences; pairs of consecutive frames and of frames two
    apart (faster relative motion). colors "random": each sequence paints each fish kind its
    own random colour."""
    perception = FramePerception(cfg.perception, cfg.robot.camera, RobotModel(cfg.robot).tcp_T_cam)
    sets, pairs = [], []
    bar = tqdm(total=count, desc="fish sequences", disable=not progress, unit="seq")
    for k in range(count):
        rng = np.random.default_rng(FISH_SEED_BASE + k)
        start = float(rng.uniform(0.05, 0.4))
        end = float(rng.uniform(0.03, start)) if k % 3 else None   # two in three approach
        spec = SequenceSpec(FISH_SEED_BASE + k, crossing=bool(k % 2), duration_s=duration_s,
                            tcp_height_m=start, end_height_m=end)
        first = offset + len(sets)
        seq_cfg = cfg
        if colors == "random":
            paint = Appearance.make("random", len(FISH_SHAPES), [FISH_SEED_BASE, k]).objects
            fish = cfg.sim.fish.model_copy(update={"colors": list(paint)})
            seq_cfg = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"fish": fish})})
        for sf in fish_sequence(seq_cfg, spec):
            cloud = perception.cloud(sf.frame)
            if len(cloud) < 16:
                sets.append(GraspSet(AssociationInputs.empty(), np.zeros(0, np.int64), np.zeros((0, 4, 4))))
                continue
            gg, x = _dense(detector, cloud.points, cloud.colors, *perception.approach(sf.frame))
            world_T_g = sf.frame.base_T_cam[None] @ gg.poses()
            ids = fish_of(world_T_g[:, :3, 3], sf.fish)
            sets.append(GraspSet(x, ids.astype(np.int64), fish_T_points(world_T_g, ids, sf.fish)))
        n = offset + len(sets)
        pairs += [(a, a + 1) for a in range(first, n - 1)] + [(a, a + 2) for a in range(first, n - 2)]
        bar.update(1)
    bar.close()
    return sets, pairs


def build_pairs(cfg: AssociationTrainConfig, cell: CellConfig, progress: bool = True) -> PairSet:
    detector = LearnedDetector(cell.perception.learned.model_copy(update={"weights": cfg.geometry_weights}),
                               cell.perception.gripper, seed=cfg.seed)
    s_sets, s_pairs = static_sets(GeometryDataset([Path(d).expanduser() for d in cfg.data]), detector, progress) \
        if cfg.data else ([], [])
    f_sets, f_pairs = fish_sets(cell, cfg.fish_sequences, cfg.fish_duration_s, detector, progress,
                                len(s_sets), cfg.fish_colors)
    pairs = np.array(s_pairs + f_pairs, dtype=np.int64).reshape(-1, 2)
    source = np.r_[np.zeros(len(s_pairs), int), np.ones(len(f_pairs), int)]
    return PairSet(s_sets + f_sets, pairs, source)


def save_pairs(path: Path, ps: PairSet) -> None:
    counts = np.array([len(s.obj) for s in ps.sets])
    cat = lambda get: np.concatenate([get(s) for s in ps.sets]) if ps.sets else np.zeros(0)  # noqa: E731
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, counts=counts, pairs=ps.pairs, source=ps.source,
             seed=cat(lambda s: s.inputs.seed).astype(np.float16),
             grasp=cat(lambda s: s.inputs.grasp).astype(np.float16),
             color=cat(lambda s: s.inputs.color).astype(np.float16),
             pose=cat(lambda s: s.inputs.pose), obj=cat(lambda s: s.obj),
             obj_T_grasp=cat(lambda s: s.obj_T_grasp).astype(np.float32))


def load_pairs(path: Path) -> PairSet:
    with np.load(path) as z:
        ends = np.cumsum(z["counts"])
        f32 = lambda k: z[k].astype(np.float32)  # noqa: E731
        seed, grasp, color, pose = f32("seed"), f32("grasp"), f32("color"), f32("pose")
        obj, T = z["obj"], z["obj_T_grasp"].astype(np.float64)
        sets = [GraspSet(AssociationInputs(seed[a:b], grasp[a:b], color[a:b], pose[a:b]), obj[a:b], T[a:b])
                for a, b in zip(ends - z["counts"], ends)]
        return PairSet(sets, z["pairs"], z["source"])
