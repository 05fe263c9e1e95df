"""`dyngrasp eval grasps`: bin picking with a floating gripper, judged by physics.

Each scene drops objects into a bin; the wrist camera (with the noise model) looks in from
above; the detector's top grasp is executed with the arm's gripper, lifted and judged; a
picked object leaves the scene, and the bin is cleared until empty (or the attempts run out).
The detector sees only the RGB-D frame, its intrinsics and the camera pose. The true meshes
are used only to judge: physics for success, the analytic labels for precision@k.
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from dyngrasp.config import CellConfig
from dyngrasp.eval.bin_world import BIN_SIZE_XY, HAND_T_TCP, BinWorld, environment_points
from dyngrasp.data.appearance import Appearance
from dyngrasp.eval.objects import EvalObject, load_objects, procedural_objects, random_urdf_objects
from dyngrasp.exceptions import DyngraspError
from dyngrasp.geometry import make_T
from dyngrasp.grasp import GraspGroup
from dyngrasp.labels.scene_labels import GraspJudge, SceneObject, precision_at_k
from dyngrasp.perception.cloud import cloud_from_rgbd, lims_mask
from dyngrasp.perception.detector import DETECTORS, GraspDetector
from robots.gripper import base_T_tcp_from_grasp

# TCP pointing straight down, closing along world y.
DOWN_R = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
LIFT_M = 0.15
PREGRASP_M = 0.10
SEED_MARGIN_M = 0.015
OPEN_MARGIN_M = 0.01
_T = np.radians(25.0)
# (view to look from, or None: the last frame again; approach direction in the world), in turn.
LOOKS = ((0, np.array([0.0, 0.0, -1.0])), (1, np.array([0.0, 0.0, -1.0])),
         *((None, np.array([np.sin(_T) * c, np.sin(_T) * s, -np.cos(_T)]))
           for c, s in ((1, 0), (-1, 0), (0, 1), (0, -1))))
PRECISION_TOP = 50   # grasps per frame the judge scores for precision@k
# With an operator: objects closer than this to a wall are moved off it when no grasp is
# reachable (the hand's housing reaches 3.5-4.5 cm from its axis).
NUDGE_GAP_M = 0.03


@dataclass(frozen=True)
class ClearProtocol:
    """When clearing a bin stops, and whether an operator helps."""

    name: str
    attempts_per_object: int
    max_failures_in_row: int | None   # None: no limit
    max_no_grasp: int                 # rounds without a reachable grasp that end the bin
    operator: bool                    # puts back what left the bin, moves objects off walls


COLOR_MODES = ("random", "palette", "none")
# Whose order the hand takes the detector's grasps in: the detector's, or (an `oracle`
# ceiling, evaluation only) the judge's on the true meshes, which tells a ranking miss from
# one that execution alone loses.
RANKINGS = ("detector", "oracle")
PROTOCOLS = {
    # Ours: walls and nobody to help; the bin ends at the first round without a grasp.
    "bin": ClearProtocol("bin", 2, 3, 1, False),
    # The paper's bin picking: its operator pushes back what scatters out of the workspace
    # (it picks from a plate with no walls: here the operator moves objects off the walls
    # instead), and a trial ends when no grasp is found for the tenth time.
    "paper": ClearProtocol("paper", 3, None, 10, True),
}


@dataclass(frozen=True)
class GraspAttempt:
    scene: int
    attempt: int
    success: bool
    object: str | None       # what was lifted (None: nothing)
    score: float
    true_mu: float           # the judge's force-closure mu of the executed grasp (inf: fails)
    target: str | None       # the object the judge finds between its pads
    grasps: int              # grasps the detector returned on that frame
    rank: int                # the executed grasp's place in the detector's list (0: its best)
    raised: list[str]        # objects that rose with the hand, held or not
    held: int                # of those, how many still touched the hand at the top
    cog_distance_m: float    # grasp centre to the target's centre of mass (nan: no target)


@dataclass(frozen=True)
class GraspExample:
    """A frame's cloud and grasps (world frame) and the one executed, for reports."""

    cloud: np.ndarray
    grasps: GraspGroup
    executed: int


