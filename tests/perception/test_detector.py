import numpy as np
import pytest

from dyngrasp.config import CellConfig
from dyngrasp.exceptions import PerceptionInputError
from dyngrasp.perception.detector import GraspDetector
from tests.perception.synthetic import fish_cloud

DOWN = np.array([0.0, 0.0, 1.0])   # the camera looks straight down: +z is "down"


def test_get_grasp_like_the_sdk():
    pts = fish_cloud()
    clutter = np.array([[0.4, 0.4, 0.3]], np.float32)            # outside lims: cropped
    gg, cloud = GraspDetector().get_grasp(np.vstack([pts, clutter]), lims=[-0.2, 0.2, -0.2, 0.2, 0.1, 0.6],
                                          approach=DOWN, approach_thresh=np.radians(30))
    assert len(gg) >= 1
    assert cloud.dropped["outside_lims"] == 1
    assert (gg.rotation_matrices[:, :, 0] @ DOWN >= np.cos(np.radians(30)) - 1e-9).all()
    assert (np.diff(gg.scores) <= 1e-12).all()                  # best first


def test_region_mask_steers_the_grasps():
    pts = fish_cloud()
    head = pts[:, 0] > 0.02
    gg, _ = GraspDetector().get_grasp(pts, region_mask=head, approach=DOWN,
                                      approach_thresh=np.radians(30))
    assert len(gg) >= 1 and (gg.translations[:, 0] > 0.0).all()


def test_dense_keeps_more_and_collision_can_be_off():
    pts = fish_cloud()
    det = GraspDetector()
    top = det.get_grasp(pts, approach=DOWN)[0]
    dense = det.get_grasp(pts, approach=DOWN, dense=True, collision_detection=False)[0]
    assert len(dense) >= len(top)


@pytest.mark.parametrize("kw,msg", [
    ({"points": np.zeros((0, 3))}, "non-empty"),
    ({"colors": np.zeros((3, 3))}, "colors"),
    ({"approach_thresh": 0.5}, "approach"),
    ({"region_mask": np.ones(3, bool)}, "region_mask"),
])
def test_bad_input_is_named(kw, msg):
    args = {"points": fish_cloud()} | kw
    with pytest.raises(PerceptionInputError, match=msg):
        GraspDetector().get_grasp(**args)


def test_bench_perception_prints_its_keys():
    from dyngrasp.eval.bench_perception import run

    out = run(CellConfig(), frames=2, seed=0)
    for key in ("total_ms_median", "total_ms_p95", "stages_ms", "grasps_per_frame",
                "points_per_frame", "detector"):
        assert key in out
    assert set(out["stages_ms"]) == {"cloud", "normals_clusters", "candidates", "nms",
                                     "collision_centering"}
    assert out["points_per_frame"] > 0


def test_bench_perception_times_each_frame_size_on_a_strided_cloud():
    from dyngrasp.eval.bench_perception import run_sizes

    out = run_sizes(CellConfig(), [(320, 240), (640, 480)], frames=2, seed=0)
    assert set(out["sizes"]) == {"320x240", "640x480"}
    small, large = out["sizes"]["320x240"], out["sizes"]["640x480"]
    assert "no_grasp_frames" in small and out["total_ms_median"] == small["total_ms_median"]
    # Read at a stride of 2, the larger frame gives about the same cloud.
    assert abs(large["raw_points_per_frame"] - small["raw_points_per_frame"]) < 0.25 * small["raw_points_per_frame"]
