"""Analytic labels: force closure, stable score, collisions and the cache, on known answers."""

import numpy as np
import pytest
import trimesh

from dyngrasp.config import GripperGeometryConfig, LabelConfig
from dyngrasp.exceptions import PerceptionInputError
from dyngrasp.grasp import GraspGroup
from dyngrasp.labels.object_labels import ObjectLabeler, friction_scores
from dyngrasp.labels.scene_labels import GraspJudge, SceneObject, precision_at_k
from dyngrasp.labels.views import fibonacci_views

SMALL = LabelConfig(points=40, views=30, angles=6)


def _grasp(t, approach, closing, depth=0.02, width=0.08):
    x = np.asarray(approach, float) / np.linalg.norm(approach)
    y = np.asarray(closing, float) / np.linalg.norm(closing)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
    pose[:3, 3] = t
    return GraspGroup.from_poses(pose[None], [1.0], [width], [depth])


def _judge(mesh, environment=np.zeros((0, 3))):
    return GraspJudge([SceneObject.place(mesh, np.eye(4), 0.003)], environment)


def test_views_are_unit_and_spread():
    v = fibonacci_views(300)
    assert v.shape == (300, 3) and np.allclose(np.linalg.norm(v, axis=1), 1)
    assert abs(v.mean(axis=0)).max() < 0.01


def test_box_across_parallel_faces_holds_at_low_friction():
    box = trimesh.creation.box((0.03, 0.05, 0.05))
    mu, held = _judge(box).judge(_grasp([0, 0, 0.025], [0, 0, -1], [1, 0, 0], depth=0.03))
    assert held[0] == 0 and mu[0] < 0.1


def test_sphere_pinched_at_the_top_fails_but_across_the_equator_holds():
    ball = trimesh.creation.icosphere(4, 0.03)
    judge = _judge(ball)
    mu_eq, _ = judge.judge(_grasp([0, 0, 0.0], [0, 0, -1], [1, 0, 0], depth=0.01))
    # Fingertips 5 mm into the top cap: the pads touch it where its normal points up.
    mu_top, held = judge.judge(_grasp([0, 0, 0.03], [0, 0, -1], [1, 0, 0], depth=0.005))
    assert mu_eq[0] < 0.2
    assert mu_top[0] > 1.0 and held[0] == 0


def test_a_wall_beside_the_object_makes_the_grasp_collide():
    box = trimesh.creation.box((0.03, 0.05, 0.05))
    grasp = _grasp([0, 0, 0.025], [0, 0, -1], [1, 0, 0], depth=0.03)
    wall = np.array([[x, y, z] for x in [0.024] for y in np.linspace(-0.05, 0.05, 21)
                     for z in np.linspace(-0.05, 0.05, 21)])   # where the right pad goes
    assert np.isfinite(_judge(box).judge(grasp)[0][0])
    assert np.isinf(_judge(box, wall).judge(grasp)[0][0])


def test_friction_scores_on_the_grid():
    s = friction_scores(np.array([0.0, 0.1, 0.15, 0.95, 1.0, 1.01, np.inf]), SMALL.friction_grid)
    assert np.allclose(s, [1.0, 1.0, 0.9, 0.1, 0.1, 0.0, 0.0])


def test_stable_score_is_zero_through_the_centre_of_a_sphere(tmp_path):
    ball = trimesh.creation.icosphere(3, 0.03)
    lab = ObjectLabeler(LabelConfig(points=20, views=300, angles=6), cache=tmp_path).label(ball)
    # Approaching along the normal, every in-plane turn keeps the plane through the centre.
    v = np.argmax(lab.normals @ lab.views.T, axis=1)
    along_normal = lab.stable[np.arange(len(v)), v]
    assert along_normal.max() < 0.25 and lab.stable.max() == pytest.approx(1.0)


