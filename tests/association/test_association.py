"""The temporal association module: distance, correspondence, loss, network, tracker."""

import numpy as np
import pytest
import torch

from dyngrasp.association.distance import grasp_distances
from dyngrasp.association.embedder import Embedder, load_association
from dyngrasp.association.inputs import AssociationInputs
from dyngrasp.association.loss import correspondence, supervised_contrastive
from dyngrasp.association.network import AssociationNet, AssociationShape
from dyngrasp.config import AssociationTrackerConfig, ControllerConfig, GripperConfig, WorkspaceConfig
from dyngrasp.control.algorithm1 import DynamicGraspController, State
from dyngrasp.control.predictors import MomentumPredictor
from dyngrasp.control.safety import WorkspaceBox
from dyngrasp.control.trackers import AssociationTracker, make_tracker
from dyngrasp.exceptions import CheckpointError, DyngraspError
from dyngrasp.geometry import make_T, rot_x, rot_z, top_down_R
from dyngrasp.grasp import GraspGroup
from dyngrasp.learned.checkpoint import save_weights
from dyngrasp.perception.base import PerceptionResult


def _T(yaw, t):
    return make_T(rot_z(yaw), t)


# --- grasp distance --------------------------------------------------------------------------

def test_same_grasp_on_a_moved_object_is_distance_zero():
    obj_T_g = make_T(rot_x(0.3), [0.01, 0.02, 0.0])
    for world_T_obj in (np.eye(4), _T(1.0, [0.3, -0.1, 0.2]), _T(-2.5, [0.0, 0.5, -0.2])):
        # Seen in two frames: each grasp is expressed in its object's frame at that time.
        world_T_g = world_T_obj @ obj_T_g
        back = np.linalg.inv(world_T_obj) @ world_T_g
        d = grasp_distances(obj_T_g[None], np.array([0]), back[None], np.array([0]), 0.01, 0.1)
        assert d[0, 0] == pytest.approx(0.0, abs=1e-7)


def test_distance_worked_examples_and_other_objects_are_infinite():
    a = make_T(np.eye(3), [0.0, 0.0, 0.0])
    b = make_T(rot_x(np.pi / 2), [0.003, 0.004, 0.0])   # 5 mm and a quarter turn away
    c = make_T(rot_x(np.pi), [0.0, 0.0, 0.0])          # the same grasp, fingers swapped
    d = grasp_distances(a[None], np.array([2]), np.stack([b, c, a]), np.array([2, 2, 5]), 0.01, 0.1)
    assert d[0, 0] == pytest.approx(0.005 / 0.01 + 0.1 * 0.5)
    assert d[0, 1] == pytest.approx(0.0, abs=1e-7)
    assert np.isinf(d[0, 2])
    strict = grasp_distances(a[None], np.array([2]), c[None], np.array([2]), 0.01, 0.1, symmetric=False)
    assert strict[0, 0] == pytest.approx(0.1)
    none = grasp_distances(a[None], np.array([-1]), a[None], np.array([-1]), 0.01, 0.1)
    assert np.isinf(none[0, 0])


# --- correspondence and loss -----------------------------------------------------------------

