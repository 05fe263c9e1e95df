"""Point clouds from RGB-D: back-projection, invalid-depth accounting, workspace crop, voxels.

Points are (N, 3) float32 metres in the camera frame (OpenCV: x right, y down, z forward)
unless a name says otherwise; colours are (N, 3) float32 in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from dyngrasp.exceptions import PerceptionInputError


@dataclass(frozen=True)
class PointCloud:
    """Points and colours in one frame, and how many pixels were dropped and why."""

    points: np.ndarray
    colors: np.ndarray
    dropped: dict[str, int] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.points)

    def select(self, mask: np.ndarray) -> PointCloud:
        return PointCloud(self.points[mask], self.colors[mask], dict(self.dropped))


def back_project(depth: np.ndarray, K: np.ndarray) -> np.ndarray:
    """HxWx3 points in the camera frame from planar depth (m) and 3x3 intrinsics."""
    h, w = depth.shape
    u = np.arange(w, dtype=np.float32)[None, :]
    v = np.arange(h, dtype=np.float32)[:, None]
    x = (u - K[0, 2]) / K[0, 0] * depth
    y = (v - K[1, 2]) / K[1, 1] * depth
    return np.stack([x, y, depth], axis=-1)


def pixel_stride(height_px: int, width_px: int, max_pixels: int | None) -> int:
    """The smallest pixel stride that reads at most max_pixels of a frame (1: every pixel)."""
    if not max_pixels or height_px * width_px <= max_pixels:
        return 1
    return int(np.ceil(np.sqrt(height_px * width_px / max_pixels)))


def _checked_frame(rgb, depth, K, max_pixels):
    """The frame's arrays after the input checks, read at the pixel stride for max_pixels."""
    depth = np.asarray(depth)
    if depth.ndim != 2 or depth.size == 0:
        raise PerceptionInputError(f"depth must be a non-empty HxW image, got shape {depth.shape}")
    if rgb is None or np.asarray(rgb).shape[:2] != depth.shape or np.asarray(rgb).ndim != 3:
        raise PerceptionInputError(
            f"rgb must be HxWx3 matching depth {depth.shape}, got "
            f"{None if rgb is None else np.asarray(rgb).shape}")
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3) or not np.isfinite(K).all() or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise PerceptionInputError("K must be finite 3x3 intrinsics with positive focal lengths")
    rgb = np.asarray(rgb)
    s = pixel_stride(*depth.shape, max_pixels)
    if s > 1:
        # Pixel (s u', s v') of the frame is pixel (u', v') of the strided one.
        depth, rgb = depth[::s, ::s], rgb[::s, ::s]
        K = K.copy()
        K[:2] /= s
    return rgb, depth.astype(np.float32, copy=False), K


def cloud_from_rgbd(rgb: np.ndarray, depth: np.ndarray, K: np.ndarray,
                    min_depth_m: float = 0.1, max_depth_m: float = 3.0,
                    max_pixels: int | None = None) -> PointCloud:
    """Camera-frame cloud of the valid pixels; 0, NaN, inf and out-of-range depths are dropped
    and counted in `dropped` (keys: invalid, too_near, too_far). A frame of more than
    max_pixels is read at a pixel stride (every s-th row and column): at working range a
    640x480 pixel is ~1 mm, so a 5 mm voxel grid loses nothing and the cloud stage keeps the
    cost of a small frame."""
    cloud = _pixels_to_cloud(rgb, depth, K, min_depth_m, max_depth_m, max_pixels, None, None)
    del cloud.dropped["outside_lims"]
    return cloud


def cropped_cloud_from_rgbd(rgb: np.ndarray, depth: np.ndarray, K: np.ndarray,
                            lims: tuple[float, float, float, float, float, float],
                            frame_T_cam: np.ndarray, min_depth_m: float = 0.1,
                            max_depth_m: float = 3.0, max_pixels: int | None = None) -> PointCloud:
    """`crop(cloud_from_rgbd(...), lims, frame_T_cam)` in one pass over the pixels: the same
    points, colours and counts (`outside_lims` added), without a cloud of the whole frame
    (most of a wrist frame lies outside a workspace crop)."""
    _check_lims(lims)
    return _pixels_to_cloud(rgb, depth, K, min_depth_m, max_depth_m, max_pixels, lims, frame_T_cam)


