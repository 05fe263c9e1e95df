"""Measuring a tracked grasp on its object: centre and yaw from the grasps around it, speed from
the ends of its segment."""

import numpy as np
import pytest

from dyngrasp.control.centring import long_axis_yaw, mean_yaw, object_grasps, seen_end_speed


def test_object_grasps_follow_chains_and_stop_at_gaps_and_the_radius():
    body = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.04, 0.0, 0.0], [0.06, 0.0, 0.0]])
    other = np.array([[0.0, 0.1, 0.0]])                       # 10 cm away: another object
    far_end = np.array([[0.08, 0.0, 0.0]])                    # chained, but beyond the radius
    pts = np.vstack([body, other, far_end])
    own = object_grasps(pts, 0, link_m=0.03, radius_m=0.07)
    assert sorted(own.tolist()) == [0, 1, 2, 3]
    assert object_grasps(pts, 4, 0.03, 0.07).tolist() == [4]
    twin = np.vstack([pts, pts[4:5]])                         # a second grasp at the same point
    assert sorted(object_grasps(twin, 4, 0.03, 0.07).tolist()) == [4, 6]


def test_the_centre_of_a_body_does_not_slide_with_the_grasp_picked():
    """Which grasp of a body a frame returns changes; the centre of all of them does not."""
    body = np.column_stack([np.linspace(-0.05, 0.05, 11), np.zeros(11), np.zeros(11)])
    for idx in (0, 5, 10):
        own = object_grasps(body, idx, 0.03, 0.12)
        assert np.allclose(body[own].mean(axis=0), 0.0, atol=1e-12)


def test_long_axis_of_an_elongated_set_and_none_for_a_round_one():
    t = np.linspace(-0.05, 0.05, 9)
    yaw = 0.6
    line = np.column_stack([np.cos(yaw) * t, np.sin(yaw) * t, np.zeros_like(t)])
    got = long_axis_yaw(line + np.random.default_rng(0).normal(0, 0.002, line.shape))
    assert abs(((got - yaw + np.pi / 2) % np.pi) - np.pi / 2) < np.radians(3)
    ring = np.column_stack([np.cos(np.arange(8)), np.sin(np.arange(8)), np.zeros(8)]) * 0.03
    assert long_axis_yaw(ring) is None
    assert long_axis_yaw(line[:2]) is None


def test_mean_yaw_is_taken_modulo_a_half_turn():
    # 0.1 and pi - 0.1 are 0.2 apart for a parallel gripper, not pi - 0.2.
    assert mean_yaw(np.array([0.1, np.pi - 0.1]), np.ones(2)) == pytest.approx(0.0, abs=1e-9)
    assert mean_yaw(np.array([0.3, 0.5]), np.array([3.0, 1.0])) == pytest.approx(0.35, abs=0.01)


def _row(centre_x, lo, hi, cut=(0.0, 0.0), axis=(1.0, 0.0, 0.0)):
    """An object row (perception/object_row.py) of a segment along `axis` through x = centre_x."""
    return np.r_[centre_x, 0.0, -0.2, axis, lo, hi, cut]


def test_seen_end_speed_follows_the_tips_not_the_centroid():
    # A 10 cm body moves 1 cm along x in 0.1 s; the next view loses its front 3 cm to the edge.
    before = _row(0.50, -0.05, 0.05)
    after_cut = _row(0.495, -0.035, 0.035, cut=(0.0, 1.0))   # centroid moved back 5 mm
    speed, axis = seen_end_speed(before, after_cut, 0.1)
    assert axis == pytest.approx([1.0, 0.0])
    assert speed == pytest.approx(0.1)                        # from the back tip alone
    whole = _row(0.51, -0.05, 0.05)
    assert seen_end_speed(before, whole, 0.1)[0] == pytest.approx(0.1)
    # Principal axes carry no sign: the same body with its axis flipped gives the same motion.
    flipped = _row(0.51, -0.05, 0.05, axis=(-1.0, 0.0, 0.0))
    speed, axis = seen_end_speed(before, flipped, 0.1)
    assert speed * axis == pytest.approx([0.1, 0.0])


def test_seen_end_speed_needs_a_tip_seen_twice_and_an_elongated_body():
    before = _row(0.50, -0.05, 0.05, cut=(1.0, 0.0))
    assert seen_end_speed(before, _row(0.51, -0.05, 0.05, cut=(0.0, 1.0)), 0.1) is None
    assert seen_end_speed(_row(0.5, -0.05, 0.05), _row(0.51, -0.05, 0.05, cut=(1.0, 1.0)), 0.1) is None
    round_row = _row(0.51, 0.0, 0.0, axis=(0.0, 0.0, 0.0))
    assert seen_end_speed(_row(0.5, -0.05, 0.05), round_row, 0.1) is None
    assert seen_end_speed(_row(0.5, -0.05, 0.05), _row(0.51, -0.05, 0.05), 0.0) is None
