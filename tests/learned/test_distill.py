"""`dyngrasp train distill`: views without labels, frozen teachers or labels, a student reading no colours."""

import json

import numpy as np
import pytest
import torch

from dyngrasp.config import CellConfig, DataConfig, DistillTrainConfig, TeacherConfig
from dyngrasp.exceptions import CheckpointError, DyngraspError
from dyngrasp.learned.checkpoint import load_weights, save_weights
from dyngrasp.learned.network import GeometryNet, NetworkShape


@pytest.fixture(scope="module")
def views(tmp_path_factory):
    from dyngrasp.data.generate import generate

    out = tmp_path_factory.mktemp("views")
    manifest = generate(CellConfig(), DataConfig(pool_objects=3, scenes=2, objects_per_scene=3,
                                                 views_per_scene=2, labels=False), out, progress=False)
    return out, manifest


def test_views_without_labels_have_clouds_and_no_pool(views):
    from dyngrasp.learned.dataset import GeometryDataset
    from dyngrasp.learned.distill import load_views

    out, manifest = views
    assert manifest["labels"] is None and not (out / "pool").exists()
    loaded = load_views(out)
    assert len(loaded) == manifest["frames"] >= 2
    v = loaded[0]
    assert v.points.shape[1] == 3 and len(v.colors) == len(v.points) == len(v.region)
    assert v.region.any() and (v.points[:, 2] > 0).all() and 0 <= v.colors.min() <= v.colors.max() <= 1
    with pytest.raises(DyngraspError, match="labels: false.*train distill"):
        GeometryDataset(out)


def _cfg(out, tmp_path, **kw) -> DistillTrainConfig:
    teacher = TeacherConfig(weights="weights/geometry_v4.pt", data=str(out), colors="none")
    return DistillTrainConfig(init="weights/geometry_v1.pt", teachers=(teacher,),
                              out=str(tmp_path / "run"), seeds=64, log_every=10,
                              checkpoint_every=30, validation_frames=1, **kw)


def test_a_few_steps_bring_the_student_towards_its_teacher(views, tmp_path):
    from dyngrasp.learned.distill import distill

    out, _ = views
    cfg = _cfg(out, tmp_path, steps=30, lr=3e-3, rotate_deg=0)
    last = distill(cfg, progress=False, export=tmp_path / "s.pt")
    rows = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    total = [r["train_objectness"] + 10 * r["train_graspness"] + 15 * r["train_score"] for r in rows]
    assert total[-1] < total[0]
    assert {"val_0_objectness", "val_0_score"} <= set(last)
    net, meta = load_weights(tmp_path / "s.pt")
    assert meta["depths_m"] == pytest.approx([0.005, 0.01, 0.02, 0.03, 0.04])
    assert meta["teachers"][0]["weights"] == "weights/geometry_v4.pt"
    start, _ = load_weights("weights/geometry_v1.pt")
    assert any(not torch.allclose(a, b) for a, b in zip(net.parameters(), start.parameters()))


def test_the_student_reads_no_colours_and_the_teacher_what_it_is_told(views, monkeypatch):
    from dyngrasp.learned import distill as d

    out, _ = views
    seen = []
    real = d.encode

    def spy(net, camera, points, colors):
        seen.append(np.abs(colors).max())
        return real(net, camera, points, colors)

    monkeypatch.setattr(d, "encode", spy)
    teacher = d.Teacher(TeacherConfig(weights="weights/geometry_v4.pt", data=str(out), colors="given"))
    student, _ = load_weights("weights/geometry_v4.pt")
    d.distill_losses(student, teacher, teacher.views[0], 32, 0.0, np.random.default_rng(0), d.VirtualCamera())
    assert seen[0] > 0 and seen[1] == 0   # teacher: the rendered colours; student: none


def test_a_teacher_of_another_shape_is_refused_by_name(views, tmp_path):
    from dyngrasp.learned.distill import distill

    out, _ = views
    save_weights(tmp_path / "small.pt", GeometryNet(NetworkShape(views=60)),
                 {"depths_m": [0.005, 0.01, 0.02, 0.03, 0.04]})
    cfg = _cfg(out, tmp_path, steps=1).model_copy(update={"teachers": (
        TeacherConfig(weights=str(tmp_path / "small.pt"), data=str(out)),)})
    with pytest.raises(CheckpointError, match="small.pt: network shape"):
        distill(cfg, progress=False)


