"""Grasp evaluation: objects, the bin world's physics judge, and the harness end to end."""

import numpy as np
import pytest
import trimesh

from dyngrasp.config import CellConfig
from dyngrasp.eval.bin_world import BIN_SIZE_XY, BinWorld
from dyngrasp.eval.grasps import DOWN_R, run_grasps
from dyngrasp.eval.objects import EvalObject, collision_parts, load_objects, procedural_objects
from dyngrasp.exceptions import DyngraspError
from dyngrasp.geometry import make_T


def test_procedural_objects_are_seeded_and_graspable():
    a, b = procedural_objects(6, 3), procedural_objects(6, 3)
    assert [o.name for o in a] == [o.name for o in b]
    assert all(np.allclose(x.mesh.vertices, y.mesh.vertices) for x, y in zip(a, b))
    for o in a:
        assert o.mesh.is_watertight and np.sort(o.mesh.extents)[0] <= 0.07
        assert np.allclose(o.mesh.center_mass, 0, atol=1e-6)


def test_mesh_folder_is_searched_recursively_and_scaled(tmp_path):
    (tmp_path / "sub").mkdir()
    trimesh.creation.box((30, 40, 50)).export(tmp_path / "sub" / "box.stl")
    objs = load_objects(tmp_path, scale=0.001)
    assert [o.name for o in objs] == ["box"]
    assert np.allclose(sorted(objs[0].mesh.extents), [0.03, 0.04, 0.05])
    with pytest.raises(DyngraspError, match="--scale 0.001"):
        load_objects(tmp_path)                       # 50 m across: the units are mm
    (tmp_path / "empty").mkdir()
    with pytest.raises(DyngraspError, match="no .obj or .stl"):
        load_objects(tmp_path / "empty")
    with pytest.raises(DyngraspError, match="not a folder"):
        load_objects(tmp_path / "missing")


def test_a_non_convex_mesh_is_split_into_convex_parts(tmp_path, monkeypatch):
    monkeypatch.setenv("DYNGRASP_CACHE", str(tmp_path))
    ring = trimesh.creation.annulus(r_min=0.02, r_max=0.035, height=0.02)
    assert not ring.is_convex
    parts = collision_parts(ring)
    assert len(parts) >= 2 and all(p.is_convex for p in parts)
    assert collision_parts(trimesh.creation.box((0.02, 0.02, 0.02)))[0].is_convex


def _world_with_a_box():
    box = EvalObject("box", trimesh.creation.box((0.03, 0.05, 0.04)))
    world = BinWorld(CellConfig(), [box], np.random.default_rng(0))
    world.place(0, make_T(t=(0, 0, 0.03)))
    world.teleport_hand(make_T(DOWN_R, (0, 0, 0.4)))
    world.step(1.0)
    return world


def _pick(world, tcp_xyz):
    above = make_T(DOWN_R, np.add(tcp_xyz, (0, 0, 0.1)))
    goal = make_T(DOWN_R, tcp_xyz)
    world.teleport_hand(above)
    world.set_fingers(0.085)
    world.move_tcp(above, goal, 0.6)
    world.close_and_lift(goal, 0.3, 0.15)


def test_the_bin_world_lifts_a_box_held_between_the_pads_and_not_one_missed():
    world = _world_with_a_box()
    z0 = world.object_pose(0)[2, 3]
    top = world.object_pose(0)[:3, 3]
    _pick(world, top + (0, 0, 0.0))
    assert world.object_pose(0)[2, 3] - z0 > 0.1 and world.pad_contacts(0)
    world.close()
    world = _world_with_a_box()
    _pick(world, world.object_pose(0)[:3, 3] + (0.12, 0, 0))   # beside it: closes on air
    assert world.object_pose(0)[2, 3] - z0 < 0.02 and not world.pad_contacts(0)
    world.close()


