import numpy as np

from dyngrasp.perception.objects import grasp_objects


def test_each_grasp_reports_the_segment_it_lies_on(rng):
    # A 10 x 2 cm body along (cos 0.4, sin 0.4) and a 3 cm round blob 20 cm away (5 mm grid).
    u, v = np.meshgrid(np.arange(-0.05, 0.0501, 0.005), np.arange(-0.01, 0.0101, 0.005))
    axis = np.array([np.cos(0.4), np.sin(0.4), 0.0])
    side = np.array([-axis[1], axis[0], 0.0])
    body = np.array([0.1, 0.0, 0.5]) + u.reshape(-1, 1) * axis + v.reshape(-1, 1) * side
    a, b = np.meshgrid(np.arange(-0.015, 0.0151, 0.005), np.arange(-0.015, 0.0151, 0.005))
    blob = np.column_stack([a.ravel() + 0.3, b.ravel(), np.full(a.size, 0.5)])
    points = rng.permutation(np.vstack([body, blob]))
    grasps = np.array([[0.06, -0.015, 0.51], [0.14, 0.015, 0.51], [0.3, 0.0, 0.51]])  # tail, head, blob
    out = grasp_objects(points, grasps, 0.008)
    np.testing.assert_allclose(out[:2, :3], [[0.1, 0.0, 0.5]] * 2, atol=1e-9)
    assert np.isclose(abs(out[0, 3:] @ axis), 1.0)
    np.testing.assert_allclose(out[1, 3:], out[0, 3:])
    np.testing.assert_allclose(out[2], [0.3, 0.0, 0.5, 0.0, 0.0, 0.0], atol=1e-9)   # round: no axis


def test_no_grasps_no_objects():
    assert grasp_objects(np.zeros((5, 3)), np.zeros((0, 3)), 0.01).shape == (0, 6)