def test_a_student_equal_to_its_teacher_has_nothing_to_learn(views):
    """Same weights, same (no) colours: grasp, view and rank losses (all but the scores the
    teacher's clamp to [0, 1] moves) vanish; a student with other weights ranks the seeds
    otherwise."""
    from dyngrasp.learned import distill as d

    out, _ = views
    teacher = d.Teacher(TeacherConfig(weights="weights/geometry_v4.pt", data=str(out), colors="none"))
    same, _ = load_weights("weights/geometry_v4.pt")
    other, _ = load_weights("weights/geometry_v1.pt")
    view, cam = teacher.views[0], d.VirtualCamera()
    with torch.no_grad():
        a = d.distill_losses(same.eval(), teacher, view, 64, 0.0, np.random.default_rng(0), cam)
        b = d.distill_losses(other.eval(), teacher, view, 64, 0.0, np.random.default_rng(0), cam)
    for k in ("graspness", "view", "width", "stable", "rank"):
        assert float(a[k]) < 1e-6, k
    assert float(b["rank"]) > 0.01 and float(b["score"]) > 10 * float(a["score"])


@pytest.fixture(scope="module")
def labelled(tmp_path_factory):
    from dyngrasp.data.generate import generate

    out = tmp_path_factory.mktemp("labelled")
    generate(CellConfig(), DataConfig(pool_objects=1, scenes=1, objects_per_scene=2, views_per_scene=2,
                                      label_points=24), out, progress=False)
    return out


def test_labels_teach_where_no_weights_are_named(views, labelled, tmp_path, monkeypatch):
    """A teacher without weights is its folder's labels: `train geometry`'s losses, on a
    turned cloud with no colours; the network teacher beside it still teaches."""
    from dyngrasp.learned import distill as d

    seen = []
    real = d.frame_losses

    def spy(net, data, frame, *a):
        seen.append((np.abs(frame.colors).max(), frame.cam_T_world.copy()))
        return real(net, data, frame, *a)

    monkeypatch.setattr(d, "frame_losses", spy)
    out, _ = views
    cfg = _cfg(out, tmp_path, steps=30, rotate_deg=90).model_copy(update={
        "teachers": (TeacherConfig(weights="weights/geometry_v4.pt", data=str(out), colors="none"),
                     TeacherConfig(weights=None, data=str(labelled), share=3.0))})
    last = d.distill(cfg, progress=False)
    assert {"val_0_rank", "val_1_objectness", "val_1_score"} <= set(last)
    assert "val_1_rank" not in last                       # labels rank nothing
    assert seen and all(c == 0 for c, _ in seen)          # the student reads no colours
    original = d.LabelTeacher(cfg.teachers[1]).data.frames
    poses = {tuple(np.round(f.cam_T_world[:3, :3], 6).ravel()) for f in original}
    assert any(tuple(np.round(T[:3, :3], 6).ravel()) not in poses for _, T in seen)   # turned


def test_labels_from_a_folder_without_them_are_refused_by_name(views, tmp_path):
    from dyngrasp.learned.distill import distill

    out, _ = views
    cfg = _cfg(out, tmp_path, steps=1).model_copy(update={"teachers": (
        TeacherConfig(weights=None, data=str(out)),)})
    with pytest.raises(DyngraspError, match=f"{out.name}: a teacher with weights: null.*has none"):
        distill(cfg, progress=False)


def test_labels_at_other_depths_or_with_colours_are_refused_by_name(views, labelled, tmp_path):
    from pydantic import ValidationError

    from dyngrasp.learned.distill import distill

    out, _ = views
    save_weights(tmp_path / "deep.pt", load_weights("weights/geometry_v1.pt")[0],
                 {"depths_m": [0.01, 0.02, 0.03, 0.04, 0.05]})
    cfg = _cfg(out, tmp_path, steps=1).model_copy(update={
        "init": str(tmp_path / "deep.pt"), "teachers": (TeacherConfig(weights=None, data=str(labelled)),)})
    with pytest.raises(CheckpointError, match=f"{labelled.name}'s labels: grasp depths"):
        distill(cfg, progress=False)
    with pytest.raises(ValidationError, match="colors"):
        TeacherConfig(weights=None, data=str(labelled), colors="given")
