"""Object sets and scene looks: the random_urdfs splits, random colours, fish colours."""

import numpy as np
import pytest

from dyngrasp.config import CellConfig, parse_config
from dyngrasp.data.appearance import PALETTE, Appearance
from dyngrasp.eval.bin_world import build_bin_xml
from dyngrasp.eval.objects import (MAX_SIZE_M, MIN_SIZE_M, RANDOM_URDF_SPLITS, RANDOM_URDF_STREAM,
                                   RANDOM_URDF_UNUSABLE, procedural_objects, random_urdf_indices,
                                   random_urdf_objects)
from dyngrasp.exceptions import DyngraspError
from dyngrasp.geometry import make_T
from sim_fish.scene import fish_body_xml


def test_random_urdfs_splits_are_disjoint_and_in_metres():
    train, val = (set(RANDOM_URDF_SPLITS[k]) for k in ("train", "validation"))
    assert not train & val and len(val) == 100
    drawn = random_urdf_objects("train", 5, seed=3)
    assert drawn[0].name == random_urdf_objects("train", 5, seed=3)[0].name
    assert {o.name for o in drawn} != {o.name for o in random_urdf_objects("train", 5, seed=4)}
    assert all(int(o.name[4:]) < 600 for o in drawn)
    for o in drawn:
        assert MIN_SIZE_M <= o.mesh.extents.max() <= MAX_SIZE_M and o.mesh.extents.max() < 0.2
    with pytest.raises(DyngraspError, match="split 'test'"):
        random_urdf_objects("test")


def test_a_draw_never_holds_an_unusable_mesh_and_others_keep_their_draws():
    """Folder 168 has no triangles: a draw that falls on it takes another mesh, and a draw
    that does not is the one it always was."""
    split = np.array(RANDOM_URDF_SPLITS["train"])
    hit = miss = 0
    for seed in range(60):
        got = random_urdf_indices("train", 80, seed)
        assert len(set(got)) == 80 and not set(got) & set(RANDOM_URDF_UNUSABLE)
        before = np.sort(np.random.default_rng([RANDOM_URDF_STREAM, seed]).choice(split, 80, replace=False))
        if 168 in before:
            hit += 1
            assert len(set(before) - set(got)) == 1
        else:
            miss += 1
            assert np.array_equal(got, before)
    assert hit and miss
    assert 168 not in random_urdf_indices("train") and len(random_urdf_indices("validation")) == 100


def test_random_looks_are_seeded_and_leave_the_palette():
    a, b = Appearance.make("random", 6, [1, 2]), Appearance.make("random", 6, [1, 2])
    assert a == b and a != Appearance.make("random", 6, [1, 3])
    looks = [Appearance.make("random", 8, [s]) for s in range(30)]
    colours = np.array([c for look in looks for c in look.objects])
    # Every hue, and greys: not the three training colours.
    hue = np.degrees(np.arctan2(np.sqrt(3) * (colours[:, 1] - colours[:, 2]),
                                2 * colours[:, 0] - colours[:, 1] - colours[:, 2])) % 360
    assert np.histogram(hue, bins=6, range=(0, 360))[0].min() > 10
    assert (np.ptp(colours, axis=1) < 0.1).mean() > 0.15
    assert Appearance.make("palette", 4, 0).objects == (*PALETTE, PALETTE[0])
    with pytest.raises(ValueError, match="appearance 'sepia'"):
        Appearance.make("sepia", 2, 0)


def test_the_bin_is_built_in_its_look():
    objs = procedural_objects(2, 0)
    look = Appearance.make("random", 2, [0])
    xml = build_bin_xml(CellConfig(), objs, [make_T(t=(0, 0, 0.1))] * 2, look=look)
    assert " ".join(f"{v:.4f}" for v in look.objects[1]) in xml
    with pytest.raises(ValueError, match="3 object colours for 2 objects"):
        build_bin_xml(CellConfig(), objs, [make_T()] * 2, look=Appearance.make("random", 3, [0]))


def test_fish_colours_are_configurable_and_validated():
    cfg = parse_config({"sim": {"fish": {"colors": [[0.5, 0.5, 0.5], [0.2, 0.7, 0.2], [1, 0.5, 0.7]]}}},
                       CellConfig, "test")
    xml = fish_body_xml(4, np.zeros(3), 0.0, 0.2, cfg.sim.fish.colors)
    assert 'rgba="0.2 0.7 0.2 1.0"' in xml
    assert 'rgba="0.1 0.35 0.95 1.0"' in fish_body_xml(4, np.zeros(3), 0.0, 0.2)
    with pytest.raises(Exception, match="colors"):
        parse_config({"sim": {"fish": {"colors": [[2, 0, 0]]}}}, CellConfig, "test")
