"""`GraspDetector`: the AnyGrasp SDK's `get_grasp` call, on our detectors.

    detector = GraspDetector.from_preset("bin_picking")   # the best shipped detector for piles
    gg, cloud = detector.get_grasp(points, colors, lims=[-0.2, 0.2, -0.2, 0.2, 0.2, 0.8])
    base_T_tcp = robots.gripper.base_T_tcp_from_grasp(base_T_cam @ gg.poses()[0], gg.depths[0])

points (N, 3) in metres and colours (N, 3) in [0, 1] are in the camera frame (OpenCV: x right,
y down, z forward); `lims` crops in that frame, like the SDK's. Grasps come back in the camera
frame, best first: move them with `gg.transform(base_T_cam)`, and execute one at the TCP pose
`base_T_tcp_from_grasp` gives (robots/gripper.py states the TCP <-> grasp frame transform).
`colors` may be None: the learned module then works from geometry alone (it is trained with
colours dropped), and the analytic detector never reads them.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial import cKDTree

from dyngrasp.config import PerceptionConfig
from dyngrasp.exceptions import PerceptionInputError
from dyngrasp.grasp import GraspGroup
from dyngrasp.perception.analytic import AnalyticDetector
from dyngrasp.perception.cloud import PointCloud, crop, lims_mask, sparse_outliers, voxel_downsample


DETECTORS = ("analytic", "learned")
# Presets: (config file under configs/, detector). bin_picking is the best shipped for piles.
PRESETS = {"bin_picking": ("configs/bin_picking.yaml", "learned"),
           "cell": ("configs/cell.yaml", "learned"),
           "analytic": ("configs/cell.yaml", "analytic")}


def make_detector(cfg: PerceptionConfig, name: str, seed: int = 0):
    """The camera-frame detector called `name`: analytic (no training) or learned (the
    trained geometry module, `cfg.learned.weights`, with the association module's features,
    `cfg.learned.association_weights`)."""
    if name == "analytic":
        return AnalyticDetector(cfg.analytic, cfg.gripper, seed=seed)
    if name == "learned":
        from dyngrasp.association.embedder import Embedder  # noqa: PLC0415 - torch is heavy
        from dyngrasp.learned.detector import LearnedDetector  # noqa: PLC0415

        w = cfg.learned.association_weights
        return LearnedDetector(cfg.learned, cfg.gripper, seed=seed,
                               embedder=Embedder(w) if w else None)
    raise PerceptionInputError(f"detector {name!r}: one of {DETECTORS}")


class GraspDetector:
    """Dense 7-DoF grasps from a single-view cloud, with the `analytic` or `learned` detector."""

    def __init__(self, cfg: PerceptionConfig | None = None, detector: str = "analytic", seed: int = 0):
        self.cfg = cfg or PerceptionConfig()
        self.detector = make_detector(self.cfg, detector, seed)
        self.last_timing_ms: dict[str, float] = {}   # per stage, of the last call

    @classmethod
    def from_preset(cls, name: str = "bin_picking", seed: int = 0) -> GraspDetector:
        """A shipped preset (PRESETS), found from the package, not the working directory:
        `bin_picking` (learned, the bin-picking weights and checks), `cell` (learned, the
        fish tank's), `analytic`."""
        from dyngrasp.config import load_config  # noqa: PLC0415
        from dyngrasp.paths import REPO_ROOT  # noqa: PLC0415

        if name not in PRESETS:
            raise PerceptionInputError(f"preset {name!r}: one of {tuple(PRESETS)}")
        path, detector = PRESETS[name]
        return cls(load_config(REPO_ROOT / path).perception, detector=detector, seed=seed)

    def get_grasp(self, points: np.ndarray, colors: np.ndarray | None = None, lims=None,
                  region_mask: np.ndarray | None = None, approach: np.ndarray | None = None,
                  approach_thresh: float | None = None, dense: bool = False,
                  collision_detection: bool = True) -> tuple[GraspGroup, PointCloud]:
        """(grasps, the voxelised cloud they were found on). dense=True keeps every grasp NMS
        leaves instead of the top 100; approach_thresh (rad) needs approach."""
        if approach_thresh is not None and approach is None:
            raise PerceptionInputError("approach_thresh needs an approach direction")
        t0 = time.perf_counter()
        cloud, region = self.prepare(points, colors, lims, region_mask)
        cloud_ms = 1e3 * (time.perf_counter() - t0)
        gg, _ = self.detector.get_grasp(cloud.points, cloud.colors, approach, approach_thresh,
                                        region, collision_detection, None if dense else -1)
        self.last_timing_ms = {"cloud": cloud_ms, **self.detector.last_timing_ms}
        return gg, cloud

    def prepare(self, points: np.ndarray, colors: np.ndarray | None = None, lims=None,
                region_mask: np.ndarray | None = None) -> tuple[PointCloud, np.ndarray | None]:
        """The cloud a detector sees: finite points, cropped to lims, voxelised, flying pixels
        dropped; and region_mask carried along (None stays None)."""
        points = np.asarray(points, dtype=np.float32)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise PerceptionInputError(f"points must be a non-empty (N, 3) array, got {points.shape}")
        colors = np.zeros_like(points) if colors is None else np.asarray(colors, np.float32)
        if colors.shape != points.shape:
            raise PerceptionInputError(f"colors must match points {points.shape}, got {colors.shape}")
        keep = np.isfinite(points).all(axis=1)
        if region_mask is not None:
            region_mask = np.asarray(region_mask, dtype=bool)
            if region_mask.shape != (len(points),):
                raise PerceptionInputError(
                    f"region_mask must be one bool per point ({len(points)}), got {region_mask.shape}")
        cloud = PointCloud(points[keep], colors[keep], {"invalid": int((~keep).sum())})
        region = None if region_mask is None else region_mask[keep]
        if lims is not None:
            inside = lims_mask(cloud.points, lims)
            region = None if region is None else region[inside]
            cloud = crop(cloud, tuple(lims), mask=inside)
        if region is not None:
            # Voxels mix points, so steer seeds with the region of each voxel's nearest point.
            vox = voxel_downsample(cloud, self.cfg.voxel_m)
            region = region[cKDTree(cloud.points).query(vox.points)[1]] if len(vox) else region[:0]
            cloud = vox
        else:
            cloud = voxel_downsample(cloud, self.cfg.voxel_m)
        a = self.cfg.analytic
        keep = ~sparse_outliers(cloud.points, a.outlier_radius_m, a.outlier_min_neighbours)
        cloud = cloud.select(keep)
        cloud.dropped["outliers"] = int((~keep).sum())
        return cloud, None if region is None else region[keep]
