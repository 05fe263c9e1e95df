import numpy as np
import pytest

from dyngrasp.exceptions import PerceptionInputError
from dyngrasp.perception.cloud import (PointCloud, cloud_from_rgbd, crop, cropped_cloud_from_rgbd,
                                       voxel_downsample)

K = np.array([[100.0, 0, 15.5], [0, 100.0, 11.5], [0, 0, 1]])


def frame(depth_value=0.5):
    depth = np.full((24, 32), depth_value, np.float32)
    rgb = np.full((24, 32, 3), 255, np.uint8)
    return rgb, depth


def test_invalid_depth_is_dropped_and_counted():
    rgb, depth = frame()
    depth[0, :4] = 0.0
    depth[1, :3] = np.nan
    depth[2, :2] = np.inf
    depth[3, :5] = 0.05       # nearer than the minimum range
    depth[4, :6] = 9.0        # beyond the maximum
    cloud = cloud_from_rgbd(rgb, depth, K, 0.1, 3.0)
    assert cloud.dropped == {"invalid": 9, "too_near": 5, "too_far": 6}
    assert len(cloud) == 24 * 32 - 20
    assert np.isfinite(cloud.points).all() and cloud.colors.max() == 1.0
    # The optical centre pixel back-projects onto the axis.
    assert np.allclose(cloud.points[:, 2], 0.5)


@pytest.mark.parametrize("bad", ["empty", "rgb", "K"])
def test_malformed_input_says_what(bad):
    rgb, depth = frame()
    kw = {"rgb": rgb, "depth": depth, "K": K}
    if bad == "empty":
        kw["depth"] = np.zeros((0, 0), np.float32)
    elif bad == "rgb":
        kw["rgb"] = rgb[:10]
    else:
        kw["K"] = np.eye(3) * np.nan
    with pytest.raises(PerceptionInputError, match={"empty": "depth", "rgb": "rgb", "K": "K"}[bad]):
        cloud_from_rgbd(**kw)


@pytest.mark.parametrize("color_type, max_pixels", [(np.uint8, None), (np.float32, 200)])
def test_the_one_pass_crop_is_the_crop_of_the_whole_cloud(color_type, max_pixels):
    rng = np.random.default_rng(1)
    rgb, depth = frame()
    depth += rng.uniform(-0.2, 0.4, depth.shape).astype(np.float32)
    depth[0, :4], depth[1, :3], depth[2, :2], depth[3, :5] = 0.0, np.nan, np.inf, 0.05
    rgb = (rng.random(rgb.shape) * (255 if color_type == np.uint8 else 1)).astype(color_type)
    base_T_cam = np.eye(4)
    base_T_cam[:3, :3] = [[0, -1, 0], [-1, 0, 0], [0, 0, -1]]   # looking down
    base_T_cam[:3, 3] = [0.4, 0.0, 0.3]
    lims = (0.35, 0.45, -0.05, 0.05, -0.25, 0.0)
    whole = crop(cloud_from_rgbd(rgb, depth, K, 0.1, 0.7, max_pixels), lims, base_T_cam)
    one_pass = cropped_cloud_from_rgbd(rgb, depth, K, lims, base_T_cam, 0.1, 0.7, max_pixels)
    assert 0 < len(one_pass) < depth.size
    assert np.array_equal(whole.points, one_pass.points) and np.array_equal(whole.colors, one_pass.colors)
    assert whole.dropped == one_pass.dropped
    with pytest.raises(PerceptionInputError, match="lims"):
        cropped_cloud_from_rgbd(rgb, depth, K, (1.0, 0.0, 0, 1, 0, 1), base_T_cam)


def test_crop_in_another_frame_and_voxels():
    pts = np.array([[0.0, 0.0, 0.5], [0.001, 0.001, 0.501], [0.2, 0.0, 0.5], [0.0, 0.0, 2.0]], np.float32)
    cloud = PointCloud(pts, np.ones_like(pts))
    base_T_cam = np.eye(4)
    base_T_cam[:3, 3] = [1.0, 0.0, 0.0]
    kept = crop(cloud, (0.9, 1.1, -0.1, 0.1, 0.0, 1.0), base_T_cam)
    assert len(kept) == 2 and kept.dropped["outside_lims"] == 2
    merged = voxel_downsample(kept, 0.005)
    assert len(merged) == 1
    assert np.allclose(merged.points[0], pts[:2].mean(axis=0), atol=1e-6)
    with pytest.raises(PerceptionInputError, match="lims"):
        crop(cloud, (1.0, 0.0, 0, 1, 0, 1))


def test_self_filter_removes_the_gripper_and_keeps_the_target_between_the_pads():
    from dyngrasp.config import PerceptionConfig
    from dyngrasp.perception.cloud import outside_boxes
    from robots.model import RobotModel

    tcp_T_cam = RobotModel().tcp_T_cam
    in_tcp = np.array([[0.0, 0.046, -0.02],     # left pad
                       [0.0, -0.046, -0.02],    # right pad
                       [0.0, 0.0, -0.10],       # housing
                       [0.0, 0.0, 0.015],       # a target's top just beyond the fingertips
                       [0.0, 0.02, -0.01]])     # between the open pads
    cam_T_tcp = np.linalg.inv(tcp_T_cam)
    in_cam = in_tcp @ cam_T_tcp[:3, :3].T + cam_T_tcp[:3, 3]
    keep = outside_boxes(in_cam, tcp_T_cam, PerceptionConfig().self_filter_tcp)
    assert keep.tolist() == [False, False, False, True, True]
    assert in_cam[4, 2] < 0.112   # a depth cut at the pads' range drops the target as it closes


def test_a_large_frame_is_read_at_a_stride_with_the_same_geometry():
    from dyngrasp.perception.cloud import pixel_stride

    assert pixel_stride(240, 320, 76_800) == 1 and pixel_stride(480, 640, 76_800) == 2
    assert pixel_stride(720, 1280, 76_800) == 4 and pixel_stride(720, 1280, None) == 1
    h, w = 480, 640
    K = np.array([[500.0, 0, w / 2 - 0.5], [0, 500.0, h / 2 - 0.5], [0, 0, 1]])
    v, u = np.mgrid[0:h, 0:w]
    depth = (0.4 + 0.0002 * u + 0.0001 * v).astype(np.float32)   # a tilted plane
    rgb = np.zeros((h, w, 3), np.uint8)
    full = cloud_from_rgbd(rgb, depth, K)
    strided = cloud_from_rgbd(rgb, depth, K, max_pixels=76_800)
    assert len(strided) == len(full) // 4
    # Every strided point is one of the frame's own points (pixel (2u', 2v')).
    assert np.allclose(strided.points, full.points.reshape(h, w, 3)[::2, ::2].reshape(-1, 3), atol=1e-6)
    a, b = voxel_downsample(full, 0.005), voxel_downsample(strided, 0.005)
    assert len(b) >= 0.93 * len(a)   # voxels the plane only grazes may miss a strided pixel