def _pixels_to_cloud(rgb, depth, K, min_depth_m, max_depth_m, max_pixels, lims, frame_T_cam) -> PointCloud:
    """The valid pixels as a camera-frame cloud, those outside lims (in frame_T_cam's frame)
    dropped; lims None: none dropped."""
    rgb, d, K = _checked_frame(rgb, depth, K, max_pixels)
    if lims is None:
        T, lo, hi = np.eye(4), np.full(3, -np.inf, np.float32), np.full(3, np.inf, np.float32)
    else:
        T = np.asarray(frame_T_cam, np.float64)
        lo, hi = np.array(lims[0::2], np.float32), np.array(lims[1::2], np.float32)
    pts, colors, counts = _project_crop(
        d, np.ascontiguousarray(rgb), K[0, 0], K[1, 1], K[0, 2], K[1, 2], float(min_depth_m),
        float(max_depth_m), np.ascontiguousarray(T[:3, :3], np.float32),
        np.ascontiguousarray(T[:3, 3], np.float32), lo, hi, rgb.dtype == np.uint8)
    dropped = dict(zip(("invalid", "too_near", "too_far", "outside_lims"), (int(c) for c in counts)))
    return PointCloud(pts, colors, dropped)


@njit(cache=True)
def _project_crop(d, rgb, fx, fy, cx, cy, dmin, dmax, R, t, lo, hi, scale):
    # The arithmetic of back_project (double, rounded to single) and lims_mask (single).
    h, w = d.shape
    pts = np.empty((h * w, 3), np.float32)
    colors = np.empty((h * w, 3), np.float32)
    counts = np.zeros(4, np.int64)
    n = 0
    for v in range(h):
        for u in range(w):
            z = d[v, u]
            if not (np.isfinite(z) and z > 0):
                counts[0] += 1
                continue
            if z < dmin:
                counts[1] += 1
                continue
            if z > dmax:
                counts[2] += 1
                continue
            x = np.float32((np.float64(np.float32(u)) - cx) / fx * np.float64(z))
            y = np.float32((np.float64(np.float32(v)) - cy) / fy * np.float64(z))
            inside = True
            for i in range(3):
                q = x * R[i, 0] + y * R[i, 1] + z * R[i, 2] + t[i]
                if not (q >= lo[i] and q <= hi[i]):
                    inside = False
            if not inside:
                counts[3] += 1
                continue
            pts[n, 0], pts[n, 1], pts[n, 2] = x, y, z
            for c in range(3):
                colors[n, c] = np.float32(rgb[v, u, c]) / np.float32(255.0) if scale else np.float32(rgb[v, u, c])
            n += 1
    return pts[:n].copy(), colors[:n].copy(), counts


def _check_lims(lims) -> None:
    if len(lims) != 6 or any(lo >= hi for lo, hi in zip(lims[0::2], lims[1::2])):
        raise PerceptionInputError(f"lims must be (xmin, xmax, ymin, ymax, zmin, zmax), got {lims}")


def lims_mask(points: np.ndarray, lims, frame_T_cam: np.ndarray | None = None) -> np.ndarray:
    """(N,) True for the points inside lims = (xmin, xmax, ymin, ymax, zmin, zmax), stated in
    the frame that frame_T_cam maps to (the camera frame itself when None)."""
    _check_lims(lims)
    lo = np.array(lims[0::2], dtype=np.float32)
    hi = np.array(lims[1::2], dtype=np.float32)
    p = points
    if frame_T_cam is not None:
        p = p @ frame_T_cam[:3, :3].T.astype(np.float32) + frame_T_cam[:3, 3].astype(np.float32)
    return ((p >= lo) & (p <= hi)).all(axis=1)