def test_eval_grasps_end_to_end_clears_part_of_a_small_bin():
    out = run_grasps(CellConfig(), "procedural", scenes=1, seed=0, per_scene=3, show_progress=False,
                     detector="analytic")
    for key in ("scenes", "objects", "attempts", "top1_success_rate", "attempt_success_rate",
                "object_success_rate", "completion_rate", "precision_at_k", "detector",
                "no_grasp", "per_object", "colors"):
        assert key in out
    assert out["colors"] == "random"
    assert sum(r["attempts"] for r in out["per_object"].values()) == out["attempts"]
    assert out["objects"] == 3 and 1 <= out["attempts"] <= 6
    assert out["object_success_rate"] >= 1 / 3
    assert set(out["precision_at_k"]) == {"1", "10", "50"}


def test_eval_grasps_under_the_papers_protocol_reports_the_operators_help():
    out = run_grasps(CellConfig(), "procedural", scenes=1, seed=0, per_scene=2, show_progress=False,
                     protocol="paper", detector="analytic")
    assert out["protocol"] == "paper" and out["objects"] == 2 and 1 <= out["attempts"] <= 6
    assert out["operator_put_back"] >= 0 and out["objects_out_of_bin"] == 0
    assert sum(out["scene_endings"].values()) == 1


def test_unknown_detector_and_protocol_are_refused():
    with pytest.raises(DyngraspError, match="detector"):
        run_grasps(CellConfig(), detector="gsnet", scenes=1)
    with pytest.raises(DyngraspError, match="--protocol 'plate'"):
        run_grasps(CellConfig(), protocol="plate", scenes=1)
    with pytest.raises(DyngraspError, match="--colors 'blue'"):
        run_grasps(CellConfig(), colors="blue", scenes=1)
    with pytest.raises(DyngraspError, match="--rank 'truth'"):
        run_grasps(CellConfig(), rank="truth", scenes=1)


def test_the_oracle_ranking_executes_a_grasp_the_judge_passes():
    """The detector's own grasps in the judge's order: the one executed closes on an object at
    the lowest friction the hand can reach, so it passes the judge (mu <= 1)."""
    out = run_grasps(CellConfig(), "procedural", scenes=2, seed=0, per_scene=3, show_progress=False,
                     detector="analytic", clear=False, rank="oracle")
    assert out["rank"] == "oracle" and out["attempts"] == 2
    for a in out["attempt_log"]:
        assert a["target"] is not None and a["true_mu"] is not None and a["true_mu"] <= 1.0


def test_a_hand_placement_counts_its_pads_and_every_edge_against_the_bin():
    world = _world_with_a_box()
    world.place(0, make_T(t=(-0.1, 0.0, 0.03)))
    sx = BIN_SIZE_XY[0]
    assert world.hand_clear_of_bin(make_T(DOWN_R, (0.0, 0.0, 0.30)), 0.085)
    assert not world.hand_clear_of_bin(make_T(DOWN_R, (0.0, 0.0, -0.003)), 0.04)   # pads in the floor
    assert world.hand_clear_of_bin(make_T(DOWN_R, (0.0, 0.0, 0.001)), 0.04)   # on it
    # 1.5 cm from the wall, closing toward it: open 6 cm, a pad stands in the wall; closed, not.
    along_x = DOWN_R @ np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    near_wall = make_T(along_x, (sx / 2 - 0.015, 0.0, 0.04))
    assert not world.hand_clear_of_bin(near_wall, 0.06)
    assert world.hand_clear_of_bin(near_wall, 0.0)
    # A grasp leaning 26 deg (met in a bin, seed 5): no corner of the housing is in the
    # wall, but an edge cuts the wall's top edge by 2 mm, and the pads stopped 3 cm short.
    R = np.array([[0.8606, -0.2837, -0.4230], [-0.2569, -0.9589, 0.1203], [-0.4398, 0.0051, -0.8981]])
    assert not world.hand_clear_of_bin(make_T(R, (0.0711, -0.0132, 0.0144)), 0.06)
    world.close()


def test_the_hand_starts_and_stops_smoothly():
    world = _world_with_a_box()
    seen = []
    world.set_hand_target = lambda T: seen.append(T[:3, 3].copy())
    world.move_tcp(make_T(DOWN_R, (0, 0, 0.2)), make_T(DOWN_R, (0, 0, 0.35)), 0.8)
    steps = np.linalg.norm(np.diff(seen, axis=0), axis=1)
    assert np.isclose(steps.sum(), 0.15) and np.allclose(seen[-1], (0, 0, 0.35))
    assert steps[0] < 0.02 * steps.max() and steps[-1] < 0.02 * steps.max()   # no dead stop
    world.close()


