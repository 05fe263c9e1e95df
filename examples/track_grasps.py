"""AnyGrasp-SDK-style grasp tracking: the same grasp on a swimming fish, frame after frame.

    python examples/track_grasps.py [--frames 20]

Films the simulated tank from a camera held over the water, and works from each frame's
RGB-D, intrinsics and camera pose only, as with a real camera: the first frame's best grasp
is picked, then `GraspTracker.update` follows it by the association module's features.
"""

from __future__ import annotations

import argparse

import numpy as np

from dyngrasp.association.grasp_tracker import GraspTracker
from dyngrasp.config import CellConfig, PerceptionConfig
from dyngrasp.eval.fish_sequences import SequenceSpec, fish_sequence
from dyngrasp.perception.cloud import back_project, lims_mask


def camera_cloud(frame):
    """Points (camera frame) and colours of an RGB-D frame, and which lie in the water."""
    valid = frame.depth > 0
    points = back_project(frame.depth, frame.K)[valid]
    colors = frame.rgb[valid].astype(np.float32) / 255.0
    in_base = points @ frame.base_T_cam[:3, :3].T + frame.base_T_cam[:3, 3]
    return points, colors, lims_mask(in_base, PerceptionConfig().lims_base)


def main(frames: int = 20) -> int:
    """Prints the tracked grasp per frame; returns the frames it was found in."""
    tracker = GraspTracker(max_jump_m=0.05)
    ids, found = None, 0
    spec = SequenceSpec(seed=1, crossing=True, duration_s=frames / 10)
    for k, sf in enumerate(fish_sequence(CellConfig(), spec)):
        points, colors, water = camera_cloud(sf.frame)
        down = sf.frame.base_T_cam[:3, :3].T @ np.array([0.0, 0.0, -1.0])   # camera frame
        target_gg, curr_gg, ids_now, corres = tracker.update(
            points, colors, ids, region_mask=water, approach=down, approach_thresh=np.radians(30))
        if ids is None or len(ids_now) == 0 or ids_now[0] < 0:
            # First frame, or the target was lost: start on this frame's best grasp.
            ids = [0] if len(curr_gg) else None
            print(f"frame {k:2d}: {len(curr_gg)} grasps, " + ("tracking the best" if ids else "none"))
            continue
        ids, found = ids_now.tolist(), found + 1
        p = sf.frame.base_T_cam @ target_gg.poses()[0]
        print(f"frame {k:2d}: {len(curr_gg)} grasps, target at {np.round(p[:3, 3], 3)} m (base), "
              f"correspondence {corres[0]:.2f}")
    return found


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=20)
    main(ap.parse_args().frames)