def crop(cloud: PointCloud, lims: tuple[float, float, float, float, float, float],
         frame_T_cam: np.ndarray | None = None, mask: np.ndarray | None = None) -> PointCloud:
    """Keep the points inside lims (see lims_mask; the camera frame by default, as AnyGrasp's
    `lims`). mask: the lims_mask already computed for this cloud."""
    mask = lims_mask(cloud.points, lims, frame_T_cam) if mask is None else mask
    out = cloud.select(mask)
    out.dropped["outside_lims"] = int((~mask).sum())
    return out


def checked_cloud(points: np.ndarray, region_mask: np.ndarray | None, dtype=np.float64) -> np.ndarray:
    """A detector's input as an (N, 3) array of `dtype`; PerceptionInputError for another
    shape, NaN or inf, or a region_mask that is not one bool per point."""
    points = np.asarray(points, dtype=dtype)
    if points.ndim != 2 or points.shape[1] != 3:
        raise PerceptionInputError(f"points must be (N, 3), got {points.shape}")
    if not np.isfinite(points).all():
        raise PerceptionInputError("points contain NaN or inf; drop invalid depth first")
    if region_mask is not None and np.shape(region_mask) != (len(points),):
        raise PerceptionInputError(
            f"region_mask must be one bool per point ({len(points)}), got {np.shape(region_mask)}")
    return points


def _voxel_keys(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """One integer per point naming its voxel (points non-empty)."""
    if voxel_m <= 0:
        raise PerceptionInputError(f"voxel size must be positive, got {voxel_m}")
    cells = np.floor(np.asarray(points) / voxel_m).astype(np.int64)
    cells -= cells.min(axis=0)
    span = cells.max(axis=0) + 1
    # A 1-D unique and bincounts are ~10x faster than unique rows and add.at.
    return (cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2]


def voxel_downsample(cloud: PointCloud, voxel_m: float = 0.005) -> PointCloud:
    """One point per occupied voxel: the mean of its points and colours (paper: 5 mm)."""
    if len(cloud) == 0:
        if voxel_m <= 0:
            raise PerceptionInputError(f"voxel size must be positive, got {voxel_m}")
        return cloud
    keys = _voxel_keys(cloud.points, voxel_m)
    _, inverse, counts = np.unique(keys, return_inverse=True, return_counts=True)
    n = len(counts)
    pts = np.column_stack([np.bincount(inverse, cloud.points[:, i], n) for i in range(3)]) / counts[:, None]
    cols = np.column_stack([np.bincount(inverse, cloud.colors[:, i], n) for i in range(3)]) / counts[:, None]
    return PointCloud(pts.astype(np.float32), cols.astype(np.float32), dict(cloud.dropped))


def voxel_indices(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """Index of one point (the first) in each occupied voxel, ascending."""
    if len(points) == 0:
        return np.zeros(0, np.int64)
    return np.sort(np.unique(_voxel_keys(points, voxel_m), return_index=True)[1])


def outside_boxes(points: np.ndarray, box_T_points: np.ndarray, boxes) -> np.ndarray:
    """Mask of the points lying in none of the boxes; `box_T_points` takes the points into the
    boxes' frame (each box has min_xyz, max_xyz)."""
    p = points @ box_T_points[:3, :3].T + box_T_points[:3, 3]
    keep = np.ones(len(points), dtype=bool)
    for b in boxes:
        keep &= ~np.all((p >= np.asarray(b.min_xyz)) & (p <= np.asarray(b.max_xyz)), axis=1)
    return keep


def sparse_outliers(points: np.ndarray, radius_m: float, min_neighbours: int) -> np.ndarray:
    """(N,) True for points with fewer than min_neighbours others within radius_m: the streaks
    of flying pixels at depth edges, which a single view cannot tell from thin surfaces."""
    if radius_m <= 0 or len(points) == 0:
        return np.zeros(len(points), dtype=bool)
    counts = cKDTree(points).query_ball_point(points, radius_m, return_length=True)
    return counts - 1 < min_neighbours