def test_settle_steps_until_a_dropped_object_is_at_rest():
    world = _world_with_a_box()
    world.place(0, make_T(t=(0, 0, 0.15)))
    taken = world.settle()
    v = world.data.qvel[world._obj_dofs[0]:world._obj_dofs[0] + 6]
    assert 0.1 < taken < 5.0
    assert np.linalg.norm(v[:3]) < 0.005 and np.linalg.norm(v[3:]) < 0.05
    assert world.object_pose(0)[2, 3] < 0.03     # on the floor
    world.close()


def test_the_operator_moves_an_object_off_the_wall_and_back_into_the_bin():
    world = _world_with_a_box()
    world.place(0, make_T(t=(0.13, 0, 0.03)))      # 5 cm wide along y, 3 cm along x
    world.step(0.5)
    assert world.wall_gap_m(0) < 0.01
    world.put_back([0])
    assert world.wall_gap_m(0) > 0.03 and world.in_bin() == [0]
    world.place(0, make_T(t=(0.30, 0, 0.03)))      # over the wall, on the table
    world.step(0.5)
    assert world.wall_gap_m(0) < 0 and world.in_bin() == []
    world.put_back([0])
    assert world.in_bin() == [0]
    world.close()


def test_eval_grasps_with_the_learned_detector_picks_from_a_bin():
    out = run_grasps(CellConfig(), "procedural", scenes=1, seed=0, per_scene=3, show_progress=False,
                     detector="learned", clear=False)
    assert out["detector"] == "learned" and out["attempts"] == 1
    assert out["grasps_per_scene"] >= 1


def test_in_water_some_objects_stay_suspended_and_the_rest_sink():
    boxes = [EvalObject(f"box{i}", trimesh.creation.box((0.03, 0.03, 0.03))) for i in range(2)]
    world = BinWorld(CellConfig(), boxes, np.random.default_rng(0), in_water=True)
    world.place(0, make_T(t=(-0.06, 0, 0.04)))
    world.place(1, make_T(t=(0.06, 0, 0.04)))
    world.teleport_hand(make_T(DOWN_R, (0, 0, 0.4)))
    world.step(1.0)
    assert abs(world.object_pose(0)[2, 3] - 0.04) < 0.005      # neutrally buoyant
    assert world.object_pose(1)[2, 3] < 0.025                   # sinks toward the floor
    world.close()


def test_surface_scenes_float_every_object_with_its_top_out_and_see_nothing_else():
    """The fish tank's case in the training data: the cloud holds only what stands out of
    deep water, and nearly all of it is the objects."""
    from dyngrasp.data.generate import surface_cloud
    from dyngrasp.eval.bin_world import HAND_T_TCP

    boxes = [EvalObject(f"box{i}", trimesh.creation.box((0.05, 0.03, 0.02))) for i in range(3)]
    world = BinWorld(CellConfig(), boxes, np.random.default_rng(0), surface=True)
    world.teleport_hand(make_T(DOWN_R, (0, 0, 0.45)))
    world.step(1.0)
    for i in range(3):
        z = np.asarray(boxes[i].mesh.vertices) @ world.object_pose(i)[:3, :3].T + world.object_pose(i)[:3, 3]
        assert z[:, 2].max() > world.water_m > z[:, 2].min()      # afloat, top out
    frame = world.camera.capture(0)
    tcp_T_cam = np.linalg.inv(HAND_T_TCP) @ world.hand_T_cam
    cloud = surface_cloud(CellConfig(), frame, world.water_m, tcp_T_cam)
    pw = cloud.points @ frame.base_T_cam[:3, :3].T + frame.base_T_cam[:3, 3]
    assert len(cloud) >= 30 and pw[:, 2].min() >= world.water_m - 0.011   # no floor, no walls
    world.close()