def test_cosine_correspondence_on_hand_made_features():
    f1 = torch.tensor([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    f2 = torch.tensor([[0.0, 0.0, 5.0], [3.0, 3.0, 0.0], [0.0, -1.0, 0.0]])
    s = correspondence(f1, f2).numpy()
    assert s.shape == (2, 3)
    assert np.allclose(s[0], [0.0, np.sqrt(0.5), 0.0])
    assert np.allclose(s[1], [0.0, np.sqrt(0.5), -1.0])


def test_loss_is_low_when_positives_agree_and_training_lowers_it():
    torch.manual_seed(0)
    pos = torch.eye(6, dtype=torch.bool)
    aligned = torch.eye(6)
    assert supervised_contrastive(aligned, aligned, pos, 0.1) < supervised_contrastive(aligned, aligned.roll(1, 0), pos, 0.1)
    assert float(supervised_contrastive(aligned, aligned, torch.zeros(6, 6, dtype=torch.bool), 0.1)) == 0.0
    # A tiny batch: two clouds of the same 6 grasps, jittered; the network learns to match them.
    net = AssociationNet(AssociationShape(seed_features=4, grasp_features=4, color_features=8, hidden=32, out=16))
    g = torch.Generator().manual_seed(1)
    base = [torch.randn(6, 4, generator=g), torch.randn(6, 4, generator=g),
            torch.rand(6, 16, 6, generator=g), torch.randn(6, 12, generator=g)]
    other = [x + 0.05 * torch.randn(x.shape, generator=g) for x in base]
    opt = torch.optim.Adam(net.parameters(), 1e-2)
    losses = []
    for _ in range(60):
        loss = supervised_contrastive(net(*base), net(*other), pos, 0.1)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.5 * losses[0]
    s = correspondence(net(*base), net(*other)).detach().numpy()
    assert (s.argmax(1) == np.arange(6)).all()


def test_network_rows_are_unit_and_checkpoints_round_trip(tmp_path):
    shape = AssociationShape(hidden=32, out=16)
    net = AssociationNet(shape).eval()
    x = AssociationInputs(np.random.rand(5, 64).astype(np.float32), np.random.rand(5, 256).astype(np.float32),
                          np.random.rand(5, 16, 6).astype(np.float32), np.random.rand(5, 12).astype(np.float32))
    f = Embedder(net=net)(x)
    assert f.shape == (5, 16) and np.allclose(np.linalg.norm(f, axis=1), 1.0, atol=1e-5)
    assert Embedder(net=net)(AssociationInputs.empty()).shape == (0, 16)
    path = tmp_path / "a.pt"
    save_weights(path, net, {"note": "test"}, fmt="dyngrasp-association")
    again, meta = load_association(path)
    assert meta["note"] == "test" and np.allclose(Embedder(net=again)(x), f, atol=1e-6)
    with pytest.raises(CheckpointError, match="not a dyngrasp-association"):
        save_weights(tmp_path / "g.pt", net, fmt="dyngrasp-geometry")
        load_association(tmp_path / "g.pt")
    with pytest.raises(CheckpointError, match="train association"):
        load_association(tmp_path / "missing.pt")


def test_association_weights_for_another_geometry_module_are_refused():
    from dyngrasp.learned.detector import LearnedDetector
    from dyngrasp.learned.network import GeometryNet, NetworkShape

    other = Embedder(net=AssociationNet(AssociationShape(seed_features=32, hidden=32, out=16)))
    with pytest.raises(CheckpointError, match="32 \\+ 256 features.*gives 64 \\+ 256"):
        LearnedDetector(net=GeometryNet(NetworkShape()), embedder=other)


# --- the tracker ------------------------------------------------------------------------------

def _grasps(points):
    approach = np.array([0.0, 0.0, -1.0])
    poses = [make_T(np.column_stack([approach, [0, 1, 0], np.cross(approach, [0, 1, 0])]), p) for p in points]
    return GraspGroup.from_poses(np.array(poses), np.full(len(points), 0.5), 0.04, 0.02)


def _rows(feats, grasps):
    return np.column_stack([feats, grasps.grasp_group_array[:, 4:16]])


def test_tracker_follows_the_feature_not_the_nearest_and_gates_by_position():
    e = np.eye(4)
    t = AssociationTracker(AssociationTrackerConfig(gate=False, min_similarity=0.5))
    g0 = _grasps([[0.4, 0.0, -0.2]])
    t.start(_rows(e[:1], g0)[0])
    # The target's feature now sits on the farther grasp: association follows it, nearest does not.
    g1 = _grasps([[0.401, 0.0, -0.2], [0.43, 0.0, -0.2]])
    rows = _rows(np.array([e[1], 0.9 * e[0] + 0.1 * e[1]]), g1)
    prev = g0.poses()[0]
    assert t.select(g1, rows, prev) == 1
    assert make_tracker("nearest", 0.06).select(g1, rows, prev) == 0
    # Gated: a look-alike 8 cm from where the target is expected cannot take over.
    gated = AssociationTracker(AssociationTrackerConfig(gate=True, gate_m=0.05))
    gated.start(_rows(e[:1], g0)[0])
    g2 = _grasps([[0.48, 0.0, -0.2], [0.41, 0.0, -0.2]])
    rows2 = _rows(np.array([e[0], 0.8 * e[0] + 0.6 * e[1]]), g2)
    assert gated.select(g2, rows2, prev) == 1
    # Nothing similar enough: lost.
    lost = AssociationTracker(AssociationTrackerConfig(gate=False, min_similarity=0.5))
    lost.start(_rows(e[:1], g0)[0])
    assert lost.select(g1, _rows(np.array([e[2], e[3]]), g1), prev) is None
    with pytest.raises(DyngraspError, match="C \\+ 12"):
        lost.select(g1, np.zeros((2, 12)), prev)


def test_tracker_state_across_frames_lost_target_and_reinitialisation():
    events = []
    region = WorkspaceBox(WorkspaceConfig(min_xyz=(0.2, -0.3, -0.4), max_xyz=(0.7, 0.3, -0.1)))
    tracker = AssociationTracker(AssociationTrackerConfig(gate=True, gate_m=0.05))
    c = DynamicGraspController(ControllerConfig(perception="learned", tracker="association"),
                               GripperConfig(), tracker, MomentumPredictor(10), region,
                               make_T(top_down_R(0.0), [0.4, 0.0, 0.2]),
                               make_T(top_down_R(0.0), [0.0, -0.5, 0.1]), -0.15, on_event=events.append)
    far = make_T(top_down_R(0.0), [0.4, 0.3, 0.2])
    e = np.eye(4)

    def frame(points, feats, t, scores=None):
        g = _grasps(points)
        if scores is not None:
            g.grasp_group_array[:, 0] = scores
        return PerceptionResult(g, _rows(feats, g), int(t * 1e9), np.eye(4))

    # Track starts on the best grasp (feature e1), then follows e1 as two fish swim.
    c.on_perception(frame([[0.40, 0.0, -0.2], [0.45, 0.02, -0.2]], e[[1, 2]], 0.0, [0.9, 0.5]), 0.1, far)
    assert c.state is State.TRACKING and np.allclose(tracker.feature, e[1])
    c.on_perception(frame([[0.46, 0.02, -0.2], [0.41, 0.0, -0.2]], e[[2, 1]], 0.1), 0.2, far)
    assert np.allclose(c.target[:3, 3], [0.41, 0.0, -0.2])
    # Only unlike grasps for longer than the grace period: lost, and the buffer is cleared.
    for t in (0.2, 0.3, 0.45):
        c.on_perception(frame([[0.42, 0.0, -0.2]], e[[3]], t), t + 0.1, far)
    assert c.state is State.READY and tracker.feature is None
    assert [ev.data.get("reason") for ev in events if ev.kind == "lost"] == ["association lost"]
    # Re-initialised on the next frame's best grasp, with its feature.
    c.on_perception(frame([[0.3, 0.1, -0.2]], e[[3]], 0.8), 0.9, far)
    assert c.state is State.TRACKING and np.allclose(tracker.feature, e[3])


def test_association_needs_learned_perception_and_its_weights():
    from dyngrasp.config import parse_config
    from dyngrasp.exceptions import ConfigError

    with pytest.raises(ValueError, match="perception: learned"):
        ControllerConfig(perception="analytic", tracker="association")
    assert ControllerConfig().tracker == "association"            # learned's default tracker
    assert ControllerConfig(perception="oracle").tracker == "nearest"
    cell = {"controller": {"perception": "learned", "tracker": "association"},
            "perception": {"learned": {"association_weights": None}}}
    with pytest.raises(ConfigError, match="association_weights"):
        parse_config(cell, source="test")


# --- training ---------------------------------------------------------------------------------

def test_training_on_a_fish_sequence_runs_resumes_and_exports(tmp_path):
    from dyngrasp.association.train import train
    from dyngrasp.config import AssociationTrainConfig

    cfg = AssociationTrainConfig(data=None, fish_sequences=1, fish_duration_s=1.0, out=str(tmp_path / "run"),
                                 steps=10, log_every=5, checkpoint_every=10, validation_pairs=2)
    metrics = train(cfg, progress=False, export=tmp_path / "a.pt")
    assert metrics["step"] == 10 and np.isfinite(metrics["train_loss"])
    assert (tmp_path / "run" / "pairs.npz").exists() and metrics["val_fish_anchors"] > 0
    net, meta = load_association(tmp_path / "a.pt")
    assert meta["pairs"] > 0 and net.shape.out == 256
    again = train(cfg.model_copy(update={"steps": 12}), progress=False)   # resumes at step 10
    assert again["step"] == 12