class BinPerception:
    """Frame -> cloud -> bin crop (world) -> detector; grasps returned in the world frame."""

    def __init__(self, cfg: CellConfig, detector: str, seed: int, use_colors: bool = True):
        self.cfg, self.use_colors = cfg, use_colors
        self.detector = GraspDetector(cfg.perception, detector=detector, seed=seed)
        self.no_grasp_frames = 0   # frames with points in the bin and no grasp out
        sx, sy = BIN_SIZE_XY
        # The bin and what is in it, below the hand's own fingers at the observing pose.
        self.lims_world = (-sx / 2 - 0.02, sx / 2 + 0.02, -sy / 2 - 0.02, sy / 2 + 0.02, -0.015, 0.20)
        # Seeds off the floor and walls (the cell's calibrated bin, like the tank crop): their
        # corners and top edges look antipodal to a single view but are fixed.
        self.bin_points = environment_points(0.008)
        self.last_stats: dict = {}
        self.last_cloud_world = np.zeros((0, 6))   # x y z r g b of the last voxelised cloud
        m = SEED_MARGIN_M
        self.seed_lims_world = (-sx / 2 + m, sx / 2 - m, -sy / 2 + m, sy / 2 - m, 0.008, 0.20)

    def prepare(self, frame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Camera-frame points, colours and seed region of a frame: the bin crop plus the
        calibrated bin walls (never seeds). Empty arrays when nothing is in the bin."""
        cam = self.cfg.robot.camera
        cloud = cloud_from_rgbd(frame.rgb, frame.depth, frame.K, cam.min_range_m, cam.max_range_m,
                                self.cfg.perception.max_pixels)
        keep = lims_mask(cloud.points, self.lims_world, frame.base_T_cam)
        points, colors = cloud.points[keep], cloud.colors[keep]
        if len(points) == 0:
            return points, colors, np.zeros(0, bool)
        # Seeds inside the bin only: the walls' top edges are antipodal too, but fixed.
        region = lims_mask(points, self.seed_lims_world, frame.base_T_cam)
        # The cell knows its bin (calibrated, like the tank): its walls join the collision
        # check where the camera does not see them, at grazing angles and behind objects.
        cam_T_world = np.linalg.inv(frame.base_T_cam)
        walls = self.bin_points @ cam_T_world[:3, :3].T + cam_T_world[:3, 3]
        points = np.concatenate([points, walls.astype(points.dtype)])
        colors = np.concatenate([colors, np.full((len(walls), 3), 0.5, colors.dtype)])
        region = np.concatenate([region, np.zeros(len(walls), bool)])
        return points, colors, region

    def detect(self, frame, approach_world: np.ndarray = np.array([0.0, 0.0, -1.0])) -> GraspGroup:
        """Grasps (world frame) approaching within the config's cone about approach_world."""
        t0 = time.perf_counter()
        points, colors, region = self.prepare(frame)
        self.last_stats = {"raw_points": float(max(len(points) - len(self.bin_points), 0))}
        if not region.any():
            return GraspGroup()
        approach_cam = frame.base_T_cam[:3, :3].T @ approach_world
        t1 = time.perf_counter()
        gg, vox = self.detector.get_grasp(points, colors if self.use_colors else None,
                                          region_mask=region, approach=approach_cam,
                                          approach_thresh=np.radians(self.cfg.perception.approach_thresh_deg))
        self.no_grasp_frames += int(len(gg) == 0)
        timing = dict(self.detector.last_timing_ms)
        timing["cloud"] = timing.get("cloud", 0.0) + 1e3 * (t1 - t0)
        self.last_stats.update(points=float(len(vox)), total_ms=1e3 * (time.perf_counter() - t0),
                               stages_ms=timing)
        R, t = frame.base_T_cam[:3, :3], frame.base_T_cam[:3, 3]
        self.last_cloud_world = np.column_stack([vox.points @ R.T + t, vox.colors])
        return gg.transform(frame.base_T_cam)


def observe_pose(world: BinWorld, view: int = 0, range_m: float = 0.35) -> np.ndarray:
    """TCP pose pointing down whose camera axis meets the bin centre range_m away; view 1
    looks from the other side (the hand turned half a turn about the vertical)."""
    tcp_T_cam = np.linalg.inv(HAND_T_TCP) @ world.hand_T_cam
    R = DOWN_R if view == 0 else np.diag([-1.0, -1.0, 1.0]) @ DOWN_R
    target = np.array([0.0, 0.0, 0.02])
    p = target - R @ (tcp_T_cam[:3, 3] + range_m * tcp_T_cam[:3, 2])
    return make_T(R, p)


class BinScene:
    """One seeded bin scene, cleared attempt by attempt."""

    def __init__(self, cfg: CellConfig, objects: list[EvalObject], index: int, seed: int,
                 detector: str, in_water: bool = False, colors: str = "random",
                 rank: str = "detector"):
        self.cfg, self.objects, self.index, self.rank = cfg, objects, index, rank
        self.rng = np.random.default_rng([seed, index])
        look = Appearance.make("palette" if colors == "palette" else "random", len(objects), [seed, index])
        self.world = BinWorld(cfg, objects, self.rng, in_water, look)
        self.perception = BinPerception(cfg, detector, seed + index, use_colors=colors != "none")
        self.environment = environment_points()
        self.precisions: list[dict[str, float]] = []
        self.examples: list[GraspExample] = []
        self.ending = ""
        self.out_of_bin = 0   # objects knocked out of the bin (neither picked nor left in it)
        self.put_back = 0     # objects the operator put back (knocked out) or moved off a wall

    def settle(self, seconds: float = 1.5) -> None:
        """Let the dropped objects fall for `seconds`, then until they are at rest."""
        self.world.teleport_hand(observe_pose(self.world))
        self.world.step(seconds)
        self.world.settle()

    def judge_frame(self, gg: GraspGroup, count: int) -> tuple[np.ndarray, list[str | None]]:
        """The judge's mu for the top `count` grasps on the true meshes of what is in the bin,
        and the object each closes on (None: none)."""
        inside = self.world.in_bin()
        objs = [SceneObject.place(self.objects[i].mesh, self.world.object_pose(i), 0.003)
                for i in inside]
        mu, held = GraspJudge(objs, self.environment, self.cfg.perception.gripper).judge(gg[:count])
        return mu, [self.objects[inside[h]].name if h >= 0 else None for h in held]

    def opening(self, gg: GraspGroup, k: int) -> float:
        """The jaws' opening for grasp k: its width plus a little, not fully open (the
        collision check placed the pads there, and a fully open pad lands on whatever lies
        beside a narrow grasp)."""
        return min(float(gg.widths[k]) + OPEN_MARGIN_M, self.cfg.robot.gripper.max_width_m)

    def judged_order(self, gg: GraspGroup) -> GraspGroup:
        """The grasps in the judge's order (truth, evaluation only): those closing on an
        object by their force-closure friction, lowest first, then the rest as they were."""
        mu, held = self.judge_frame(gg, len(gg))
        closes = np.array([h is not None for h in held]) & np.isfinite(mu)
        key = np.where(closes, mu, np.inf)
        return gg[np.argsort(key, kind="stable")]

    def executable(self, gg: GraspGroup) -> tuple[int, np.ndarray] | None:
        """The best grasp the hand can reach without any part of it (pads at the grasp's
        opening, housing, camera) in the bin, and its TCP pose; None when there is none. A parallel grasp is the same turned half a
        turn about its approach: both turns are tried, the camera toward the bin centre first."""
        for k in range(len(gg)):
            goal = base_T_tcp_from_grasp(gg.poses()[k], float(gg.depths[k]))
            opening = self.opening(gg, k)
            flipped = goal @ np.diag([-1.0, -1.0, 1.0, 1.0])
            # The wrist camera sits on the hand's -x side.
            turns = (goal, flipped) if -goal[:2, 0] @ -goal[:2, 3] >= 0 else (flipped, goal)
            for T in turns:
                pre = T.copy()
                pre[:3, 3] -= PREGRASP_M * T[:3, 2]
                if self.world.hand_clear_of_bin(T, opening) and self.world.hand_clear_of_bin(pre, opening):
                    return k, T
        return None

    def look(self, view: int) -> tuple[np.ndarray, object]:
        """Observe from `view`: the observing TCP pose and the frame."""
        w = self.world
        observe = observe_pose(w, view)
        w.teleport_hand(observe)
        w.set_fingers(self.cfg.robot.gripper.max_width_m)
        w.step(0.2)
        return observe, w.camera.capture(int(w.data.time * 1e9))

    def attempt(self, n: int) -> GraspAttempt | None:
        """Look, grasp, lift, judge. None when no view and no approach gives a grasp the
        hand can reach: first straight down from this side of the bin, then from the other
        side, then (for objects against a wall) approaches leaning 25 deg toward each wall,
        which keep the hand off it."""
        w = self.world
        pick = None
        for view, approach in LOOKS:
            if view is not None:
                observe, frame = self.look(view)
            gg = self.perception.detect(frame, approach)
            if self.rank == "oracle" and len(gg):
                gg = self.judged_order(gg)
            pick = self.executable(gg) if len(gg) else None
            if pick is not None:
                break
        if pick is None:
            return None
        k, goal = pick
        mu, held = self.judge_frame(gg, max(PRECISION_TOP, k + 1))
        self.precisions.append(precision_at_k(mu[:PRECISION_TOP]))
        if not self.examples:
            self.examples.append(GraspExample(self.perception.last_cloud_world, gg, k))
        before = {i: w.object_pose(i)[2, 3] for i in w.in_bin()}
        # Object frames sit at their centres of mass (eval/objects.py).
        target = [i for i in w.in_bin() if self.objects[i].name == held[k]]
        cog = float(np.linalg.norm(gg.translations[k] - w.object_pose(target[0])[:3, 3])) \
            if target else float("nan")
        pre = goal.copy()
        pre[:3, 3] -= PREGRASP_M * goal[:3, 2]
        w.set_fingers(self.opening(gg, k))
        w.move_tcp(observe, pre, 0.6)
        w.move_tcp(pre, goal, 0.6)
        w.close_and_lift(goal, self.cfg.robot.gripper.travel_time_s(w.finger_opening(), 0.0), LIFT_M)
        raised = [i for i, z0 in before.items() if w.object_pose(i)[2, 3] - z0 > 0.6 * LIFT_M]
        # Held: still touching the hand after the hold (wedged between a pad and the housing
        # counts; it came out). Two objects out at once is a success for neither.
        picked = [i for i in raised if w.touched_by(i)]
        success = len(picked) == 1
        if success:
            w.remove(picked[0])
        w.set_fingers(self.cfg.robot.gripper.max_width_m)
        w.step(0.3)
        w.teleport_hand(observe_pose(w))
        w.step(0.5)
        w.settle()   # what fell comes to rest before the next look
        return GraspAttempt(self.index, n, success, self.objects[picked[0]].name if success else None,
                            float(gg.scores[k]), float(mu[k]), held[k], len(gg), k,
                            [self.objects[i].name for i in raised], len(picked), cog)

    def clear(self, protocol: ClearProtocol, max_attempts: int) -> list[GraspAttempt]:
        """Attempts until the bin is empty or the protocol ends it; `self.ending` says why."""
        self.settle()
        w = self.world
        attempts: list[GraspAttempt] = []
        fails = no_grasp = 0
        self.ending = "cleared"
        while True:
            if protocol.operator:
                inside = set(w.in_bin())
                self._operator([i for i in range(len(self.objects))
                                if not w.removed[i] and i not in inside])
            if not w.in_bin():
                break
            if len(attempts) >= max_attempts:
                self.ending = "attempt_limit"
                break
            if protocol.max_failures_in_row is not None and fails >= protocol.max_failures_in_row:
                self.ending = "failures_in_row"
                break
            a = self.attempt(len(attempts))
            if a is None:
                no_grasp += 1
                if no_grasp >= protocol.max_no_grasp:
                    self.ending = "no_grasp"
                    break
                if protocol.operator:
                    self._operator([i for i in w.in_bin() if w.wall_gap_m(i) < NUDGE_GAP_M])
                continue
            attempts.append(a)
            fails = 0 if a.success else fails + 1
        self.out_of_bin = sum(1 for i in range(len(self.objects))
                              if not w.removed[i] and i not in w.in_bin())
        return attempts

    def _operator(self, indices: list[int]) -> None:
        """The operator puts these objects down again inside the bin, off its walls."""
        if indices:
            self.world.put_back(indices, NUDGE_GAP_M)
            self.put_back += len(indices)
            self.world.teleport_hand(observe_pose(self.world))


def per_object(attempts: list[GraspAttempt]) -> dict[str, dict[str, int]]:
    """Attempts and successes by the name of the object each attempt held or aimed at."""
    out: dict[str, dict[str, int]] = {}
    for a in attempts:
        row = out.setdefault(a.target or "(none)", {"attempts": 0, "successes": 0})
        row["attempts"] += 1
        row["successes"] += int(a.success)
    return dict(sorted(out.items()))


def make_objects(spec: str, count: int, seed: int, scale: float) -> list[EvalObject]:
    """The scene's objects: `procedural` held-out shapes, or `count` drawn from pybullet's
    random_urdfs validation meshes (`random_urdfs`, folders 600-699) or from a mesh folder."""
    if spec == "procedural":
        return procedural_objects(count, seed)
    pool = random_urdf_objects("validation") if spec == "random_urdfs" else load_objects(Path(spec), scale)
    rng = np.random.default_rng([seed, 11])
    return [pool[i] for i in rng.choice(len(pool), size=count, replace=len(pool) < count)]


def run_grasps(cfg: CellConfig, objects: str = "procedural", scenes: int = 5, seed: int = 0,
               detector: str = "learned", per_scene: int = 6, scale: float = 1.0,
               clear: bool = True, show_progress: bool = True, in_water: bool = False,
               report_dir: Path | None = None, protocol: str = "bin", colors: str = "random",
               rank: str = "detector") -> dict:
    """Evaluate `detector` on `scenes` seeded bins cleared under `protocol` (PROTOCOLS); the
    result holds the issue's JSON keys. `colors`: objects, bin and table painted at random
    (`random`), in the first data sets' palette (`palette`), or random with no colours given
    to the detector (`none`: geometry only). `rank`: RANKINGS."""
    if detector not in DETECTORS:
        raise DyngraspError(f"--detector {detector!r}: one of {DETECTORS}")
    if colors not in COLOR_MODES:
        raise DyngraspError(f"--colors {colors!r}: one of {COLOR_MODES}")
    if rank not in RANKINGS:
        raise DyngraspError(f"--rank {rank!r}: one of {RANKINGS}")
    if protocol not in PROTOCOLS:
        raise DyngraspError(f"--protocol {protocol!r}: one of {tuple(PROTOCOLS)}")
    rules = PROTOCOLS[protocol]
    if scenes < 1 or per_scene < 1:
        raise DyngraspError("--scenes and --objects-per-scene must be at least 1")
    t0 = time.perf_counter()
    attempts: list[GraspAttempt] = []
    cleared, picked, total, firsts, grasps_seen, first_rank0 = 0, 0, 0, [], [], []
    out_of_bin = put_back = no_grasp = 0
    precisions: list[dict[str, float]] = []
    examples: list[tuple[int, GraspExample, bool]] = []
    endings = {"cleared": 0, "no_grasp": 0, "failures_in_row": 0, "attempt_limit": 0}
    # On stderr and only on a terminal, so logs and --json stay clean.
    bar = tqdm(range(scenes), desc="eval grasps", unit="scene", file=sys.stderr,
               disable=None if show_progress else True)
    for s in bar:
        objs = make_objects(objects, per_scene, seed * 1000 + s, scale)
        scene = BinScene(cfg, objs, s, seed, detector, in_water, colors, rank)
        try:
            got = scene.clear(rules, rules.attempts_per_object * per_scene if clear else 1)
        finally:
            scene.world.close()
        attempts += got
        total += per_scene
        picked += sum(a.success for a in got)
        cleared += int(sum(a.success for a in got) == per_scene)
        firsts.append(bool(got and got[0].success))
        if got:
            first_rank0.append(got[0].rank == 0)
        grasps_seen += [a.grasps for a in got]
        precisions += scene.precisions
        endings[scene.ending] += 1
        out_of_bin += scene.out_of_bin
        no_grasp += scene.perception.no_grasp_frames
        put_back += scene.put_back
        examples += [(s, ex, bool(got and got[0].success)) for ex in scene.examples]
        bar.set_postfix(picked=f"{picked}/{total}", cleared=cleared)
    n = len(attempts)
    cogs = np.array([a.cog_distance_m for a in attempts], float)
    ks = precisions[0].keys() if precisions else ("1", "10", "50")
    result = {
        "detector": detector, "rank": rank, "object_source": objects, "colors": colors, "scenes": scenes,
        "objects": total,
        "seed": seed, "in_water": in_water, "protocol": protocol, "attempts": n,
        "top1_success_rate": float(np.mean(firsts)),
        # How often the first attempt's grasp was the detector's very best (else the best the
        # hand could reach without its housing or camera hitting the bin).
        "top1_rank0_rate": float(np.mean(first_rank0)) if first_rank0 else 0.0,
        "attempt_success_rate": float(sum(a.success for a in attempts) / n) if n else 0.0,
        "object_success_rate": picked / total,
        "completion_rate": cleared / scenes,
        "grasps_per_scene": float(np.mean(grasps_seen)) if grasps_seen else 0.0,
        # The paper's "Influence of the Stable Score": how far the executed grasps pass from
        # their objects' centres of mass.
        "cog_distance_m_median": float(np.nanmedian(cogs)) if np.isfinite(cogs).any() else None,
        "scene_endings": endings,
        # Frames with points in the bin and no grasp out of the detector: never silently empty.
        "no_grasp": no_grasp,
        "per_object": per_object(attempts),
        "objects_out_of_bin": out_of_bin,
        "operator_put_back": put_back,
        "precision_at_k": {k: float(np.mean([p[k] for p in precisions])) if precisions else 0.0
                           for k in ks},
        "wall_s": time.perf_counter() - t0,
        # JSON has no infinity: a grasp the judge fails outright reads null.
        "attempt_log": [{**asdict(a), "true_mu": a.true_mu if np.isfinite(a.true_mu) else None,
                         "cog_distance_m": a.cog_distance_m if np.isfinite(a.cog_distance_m) else None}
                        for a in attempts],
    }
    if report_dir is not None:
        from dyngrasp.eval.grasps_report import write_grasps_report  # noqa: PLC0415 - matplotlib

        result["report"] = str(write_grasps_report(Path(report_dir), result, examples))
    return result
