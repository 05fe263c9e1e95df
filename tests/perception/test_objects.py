import numpy as np

from dyngrasp.perception.objects import AXIS, CUT, EXTENT, OBJECT_DIM, at_edge_of_view, grasp_objects


def body_and_blob(rng):
    """A 10 x 2 cm body along (cos 0.4, sin 0.4) and a 3 cm round blob 20 cm away (5 mm grid)."""
    u, v = np.meshgrid(np.arange(-0.05, 0.0501, 0.005), np.arange(-0.01, 0.0101, 0.005))
    axis = np.array([np.cos(0.4), np.sin(0.4), 0.0])
    side = np.array([-axis[1], axis[0], 0.0])
    body = np.array([0.1, 0.0, 0.5]) + u.reshape(-1, 1) * axis + v.reshape(-1, 1) * side
    a, b = np.meshgrid(np.arange(-0.015, 0.0151, 0.005), np.arange(-0.015, 0.0151, 0.005))
    blob = np.column_stack([a.ravel() + 0.3, b.ravel(), np.full(a.size, 0.5)])
    return rng.permutation(np.vstack([body, blob])), axis


def test_each_grasp_reports_the_segment_it_lies_on(rng):
    points, axis = body_and_blob(rng)
    grasps = np.array([[0.06, -0.015, 0.51], [0.14, 0.015, 0.51], [0.3, 0.0, 0.51]])  # tail, head, blob
    out = grasp_objects(points, grasps, 0.008)
    assert out.shape == (3, OBJECT_DIM)
    np.testing.assert_allclose(out[:2, :3], [[0.1, 0.0, 0.5]] * 2, atol=1e-9)
    assert np.isclose(abs(out[0, AXIS] @ axis), 1.0)
    np.testing.assert_allclose(out[1, 3:], out[0, 3:])
    np.testing.assert_allclose(sorted(np.abs(out[0, EXTENT])), [0.05, 0.05], atol=2e-3)
    np.testing.assert_allclose(out[0, CUT], [0.0, 0.0])            # no edge given: none cut
    np.testing.assert_allclose(out[2], [0.3, 0.0, 0.5] + [0.0] * 7, atol=1e-9)   # round: no axis


def test_the_end_at_the_edge_of_view_is_flagged(rng):
    points, axis = body_and_blob(rng)
    edge = (points - [0.1, 0.0, 0.5]) @ axis > 0.045          # the head end is at the edge
    out = grasp_objects(points, np.array([[0.1, 0.0, 0.51]]), 0.008, at_edge=edge)
    forward = out[0, AXIS] @ axis > 0                          # the axis' sign is arbitrary
    assert out[0, 9 if forward else 8] == 1.0 and out[0, 8 if forward else 9] == 0.0


def test_edge_of_view_is_the_minimum_range_and_the_border():
    K = np.array([[100.0, 0, 50], [0, 100.0, 40], [0, 0, 1]])
    pts = np.array([[0.0, 0.0, 0.105],     # inside the minimum range's margin
                    [0.0, 0.0, 0.3],       # the image centre
                    [0.148, 0.0, 0.3],     # u = 99.3: the right border of a 100 px image
                    [0.0, -0.118, 0.3]])   # v = 0.7: the top border
    np.testing.assert_array_equal(at_edge_of_view(pts, K, 100, 80, 0.1), [True, False, True, True])


def test_no_grasps_no_objects():
    assert grasp_objects(np.zeros((5, 3)), np.zeros((0, 3)), 0.01).shape == (0, OBJECT_DIM)
