"""`dyngrasp data generate`: synthetic single-view training data for the learned geometry module.

Layout of the output folder (all numpy .npz, float16/uint8 where the precision allows):

    manifest.json          the DataConfig, counts, size and time (replay: same config, same data)
    pool/<k>.npz           object k's analytic labels in its own frame (`ObjectLabels`)
    scenes/<s>.npz         one bin scene: which pool objects, their poses, per object the label
                           grasps the scene's other objects and bin block (bit-packed), and its
                           views: each view's voxelised camera-frame cloud exactly as the
                           detector sees it, per point the object (-1: none), nearest label
                           point and graspness, and the camera pose (training maps the
                           camera's (view, angle) templates to each object's own labels,
                           after its augmentations: `learned/dataset.py: view_maps`).

Objects come from `training_objects` (never the held-out stream) and, with `mesh_objects`,
from pybullet's random_urdfs training folders (000-599; evaluation uses 600-699). Each scene
draws its own look (object, bin and table colours, light; `data/appearance.py`) unless the
config asks for the fixed palette. With `surface_fraction`, some scenes are the fish tank's
case: deep water, objects floating with their tops out, and a cloud of only what stands above
the surface (a cloud with no background in it). Views come in adjacent pairs (the second a small step from
the first) for the temporal association module. With `labels: false` nothing is labelled
(no pool/, no label arrays in use, the manifest's labels null): views for `dyngrasp train
distill`, whose teachers give the targets.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from dyngrasp.config import CellConfig, DataConfig, LabelConfig
from dyngrasp.eval.bin_world import BIN_SIZE_XY, HAND_T_TCP, BinWorld, environment_points
from dyngrasp.eval.grasps import BinPerception
from dyngrasp.data.appearance import Appearance
from dyngrasp.eval.objects import random_urdf_objects, training_objects
from dyngrasp.geometry import make_T
from dyngrasp.labels.object_labels import ObjectLabeler, ObjectLabels, cache_dir
from dyngrasp.labels.scene_labels import SceneLabeler, SceneObject
from dyngrasp.perception.cloud import (PointCloud, cropped_cloud_from_rgbd, outside_boxes,
                                       voxel_downsample)

DATA_VERSION = 1
OBJECT_RADIUS_M = 0.008   # an observed point this near an object's surface belongs to it
OBSTACLE_SPACING_M = 0.005
SURFACE_MIN_POINTS = 30   # a surface view with fewer voxels shows nothing (the tank's threshold)


def default_data_dir() -> Path:
    """$DYNGRASP_CACHE/data/geometry, else ~/.cache/dyngrasp/data/geometry (outside the repo)."""
    return cache_dir().parent / "data" / "geometry"


def label_config(cfg: CellConfig, data: DataConfig) -> LabelConfig:
    return cfg.perception.labels.model_copy(update={"points": data.label_points})


def random_camera(rng: np.random.Generator, data: DataConfig) -> np.ndarray:
    """world_T_cam looking down into the bin: axis within tilt_max of vertical, any roll."""
    tilt = np.radians(data.tilt_max_deg) * np.sqrt(rng.uniform())
    azim = rng.uniform(0, 2 * np.pi)
    axis = np.array([np.sin(tilt) * np.cos(azim), np.sin(tilt) * np.sin(azim), -np.cos(tilt)])
    target = rng.uniform([-0.08, -0.06, 0.0], [0.08, 0.06, 0.04])
    x = np.cross(axis, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    roll = Rotation.from_rotvec(axis * rng.uniform(0, 2 * np.pi)).as_matrix()
    x = roll @ x
    R = np.column_stack([x, np.cross(axis, x), axis])
    return make_T(R, target - rng.uniform(*data.range_m) * axis)


def nudge(world_T_cam: np.ndarray, rng: np.random.Generator, step_m: float) -> np.ndarray:
    """The adjacent view of a pair: moved step_m and turned ~3 deg."""
    turn = Rotation.from_rotvec(rng.normal(0, np.radians(3), 3)).as_matrix()
    d = rng.normal(size=3)
    return make_T(turn @ world_T_cam[:3, :3], world_T_cam[:3, 3] + step_m * d / np.linalg.norm(d))


def surface_cloud(cfg: CellConfig, frame, water_m: float, tcp_T_cam: np.ndarray) -> PointCloud:
    """A surface scene's cloud as the tank's perception makes it: what stands above the water
    inside the walls less the hand's own fingers, voxelised, no sparse-outlier pass and no
    calibrated walls."""
    cam = cfg.robot.camera
    sx, sy = BIN_SIZE_XY
    inner = (-sx / 2 + 0.01, sx / 2 - 0.01, -sy / 2 + 0.01, sy / 2 - 0.01, water_m - 0.01, 0.20)
    cloud = cropped_cloud_from_rgbd(frame.rgb, frame.depth, frame.K, inner, frame.base_T_cam,
                                    cam.min_range_m, cam.max_range_m, cfg.perception.max_pixels)
    cloud = cloud.select(outside_boxes(cloud.points, tcp_T_cam, cfg.perception.self_filter_tcp))
    return voxel_downsample(cloud, cfg.perception.voxel_m)


class SceneGenerator:
    """Builds one scene file at a time from a labelled object pool."""

    def __init__(self, cfg: CellConfig, data: DataConfig, out: Path, progress: bool = True):
        self.cfg, self.data, self.out = cfg, data, Path(out)
        self.pool = training_objects(data.pool_objects, data.seed)
        if data.mesh_objects:
            self.pool += random_urdf_objects("train", data.mesh_objects, data.seed)
        self.labeler = ObjectLabeler(label_config(cfg, data), cfg.perception.gripper)
        self.labels: list[ObjectLabels] = []
        self.environment = environment_points(0.008)
        self.perception = BinPerception(cfg, "analytic", data.seed)
        self.progress = progress

    def label_pool(self) -> None:
        if not self.data.labels:
            return
        (self.out / "pool").mkdir(parents=True, exist_ok=True)
        for k, obj in enumerate(tqdm(self.pool, desc="labelling objects", disable=not self.progress)):
            lab = self.labeler.label(obj.mesh, seed=k)
            lab.save(self.out / "pool" / f"{k}.npz")
            self.labels.append(lab)

    def scene(self, s: int) -> Path:
        d = self.data
        rng = np.random.default_rng([d.seed, s])
        ids = rng.choice(len(self.pool), size=min(d.objects_per_scene, len(self.pool)), replace=False)
        in_water = bool(rng.uniform() < d.in_water_fraction)
        # Drawn only when asked for, so recipes without surface scenes keep their scenes.
        surface = bool(d.surface_fraction > 0 and rng.uniform() < d.surface_fraction)
        look = Appearance.make(d.appearance, len(ids), [d.seed, s])
        world = BinWorld(self.cfg, [self.pool[i] for i in ids], rng, in_water, look, surface)
        try:
            world.teleport_hand(make_T(np.diag([-1.0, 1.0, -1.0]), (0.0, 0.0, 0.6)))
            world.step(2.0)
            inside = world.in_bin()
            poses = np.stack([world.object_pose(i) for i in range(len(ids))])
            # 5 mm obstacle models: the pads are 8 mm wide, and the pass scales with the points.
            placed = [SceneObject.place(self.pool[ids[i]].mesh, poses[i], OBSTACLE_SPACING_M)
                      for i in inside]
            labs = [self.labels[ids[i]] for i in inside] if d.labels else []
            scene_labs = SceneLabeler(self.labeler.cfg, self.cfg.perception.gripper).label(
                placed, labs, self.environment) if d.labels else []
            arrays: dict[str, np.ndarray] = {
                "version": np.array(DATA_VERSION), "pool_ids": ids[inside].astype(np.int16),
                "world_T_obj": poses[inside].astype(np.float32), "in_water": np.array(world.in_water),
                "surface": np.array(surface),
                "object_rgb": np.array(look.objects, np.float32)[inside]}
            for j, (lab, sl) in enumerate(zip(labs, scene_labs)):
                blocked = (lab.scores > 0) & (sl.scores == 0)
                arrays[f"blocked{j}"] = np.packbits(blocked.reshape(len(lab.points), -1), axis=1)
            frames = self._views(world, placed, scene_labs, rng, surface)
            arrays.update(frames)
        finally:
            world.close()
        path = self.out / "scenes" / f"{s}.npz"
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **arrays)
        return path

    def _views(self, world: BinWorld, placed, scene_labs, rng, surface: bool = False
               ) -> dict[str, np.ndarray]:
        d = self.data
        tcp_T_cam = np.linalg.inv(HAND_T_TCP) @ world.hand_T_cam
        models = np.concatenate([p.model for p in placed]) if placed else np.zeros((1, 3))
        owner = np.concatenate([np.full(len(p.model), j) for j, p in enumerate(placed)]) \
            if placed else np.array([-1])
        model_tree = cKDTree(models)
        label_trees = [cKDTree(sl.points) for sl in scene_labs]
        out: dict[str, list] = {k: [] for k in ("points", "colors", "region", "obj", "label",
                                                "graspness", "cam_T_world", "count")}
        cams = []
        for _ in range(d.views_per_scene // 2):
            first = random_camera(rng, d)
            cams += [first, nudge(first, rng, d.pair_step_m)]
        for world_T_cam in cams:
            world.teleport_hand(world_T_cam @ np.linalg.inv(tcp_T_cam))
            frame = world.camera.capture(int(world.data.time * 1e9))
            if surface:
                cloud = surface_cloud(self.cfg, frame, world.water_m, tcp_T_cam)
                region = np.ones(len(cloud), bool)
                if len(cloud) < SURFACE_MIN_POINTS:
                    continue
            else:
                pts, cols, region = self.perception.prepare(frame)
                if not region.any():
                    continue
                cloud, region = self.perception.detector.prepare(pts, cols, None, region)
            cam_T_world = np.linalg.inv(frame.base_T_cam)
            pw = cloud.points.astype(np.float64) @ frame.base_T_cam[:3, :3].T + frame.base_T_cam[:3, 3]
            dist, near = model_tree.query(pw, distance_upper_bound=OBJECT_RADIUS_M)
            obj = np.where(np.isfinite(dist), owner[np.minimum(near, len(owner) - 1)], -1)
            label = np.zeros(len(pw), np.int16)
            gness = np.zeros(len(pw), np.float32)
            for j, tree in enumerate(label_trees):   # none when unlabelled
                m = obj == j
                if m.any():
                    label[m] = tree.query(pw[m])[1]
                    gness[m] = scene_labs[j].graspness[label[m]]
            out["points"].append(cloud.points.astype(np.float16))
            out["colors"].append(np.round(cloud.colors * 255).astype(np.uint8))
            out["region"].append(region)
            out["obj"].append(obj.astype(np.int8))
            out["label"].append(label)
            out["graspness"].append(gness.astype(np.float16))
            out["cam_T_world"].append(cam_T_world.astype(np.float32))
            out["count"].append(len(pw))
        if not out["count"]:
            return {"count": np.zeros(0, np.int64)}
        per_point = ("points", "colors", "region", "obj", "label", "graspness")
        arrays = {k: np.concatenate(out[k]) for k in per_point}
        arrays.update(cam_T_world=np.stack(out["cam_T_world"]), count=np.array(out["count"], np.int64))
        return arrays


def _resume_key(data: DataConfig) -> dict:
    # Scene s depends on (seed, s) and the recipe, not on how many scenes are asked for: a
    # rerun with more (or fewer) scenes keeps those written.
    return {k: v for k, v in data.model_dump(mode="json").items() if k != "scenes"}


def _same_config(out: Path, data: DataConfig) -> bool:
    started = out / "started.json"
    if not started.exists():
        return False
    old = json.loads(started.read_text())
    # A field added since the folder was started counts as its default there.
    defaults = DataConfig.model_construct().model_dump(mode="json")
    key = _resume_key(data)
    return {k: old.get(k, defaults[k]) for k in key} == key


def generate(cfg: CellConfig, data: DataConfig, out: Path, progress: bool = True) -> dict:
    """Writes the dataset under `out`; returns the manifest. A rerun with the same config into
    the same folder keeps the scenes already written (an interrupted run resumes)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if not _same_config(out, data):
        for old in (out / "scenes").glob("*.npz"):
            old.unlink()
        (out / "started.json").write_text(json.dumps(_resume_key(data)))
    t0 = time.perf_counter()
    gen = SceneGenerator(cfg, data, out, progress)
    gen.label_pool()
    t1 = time.perf_counter()
    frames = points = 0
    for s in tqdm(range(data.scenes), desc="scenes", disable=not progress):
        done = out / "scenes" / f"{s}.npz"
        # A rerun of the same config resumes: finished scenes are kept (same seed, same scene).
        path = done if done.exists() and _same_config(out, data) else gen.scene(s)
        with np.load(path) as z:
            frames += len(z["count"])
            points += int(z["count"].sum())
    size = sum(p.stat().st_size for p in out.rglob("*.npz"))
    manifest = {"version": DATA_VERSION, "data": data.model_dump(mode="json"),
                "labels": label_config(cfg, data).model_dump(mode="json") if data.labels else None,
                "gripper": cfg.perception.gripper.model_dump(mode="json"),
                "scenes": data.scenes, "frames": frames, "points": points,
                "pool_objects": [o.name for o in gen.pool], "size_mb": size / 1e6,
                "label_s": t1 - t0, "total_s": time.perf_counter() - t0}
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2))
    return manifest
