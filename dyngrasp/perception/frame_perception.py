"""`analytic` and `learned` perception: RGB-D frame -> cloud -> workspace crop -> voxels ->
the detector's grasps.

Sees only what a robot sees: the frame, its intrinsics and the camera pose at capture.
"""

from __future__ import annotations

import time

import numpy as np

from dyngrasp.config import CameraConfig, PerceptionConfig
from dyngrasp.perception.base import POSE_DIM, PerceptionResult
from dyngrasp.perception.cloud import (PointCloud, cropped_cloud_from_rgbd, outside_boxes,
                                       voxel_downsample)
from dyngrasp.perception.detector import make_detector
from dyngrasp.perception.frame import RGBDFrame
from dyngrasp.perception.objects import at_edge_of_view, grasp_objects


MIN_SEEN_POINTS = 30   # voxels in the crop that make "something is there" (a fish: ~100-400)


class FramePerception:
    """Grasps on whatever lies in the workspace, approaching within a cone about straight down.
    Features per grasp: the detector's (analytic: the mean colour near the grasp; learned: the
    association module's feature vector), then the pose. Objects per grasp: the centre, long
    axis and extent of the cloud segment it lies on, and which of its ends the edge of view
    cuts (`perception.objects`)."""

    def __init__(self, cfg: PerceptionConfig, camera: CameraConfig, tcp_T_cam: np.ndarray,
                 seed: int = 0, detector: str = "analytic"):
        """tcp_T_cam: the camera's fixed mount on the gripper (`RobotModel.tcp_T_cam`)."""
        self.cfg, self.camera, self.name = cfg, camera, detector
        self.tcp_T_cam = np.asarray(tcp_T_cam, dtype=float)
        self.detector = make_detector(cfg, detector, seed)
        self.last_stats: dict[str, float] = {}
        self.last_cloud = np.zeros((0, 3))   # the voxelised camera-frame cloud of the last frame
        # Frames with something in the crop (at least MIN_SEEN_POINTS voxels) and no grasp out:
        # counted, never silent (a detector blind to an object shows here first).
        self.no_grasp_frames = 0

    def detect(self, frame: RGBDFrame) -> PerceptionResult:
        t0 = time.perf_counter()
        cloud, raw_points = self._cloud(frame)
        t1 = time.perf_counter()
        grasps, feats = self.detector.get_grasp(cloud.points, cloud.colors, *self.approach(frame))
        self.no_grasp_frames += int(len(grasps) == 0 and len(cloud) >= MIN_SEEN_POINTS)
        features = np.column_stack([feats, grasps.pose_params()]) if len(grasps) \
            else np.zeros((0, feats.shape[1] + POSE_DIM))
        t2 = time.perf_counter()
        h, w = frame.depth.shape
        edge = at_edge_of_view(cloud.points, frame.K, w, h, self.camera.min_range_m)
        objects = grasp_objects(cloud.points, grasps.translations, self.cfg.segment_link_m,
                                at_edge=edge)
        t3 = time.perf_counter()
        self.last_stats = {"cloud_ms": 1e3 * (t1 - t0), "detection_ms": 1e3 * (t2 - t1),
                           "objects_ms": 1e3 * (t3 - t2), "points": float(len(cloud)),
                           "raw_points": float(raw_points)}
        return PerceptionResult(grasps, features, frame.stamp_ns, frame.base_T_cam.copy(), t3 - t0,
                                objects)

    def approach(self, frame: RGBDFrame) -> tuple[np.ndarray, float]:
        """The approach cone (camera frame axis, half angle in rad): about straight down."""
        down_cam = frame.base_T_cam[:3, :3].T @ np.array([0.0, 0.0, -1.0])
        return down_cam, float(np.radians(self.cfg.approach_thresh_deg))

    def cloud(self, frame: RGBDFrame) -> PointCloud:
        """The camera-frame cloud the detector is given for this frame."""
        return self._cloud(frame)[0]

    def _cloud(self, frame: RGBDFrame) -> tuple[PointCloud, int]:
        cloud = cropped_cloud_from_rgbd(frame.rgb, frame.depth, frame.K, self.cfg.lims_base,
                                        frame.base_T_cam, self.camera.min_range_m,
                                        self.camera.max_range_m, self.cfg.max_pixels)
        raw_points = len(cloud)
        cloud = cloud.select(outside_boxes(cloud.points, self.tcp_T_cam, self.cfg.self_filter_tcp))
        cloud = voxel_downsample(cloud, self.cfg.voxel_m)
        # No sparse-outlier pass here (GraspDetector has one): most returns from under the water
        # drop, and what is left of a fish is sparse enough for the pass to erode it.
        self.last_cloud = cloud.points
        return cloud, raw_points