def test_labels_are_cached_by_mesh_and_config(tmp_path):
    box = trimesh.creation.box((0.03, 0.05, 0.05))
    labeler = ObjectLabeler(SMALL, cache=tmp_path)
    first = labeler.label(box, seed=3)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    again = labeler.label(box, seed=3)
    assert np.allclose(first.scores, again.scores, atol=0.051)
    assert np.allclose(first.widths, again.widths, atol=1e-3)
    assert first.scores.shape == (40, 30, 6, 5) and 0 < first.graspness().mean() < 1
    labeler.label(box, seed=4)
    assert len(list(tmp_path.glob("*.npz"))) == 2


def test_empty_mesh_is_refused(tmp_path):
    with pytest.raises(PerceptionInputError, match="no surface"):
        ObjectLabeler(SMALL, cache=tmp_path).label(trimesh.Trimesh())


def test_precision_at_k_counts_missing_grasps_as_failures():
    p = precision_at_k(np.array([0.1, np.inf]), ks=(1, 4), thresholds=(0.5,))
    assert p == {"1": 1.0, "4": 0.25}


def test_bench_labels_reports_its_rate():
    from dyngrasp.config import parse_config
    from dyngrasp.eval import bench_labels

    cfg = parse_config({"perception": {"labels": {"points": 10, "views": 20, "angles": 4}}})
    out = bench_labels.run(cfg, "box", seed=0)
    assert out["grasps"] == 10 * 20 * 4 * 5 and out["grasps_per_s"] > 0
    assert 0 <= out["graspness_mean"] <= 1


def test_scene_labels_lose_the_grasps_a_wall_blocks(tmp_path):
    from dyngrasp.labels.scene_labels import SceneLabeler, point_labels
    from dyngrasp.geometry import make_T

    box = trimesh.creation.box((0.03, 0.05, 0.05))
    cfg = LabelConfig(points=30, views=40, angles=6)
    alone = ObjectLabeler(cfg, cache=tmp_path).label(box)
    obj = SceneObject.place(box, make_T(t=(0.0, 0.0, 0.025)), 0.003)
    wall = np.array([[0.026, y, z] for y in np.linspace(-0.06, 0.06, 25)
                     for z in np.linspace(0.0, 0.08, 17)])
    [scene] = SceneLabeler(cfg).label([obj], [alone], wall)
    assert scene.graspness.mean() < alone.graspness().mean()
    assert np.all(scene.scores <= alone.scores + 1e-6)
    near, gness = point_labels(np.array([[0.0, 0.0, 0.05], [0.3, 0.0, 0.0]]), [scene])
    assert near.tolist() == [True, False] and gness[1] == 0.0


def test_scene_collision_pass_matches_relabelling_with_obstacles(tmp_path):
    """The fast pass (stored width and centering, boxes only) removes the grasps the full
    kernel run with the obstacles removes."""
    from dyngrasp.geometry import make_T
    from dyngrasp.labels.object_labels import run_kernel
    from dyngrasp.labels.scene_labels import SceneLabeler

    box = trimesh.creation.box((0.03, 0.05, 0.05))
    cfg = LabelConfig(points=40, views=60, angles=6)
    alone = ObjectLabeler(cfg, cache=tmp_path).label(box)
    obj = SceneObject.place(box, make_T(t=(0.0, 0.0, 0.025)), 0.003)
    rng = np.random.default_rng(0)
    clutter = rng.uniform([-0.06, -0.06, 0.0], [0.06, 0.06, 0.07], size=(400, 3))
    clutter = clutter[np.abs(clutter).max(axis=1) > 0.03]   # none inside the box
    [fast] = SceneLabeler(cfg).label([obj], [alone], clutter)
    R = alone.rotations()
    mu, _, _ = run_kernel(obj.model, obj.model_normals, clutter, fast.points, R, alone.depths,
                          cfg.neighbours, GripperGeometryConfig(), cfg.min_points)
    slow = friction_scores(mu, cfg.friction_grid).reshape(alone.scores.shape)
    slow = np.where(alone.scores > 0, slow, 0.0)
    removed = fast.scores == 0
    assert (removed != (slow == 0)).mean() < 0.01
    assert (alone.scores > 0).sum() > (fast.scores > 0).sum()
