"""Force closure, collision and centering on cases with known answers (the compiled kernel
that labels, the analytic detector and post-processing share)."""

from types import SimpleNamespace

import numpy as np

from dyngrasp.config import AnalyticDetectorConfig, GripperGeometryConfig
from dyngrasp.perception.analytic import AnalyticDetector
from dyngrasp.perception.cloud import PointCloud, voxel_downsample
from dyngrasp.labels.object_labels import run_kernel
from tests.perception.synthetic import fish_cloud

G = GripperGeometryConfig()


def one(points, normals, depth=0.02):
    """Evaluate one top-down candidate (grasp frame = the points' frame)."""
    p = np.asarray(points, float)
    mu, width, shift = run_kernel(p, np.asarray(normals, float), None, np.zeros((1, 3)),
                                  np.eye(3)[None], np.array([depth]), len(p), G, min_points=2)
    mu = mu[:, 0, 0].astype(float)
    return SimpleNamespace(valid=np.isfinite(mu), mu=mu, width=width[:, 0, 0], center_y=shift[:, 0, 0])


def box_faces(half_width=0.015, offset=0.0):
    """Two parallel faces of a box, normals along the closing axis y (grasp frame)."""
    x = np.linspace(0.0, 0.02, 5)
    z = np.linspace(-0.008, 0.008, 5)
    xx, zz = np.meshgrid(x, z)
    left = np.column_stack([xx.ravel(), np.full(xx.size, offset - half_width), zz.ravel()])
    right = left.copy()
    right[:, 1] = offset + half_width
    pts = np.vstack([left, right])
    nrm = np.vstack([np.tile([0, -1.0, 0], (len(left), 1)), np.tile([0, 1.0, 0], (len(right), 1))])
    return pts, nrm


def test_box_across_parallel_faces_holds_at_low_friction():
    ev = one(*box_faces())
    assert ev.valid[0] and ev.mu[0] < 0.05
    assert np.isclose(ev.width[0], 0.03 + 2 * G.width_margin_m)


def test_sphere_grasped_off_centre_fails_force_closure():
    r, c = 0.02, np.array([0.0, 0.0, 0.025])     # the fingers close on its bottom cap only
    th, ph = np.meshgrid(np.linspace(0, np.pi, 40), np.linspace(0, 2 * np.pi, 80))
    n = np.column_stack([(np.sin(th) * np.cos(ph)).ravel(), (np.sin(th) * np.sin(ph)).ravel(),
                         np.cos(th).ravel()])
    ev = one(c + r * n, n)
    assert ev.valid[0] and ev.mu[0] > 1.0
    centred = one(r * n, n)
    assert centred.mu[0] < 0.2


def test_a_wall_where_a_finger_goes_is_a_collision():
    pts, nrm = box_faces(half_width=0.035)      # 7 cm wide: fingers at |y| in [4, 5] cm
    assert one(pts, nrm).valid[0]
    wall = np.column_stack([np.full(20, 0.01), np.full(20, 0.045), np.linspace(-0.009, 0.009, 20)])
    ev = one(np.vstack([pts, wall]), np.vstack([nrm, np.tile([0, 1.0, 0], (20, 1))]))
    assert not ev.valid[0]


def test_centering_on_symmetric_and_offset_objects():
    assert abs(one(*box_faces()).center_y[0]) < 1e-7
    ev = one(*box_faces(offset=0.01))
    assert np.isclose(ev.center_y[0], 0.01, atol=1e-7)


def test_detector_finds_a_grasp_across_a_fish_seen_from_above():
    pts = fish_cloud()
    cloud = voxel_downsample(PointCloud(pts, np.ones_like(pts)), 0.005)
    det = AnalyticDetector(AnalyticDetectorConfig(), G, seed=0)
    gg, feats = det.get_grasp(cloud.points, cloud.colors, approach=np.array([0, 0, 1.0]),
                              approach_thresh=np.radians(30))
    assert len(gg) >= 1 and feats.shape == (len(gg), 3)
    best = gg[0]
    closing = best.rotation_matrices[0][:, 1]
    assert abs(closing[1]) > 0.9                             # across the body, not along it
    assert abs(best.translations[0][0]) < 0.02               # near the middle (stable score)
    assert 0.026 <= best.widths[0] <= 0.085
    assert best.rotation_matrices[0][:, 0] @ [0, 0, 1.0] > np.cos(np.radians(30))


def test_a_finger_in_a_neighbours_shadow_is_found_where_the_boxes_see_nothing():
    """Camera frame, a top-down grasp 10 cm off the optical axis: a neighbour's top 7 cm nearer
    the camera hides the space one finger goes to. The 3-box check (observed points only)
    keeps the grasp; the shadow test does not. The target's own points over a finger (between
    the pads) cast no such shadow."""
    from scipy.spatial import cKDTree

    from dyngrasp.geometry import make_T
    from dyngrasp.grasp import GraspGroup
    from dyngrasp.perception.postprocess import PostProcessor

    R = np.column_stack([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]])   # approach along camera z
    gg = GraspGroup.from_poses(np.array([make_T(R, np.array([0.05, -0.1, 0.35]))]), [0.5], [0.04], [0.02])
    x, y = np.meshgrid(np.linspace(0.035, 0.065, 16), np.linspace(-0.11, -0.09, 11))
    target = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 0.35)])
    pp = PostProcessor(neighbours=1024)
    assert not pp.fingers_in_shadow(gg, target).any()
    x, y = np.meshgrid(np.linspace(0.03, 0.045, 8), np.linspace(-0.062, -0.05, 7))
    lid = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 0.2775)])
    cloud = np.vstack([target, lid])
    assert pp.keep_mask(gg, cloud, cKDTree(cloud))[0].all()
    assert pp.fingers_in_shadow(gg, cloud).all()
    x, y = np.meshgrid(np.linspace(0.035, 0.065, 16), np.linspace(-0.118, -0.107, 6))
    own_top = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, 0.32)])
    assert not pp.fingers_in_shadow(gg, np.vstack([target, own_top])).any()
    assert not pp.fingers_in_shadow(GraspGroup(), cloud).any()
    behind_camera = GraspGroup.from_poses(np.array([make_T(R, np.array([0.05, -0.1, -0.02]))]),
                                          [0.5], [0.04], [0.02])
    assert not pp.fingers_in_shadow(behind_camera, cloud).any()
