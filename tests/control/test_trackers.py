import numpy as np
import pytest

from dyngrasp.control.trackers import NearestTracker, make_tracker
from dyngrasp.geometry import make_T
from dyngrasp.grasp import GraspGroup


def group(points):
    poses = np.array([make_T(None, p) for p in points])
    return GraspGroup.from_poses(poses, 0.5, 0.04, 0.02)


def test_nearest_picks_closest_within_reach():
    tr = NearestTracker(0.06)
    g = group([[0.5, 0.0, 0.0], [0.42, 0.01, 0.0], [0.3, 0.0, 0.0]])
    assert tr.select(g, np.zeros((3, 2)), make_T(None, [0.4, 0.0, 0.0])) == 1


def test_nearest_loses_track_beyond_reach_or_without_grasps():
    tr = NearestTracker(0.06)
    prev = make_T(None, [0.4, 0.0, 0.0])
    assert tr.select(group([[0.5, 0.0, 0.0]]), np.zeros((1, 2)), prev) is None
    assert tr.select(GraspGroup(), np.zeros((0, 2)), prev) is None


def test_trackers_by_name():
    assert make_tracker("association", 0.06).name == "association+gating"   # gated by default
    with pytest.raises(ValueError, match="unknown tracker"):
        make_tracker("sort", 0.06)


def test_nearest_keeps_the_orientation_among_grasps_around_one_point():
    """Two grasps 1 cm from the target: the one turned like it wins over the one turned a
    quarter turn, unless orientation is given no weight; a half turn is no turn."""
    from dyngrasp.geometry import rot_x, rot_z

    target = make_T(None, [0.4, 0.0, 0.0])
    quarter = make_T(rot_x(np.pi / 2), [0.41, 0.0, 0.0])      # turned about the approach
    half = make_T(rot_x(np.pi), [0.389, 0.0, 0.0])             # the same grasp for the gripper
    g = GraspGroup.from_poses(np.array([quarter, half]), 0.5, 0.04, 0.02)
    assert NearestTracker(0.06, 0.03).select(g, np.zeros((2, 2)), target) == 1
    g = GraspGroup.from_poses(np.array([quarter, make_T(rot_z(np.pi / 2), [0.389, 0.0, 0.0])]),
                              0.5, 0.04, 0.02)
    assert NearestTracker(0.06, 0.0).select(g, np.zeros((2, 2)), target) == 0   # position alone
