import numpy as np
import pytest

from dyngrasp.geometry import make_T, rot_z
from dyngrasp.grasp import GRASP_ARRAY_LEN, GraspGroup


def make_group():
    poses = np.array([make_T(rot_z(a), [x, 0.0, 0.0])
                      for a, x in [(0.0, 0.0), (0.1, 0.01), (1.2, 0.0), (0.0, 0.2)]])
    return GraspGroup.from_poses(poses, [0.5, 0.9, 0.4, 0.7], 0.04, 0.02, object_ids=[1, 1, 1, 2])


def test_layout_is_graspnetapi_17_floats():
    g = make_group()
    assert g.grasp_group_array.shape == (4, GRASP_ARRAY_LEN)
    assert g.scores[1] == 0.9 and g.widths[0] == 0.04 and g.depths[0] == 0.02
    assert np.allclose(g.rotation_matrices[2], rot_z(1.2))
    assert list(g.object_ids) == [1, 1, 1, 2]
    assert len(g[1:3]) == 2 and len(g[0]) == 1


def test_sort_nms_transform_and_roundtrip(tmp_path):
    g = make_group()
    assert list(g.sort_by_score().scores) == [0.9, 0.7, 0.5, 0.4]
    kept = g.nms()   # grasp 0 is within 3 cm / 30 deg of the better grasp 1
    assert sorted(kept.scores) == [0.4, 0.7, 0.9]
    a_T_b = make_T(rot_z(0.5), [1.0, 2.0, 3.0])
    moved = g.transform(a_T_b)
    assert np.allclose(moved.poses(), a_T_b[None] @ g.poses())
    g.save_npy(tmp_path / "g.npy")
    assert np.array_equal(GraspGroup.from_npy(tmp_path / "g.npy").grasp_group_array,
                          g.grasp_group_array)


def test_bad_shape_is_refused():
    with pytest.raises(ValueError, match=r"\(N, 17\)"):
        GraspGroup(np.zeros((3, 16)))
