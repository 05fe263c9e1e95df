"""AnyGrasp-SDK-style use of the detector on a saved RGB-D frame.

    python examples/grasps_from_saved_frame.py [frame.npz] [--detector learned]

Without a frame it first saves one wrist-camera frame of the simulated tank to
runs/examples/frame.npz (rgb, depth, K, base_T_cam), then works from that file only, as you
would with a frame from a real camera.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from dyngrasp.config import PerceptionConfig
from dyngrasp.perception.cloud import back_project, lims_mask
from dyngrasp.perception.detector import GraspDetector
from robots.gripper import base_T_tcp_from_grasp


def save_sim_frame(path: Path) -> Path:
    from sim_fish.tank import FishTank

    tank = FishTank(seed=0)
    tank.step(500)                         # let the fish swim for half a second
    f = tank.capture()
    tank.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, rgb=f.rgb, depth=f.depth, K=f.K, base_T_cam=f.base_T_cam)
    return path


def main(path: Path, detector: str = "analytic") -> int:
    """Prints the grasps `detector` (analytic or learned) finds; returns how many."""
    frame = np.load(path)
    depth, K = frame["depth"], frame["K"]
    valid = depth > 0
    points = back_project(depth, K)[valid]                       # camera frame (OpenCV)
    colors = frame["rgb"][valid].astype(np.float32) / 255.0
    # lims: the region kept, camera frame, as the SDK takes it (x, y, then depth): here the
    # water surface seen from the ready pose, 0.6 m above it. region_mask: where grasps may
    # be centred, here the water inside the tank walls (the config's base-frame box).
    base_T_cam = frame["base_T_cam"]
    in_base = points @ base_T_cam[:3, :3].T + base_T_cam[:3, 3]
    water = lims_mask(in_base, PerceptionConfig().lims_base)
    gg, cloud = GraspDetector(detector=detector).get_grasp(points, colors, lims=[-0.35, 0.35, -0.3, 0.3, 0.5, 0.66],
                                          region_mask=water,
                                          approach=np.array([0.0, 0.0, 1.0]),
                                          approach_thresh=np.radians(40))
    print(f"{detector}: {len(cloud)} points after cropping and voxels, {len(gg)} grasps")
    if len(gg) == 0:
        return 0
    best = gg[0]
    print(f"best: score {best.scores[0]:.3f}, width {best.widths[0] * 100:.1f} cm, "
          f"at {np.round(best.translations[0], 3)} m (camera frame)")
    base_T_grasp = base_T_cam @ best.poses()[0]
    base_T_tcp = base_T_tcp_from_grasp(base_T_grasp, best.depths[0])
    print(f"send the TCP to {np.round(base_T_tcp[:3, 3], 3)} m (base frame), approach "
          f"{np.round(base_T_tcp[:3, 2], 2)}")
    return len(gg)


if __name__ == "__main__":
    args = sys.argv[1:]
    detector = "analytic"
    if "--detector" in args:
        i = args.index("--detector")
        detector = args[i + 1]
        del args[i:i + 2]
    main(Path(args[0]) if args else save_sim_frame(Path("runs/examples/frame.npz")), detector)
