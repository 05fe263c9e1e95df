"""The learned geometry module: data, network, decoding, checkpoints, training, detector."""

import numpy as np
import pytest
import torch

from dyngrasp.config import CellConfig, DataConfig, GeometryTrainConfig, LearnedDetectorConfig
from dyngrasp.exceptions import CheckpointError, PerceptionInputError
from dyngrasp.geometry import grasp_rotations
from dyngrasp.learned.checkpoint import load_weights, save_weights
from dyngrasp.learned.detector import LearnedDetector, decode
from dyngrasp.learned.network import GeometryNet, NetworkShape
from dyngrasp.learned.pipeline import encode, grasp_head
from dyngrasp.learned.raster import VirtualCamera
from tests.perception.synthetic import fish_cloud


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    from dyngrasp.data.generate import generate

    out = tmp_path_factory.mktemp("data")
    cache = tmp_path_factory.mktemp("cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("DYNGRASP_CACHE", str(cache))
    manifest = generate(CellConfig(), DataConfig(pool_objects=1, mesh_objects=1, scenes=1,
                                                 objects_per_scene=2, views_per_scene=2,
                                                 label_points=24), out, progress=False)
    mp.undo()
    return out, manifest


def test_data_generate_writes_labelled_views(tiny_data):
    from dyngrasp.learned.dataset import GeometryDataset

    out, manifest = tiny_data
    assert manifest["frames"] >= 1 and manifest["points"] > 0 and manifest["size_mb"] > 0
    assert manifest["pool_objects"][1].startswith("urdf")   # a random_urdfs training mesh
    assert int(manifest["pool_objects"][1][4:]) < 600
    data = GeometryDataset(out)
    f = data.frames[0]
    assert f.points.shape[1] == 3 and (f.points[:, 2] > 0).all()
    assert (f.obj >= 0).any() and (f.obj < 2).all()
    seeds = np.flatnonzero(f.obj >= 0)[:10]
    lab = data.seed_labels(f, seeds)
    assert lab.scores.shape == (len(seeds), 300, 12, 5)
    assert 0 <= lab.scores.min() and lab.scores.max() <= 1.0
    assert np.allclose(lab.views.max(axis=1)[lab.views.max(axis=1) > 0], 1.0)


def test_a_rerun_keeps_the_scenes_written_and_a_new_recipe_starts_over(tiny_data, tmp_path, monkeypatch):
    import shutil

    from dyngrasp.data.generate import generate

    monkeypatch.setenv("DYNGRASP_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "copy"
    shutil.copytree(tiny_data[0], out)
    scene = out / "scenes" / "0.npz"
    before = scene.stat().st_mtime_ns
    data = DataConfig(pool_objects=1, mesh_objects=1, scenes=1, objects_per_scene=2,
                      views_per_scene=2, label_points=24)
    generate(CellConfig(), data, out, progress=False)
    assert scene.stat().st_mtime_ns == before          # kept, not made again
    generate(CellConfig(), data.model_copy(update={"seed": 1}), out, progress=False)
    assert scene.stat().st_mtime_ns != before          # another recipe: made anew


def test_folders_load_as_one_set_each_with_its_own_pool(tiny_data, tmp_path):
    """Two data folders train as one: frames add up, scenes point into their own folder's
    pool, and a folder labelled differently is refused by name."""
    import json
    import shutil

    from dyngrasp.exceptions import DyngraspError
    from dyngrasp.learned.dataset import GeometryDataset

    out, _ = tiny_data
    one = GeometryDataset(out)
    both = GeometryDataset([out, out])
    assert len(both.frames) == 2 * len(one.frames) and len(both.pool) == 2 * len(one.pool)
    half = len(one.scenes)
    assert (both.scenes[half].pool_ids == one.scenes[0].pool_ids + len(one.pool)).all()
    f = both.frames[len(one.frames)]
    seeds = np.flatnonzero(f.obj >= 0)[:10]
    assert np.array_equal(both.seed_labels(f, seeds).scores, one.seed_labels(one.frames[0], seeds).scores)
    other = tmp_path / "other"
    shutil.copytree(out, other)
    m = json.loads((other / "manifest.json").read_text())
    m["labels"]["angles"] = 6
    (other / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(DyngraspError, match="other"):
        GeometryDataset([out, other])


def test_view_maps_follow_the_object():
    """An object turned with the camera keeps its labels at the same templates: the map of
    the identity is the identity, and a turned object maps the turned templates back."""
    from dyngrasp.learned.dataset import view_maps
    from dyngrasp.labels.views import fibonacci_views

    own = grasp_rotations(-fibonacci_views(300), 12)
    vm, am = view_maps(np.eye(3), own)
    assert (vm == np.arange(300)[:, None]).all() and (am == np.arange(12)[None]).all()
    R = grasp_rotations(np.array([[0.3, -0.2, 0.9]]), 1)[0, 0]
    vm, am = view_maps(R, own)
    # The object-frame grasp chosen is close to the camera template seen from the object.
    q = np.einsum("ji,vajk->vaik", R, own)
    chosen = own[vm, am]
    cos_x = np.einsum("vai,vai->va", q[..., 0], chosen[..., 0])
    assert np.median(cos_x) > np.cos(np.radians(10))


def test_forward_shapes_and_determinism():
    torch.manual_seed(0)
    net = GeometryNet(NetworkShape()).eval()
    pts = fish_cloud().astype(np.float32)
    cols = np.full_like(pts, 0.5)
    with torch.no_grad():
        enc = encode(net, VirtualCamera(), pts, cols)
        again = encode(net, VirtualCamera(), pts, cols)
        seeds = np.arange(0, len(pts), 7)
        approaches = np.tile([0.0, 0.0, 1.0], (len(seeds), 1))
        s, w, st, frames, _ = grasp_head(net, enc, seeds, approaches)
    assert enc.feats.shape == (len(pts), 64) and enc.objectness.shape == (len(pts), 2)
    assert torch.equal(enc.feats, again.feats)
    assert s.shape == (len(seeds), 12, 5) and w.shape == s.shape and st.shape == (len(seeds), 12)
    assert np.allclose(frames[:, :, 0], approaches)


def test_the_inference_copy_gives_the_same_outputs_and_leaves_the_network_alone():
    torch.manual_seed(0)
    net = GeometryNet(NetworkShape()).eval()
    for m in net.modules():   # batch norms that fold into something other than identity
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
    fast = net.for_inference()
    pts = fish_cloud().astype(np.float32)
    cols = np.full_like(pts, 0.5)
    with torch.no_grad():
        a, b = encode(net, VirtualCamera(), pts, cols), encode(fast, VirtualCamera(), pts, cols)
    assert torch.allclose(a.feats, b.feats, atol=1e-4) and torch.allclose(a.objectness, b.objectness, atol=1e-4)
    assert not net.channels_last and any(isinstance(m, torch.nn.BatchNorm2d) for m in net.modules())
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fast.backbone.modules())


def test_decode_picks_the_best_angle_and_depth_by_the_stable_score():
    scores = np.zeros((2, 12, 5))
    scores[0, 3, 2] = 0.9            # seed 0: best raw score at angle 3 ...
    scores[0, 7, 4] = 0.8            # ... but angle 7 passes nearer the centre of mass
    scores[1, :, :] = 0.01           # seed 1: nothing worth keeping
    stable = np.ones((2, 12)) * 0.5
    stable[0, 7] = 0.0
    widths = np.full((2, 12, 5), 0.04)
    approaches = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    origins = np.array([[0.1, 0.0, 0.4], [0.0, 0.0, 0.4]])
    depths = np.array([0.005, 0.01, 0.02, 0.03, 0.04])
    gg, which = decode(scores, widths, stable, approaches, origins, depths, 0.022, 0.085, 0.05)
    assert which.tolist() == [0] and len(gg) == 1
    assert gg.scores[0] == pytest.approx(0.8) and gg.depths[0] == pytest.approx(0.04)
    assert np.allclose(gg.rotation_matrices[0], grasp_rotations(approaches[:1], 12)[0, 7])
    assert np.allclose(gg.translations[0], origins[0])


def test_checkpoint_errors_name_the_file_and_version(tmp_path):
    with pytest.raises(CheckpointError, match="no such checkpoint.*version 1"):
        load_weights(tmp_path / "missing.pt")
    net = GeometryNet(NetworkShape())
    good = tmp_path / "good.pt"
    save_weights(good, net, {"depths_m": [0.005, 0.01, 0.02, 0.03, 0.04]})
    cut = tmp_path / "cut.pt"
    cut.write_bytes(good.read_bytes()[:1000])
    with pytest.raises(CheckpointError, match="cut.pt: not a readable checkpoint"):
        load_weights(cut)
    ck = torch.load(good, weights_only=True)
    ck["version"] = 99
    old = tmp_path / "old.pt"
    torch.save(ck, old)
    with pytest.raises(CheckpointError, match="version 99.*reads version 1"):
        load_weights(old)
    ck["version"] = 1
    ck["shape"]["point_features"] = 32
    torch.save(ck, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="do not match"):
        load_weights(tmp_path / "other.pt")
    loaded, meta = load_weights(good)
    assert meta["depths_m"][0] == 0.005 and not loaded.training


def fish_on_floor() -> tuple[np.ndarray, np.ndarray]:
    """A synthetic fish lying on a floor seen from above (camera frame): points and colours."""
    fish = fish_cloud()
    g = np.stack(np.meshgrid(np.linspace(-0.12, 0.12, 120), np.linspace(-0.1, 0.1, 100)), -1).reshape(-1, 2)
    floor = np.column_stack([g, np.full(len(g), 0.365)]).astype(np.float32)
    floor = floor[~((np.abs(floor[:, 0]) < 0.05) & (np.abs(floor[:, 1]) < 0.013))]
    colors = np.vstack([np.tile([0.8, 0.4, 0.1], (len(fish), 1)), np.full((len(floor), 3), 0.5)])
    return np.vstack([fish, floor]), colors.astype(np.float32)


def test_the_committed_weights_load_and_find_grasps_on_a_sample_frame():
    """The default checkpoint (perception.learned.weights) on a synthetic fish lying on a floor,
    seen from above, through the SDK-shaped call (voxels, outliers, network, post-processing)."""
    from dyngrasp.perception.detector import GraspDetector

    cloud, colors = fish_on_floor()
    det = GraspDetector(detector="learned")
    gg, _ = det.get_grasp(cloud, colors, approach=np.array([0.0, 0.0, 1.0]),
                          approach_thresh=np.radians(30))
    assert len(gg) >= 1 and (np.diff(gg.scores) <= 1e-9).all()
    # On the fish: grasp centres near its points, approaching from the camera's side.
    d = np.linalg.norm(gg.translations[:, None] - fish_cloud()[None], axis=2).min(axis=1)
    assert (d < 0.02).all()
    assert (gg.rotation_matrices[:, 2, 0] >= np.cos(np.radians(30)) - 1e-6).all()


def test_half_a_turn_maps_the_raster_and_the_grasp_angles_onto_themselves():
    """What half_turn_average relies on: the turned cloud's pixels are the image's own turned
    half a turn, and each turned approach's grasp angle k is angle k turned (the same grasp:
    closing and height axes both flip)."""
    from dyngrasp.learned.detector import HALF_TURN

    cam = VirtualCamera()
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-0.1, 0.1, (50, 2)), rng.uniform(0.2, 0.5, 50)])
    uv, uv_turned = cam.project(pts), cam.project(pts * HALF_TURN)
    assert np.allclose(uv_turned, [cam.width, cam.height] - uv)
    approaches = rng.normal(size=(40, 3))
    approaches[:5] = [[1.0, 0.0, 0.0], [-0.95, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.6, 0.0, 0.8]]
    R, R_turned = grasp_rotations(approaches, 12), grasp_rotations(approaches * HALF_TURN, 12)
    turn = np.diag(HALF_TURN)
    assert np.allclose(R_turned, turn @ R @ np.diag([1.0, -1.0, -1.0]))


def test_half_turn_average_keeps_grasps_on_the_fish_and_moves_their_scores():
    """With half_turn_average the detector still finds grasps on the fish, best first, and
    deterministically; the second pass moves the scores."""
    from dyngrasp.config import PerceptionConfig
    from dyngrasp.perception.detector import GraspDetector

    cloud, colors = fish_on_floor()
    found = {}
    for turn in (False, True, True):
        cfg = PerceptionConfig(learned=LearnedDetectorConfig(half_turn_average=turn, association_weights=None))
        found.setdefault(turn, []).append(GraspDetector(cfg, "learned").get_grasp(cloud, colors)[0])
    plain, (a, b) = found[False][0], found[True]
    assert len(a) >= 2 and (np.diff(a.scores) <= 1e-9).all()
    assert np.array_equal(a.grasp_group_array, b.grasp_group_array)
    d = np.linalg.norm(a.translations[:, None] - fish_cloud()[None], axis=2).min(axis=1)
    # The best ones on the fish; geometry_v4 (trained on clouds that are all object, the tank's)
    # puts its last of seven on this synthetic floor.
    assert (d[:3] < 0.02).all() and (d < 0.02).mean() >= 0.8
    assert not (len(a) == len(plain) and np.allclose(a.scores, plain.scores))


def test_geometry_only_ignores_the_colours_passed_but_association_still_reads_them():
    """geometry_only: the same grasps whatever colours come in, the same as passing none; the
    association inputs' colour groups are still the colours passed."""
    from dyngrasp.config import PerceptionConfig
    from dyngrasp.perception.detector import GraspDetector

    def detector(geometry_only: bool) -> GraspDetector:   # fresh: seeds are drawn per call
        cfg = LearnedDetectorConfig(geometry_only=geometry_only, association_weights=None)
        return GraspDetector(PerceptionConfig(learned=cfg), "learned")

    cloud, colors = fish_on_floor()
    given = detector(True).get_grasp(cloud, colors)[0]
    repainted = detector(True).get_grasp(cloud, np.full_like(colors, 0.5))[0]
    none = detector(True).get_grasp(cloud, None)[0]
    assert len(given) >= 2
    assert np.array_equal(given.grasp_group_array, repainted.grasp_group_array)
    assert np.array_equal(given.grasp_group_array, none.grasp_group_array)
    seeing = detector(False).get_grasp(cloud, colors)[0]
    assert not (len(seeing) == len(given) and np.allclose(seeing.scores, given.scores))
    det = detector(True)
    points, _ = det.prepare(cloud, colors)
    _, inputs = det.detector.detect(points.points, points.colors)
    assert inputs.color[..., 3:].max() > 0.5   # the colours passed, not the zeros the network saw


def test_bad_inputs_are_clear_errors():
    det = LearnedDetector(net=GeometryNet(NetworkShape()))
    with pytest.raises(PerceptionInputError, match="NaN"):
        det.get_grasp(np.array([[0.0, 0.0, np.nan]] * 20, np.float32))
    with pytest.raises(PerceptionInputError, match="in front of the camera"):
        det.get_grasp(np.array([[0.0, 0.0, -0.5]] * 20, np.float32))
    with pytest.raises(PerceptionInputError, match=r"\(N, 3\)"):
        det.get_grasp(np.zeros((5, 2), np.float32))
    gg, feats = det.get_grasp(np.zeros((0, 3), np.float32))
    assert len(gg) == 0 and feats.shape == (0, 64)


def test_a_few_training_steps_lower_the_loss(tiny_data, tmp_path):
    from dyngrasp.learned.train import train

    out, _ = tiny_data
    cfg = GeometryTrainConfig(data=str(out), out=str(tmp_path / "run"), steps=40, log_every=10,
                              checkpoint_every=40, validation_frames=0, seeds=64, rotate_deg=0,
                              lr=3e-3)
    train(cfg, progress=False, export=tmp_path / "w.pt")
    import json

    rows = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    total = [sum(v for k, v in r.items() if k.startswith("train_")) for r in rows]
    assert total[-1] < total[0]
    net, meta = load_weights(tmp_path / "w.pt")
    assert meta["depths_m"] == pytest.approx([0.005, 0.01, 0.02, 0.03, 0.04])
    # Resuming at the end trains nothing more and keeps the step count.
    again = train(cfg, progress=False)
    assert again == {} or again.get("step", 40) == 40
    # Fine-tuning starts from the exported weights, not from scratch.
    tuned = cfg.model_copy(update={"init": str(tmp_path / "w.pt"), "out": str(tmp_path / "tune"),
                                   "steps": 10, "lr": 1e-12})
    train(tuned, progress=False, export=tmp_path / "tuned.pt")
    start, _ = load_weights(tmp_path / "tuned.pt")
    for a, b in zip(net.parameters(), start.parameters()):   # (norm statistics do move)
        assert torch.allclose(a, b, atol=1e-6)


def test_association_weights_of_other_geometry_weights_are_refused():
    """association_v1 was trained on geometry_v1's features; other geometry weights have the
    same shapes and other features, so pairing them is an error that names both files."""
    from dyngrasp.config import PerceptionConfig
    from dyngrasp.perception.detector import make_detector

    cfg = PerceptionConfig(learned=LearnedDetectorConfig(weights="weights/geometry_v2.pt",
                                                         association_weights="weights/association_v1.pt"))
    with pytest.raises(CheckpointError, match=r"association_v1\.pt: trained on the features of "
                                              r"weights/geometry_v1\.pt.*geometry_v2\.pt"):
        make_detector(cfg, "learned")
    cfg = PerceptionConfig(learned=LearnedDetectorConfig(weights="weights/geometry_v2.pt",
                                                         association_weights=None))
    assert make_detector(cfg, "learned").embedder is None


def test_colour_augmentations_repaint_per_object_and_drop_colours(tiny_data):
    from dyngrasp.learned.dataset import GeometryDataset, augment_colors

    frame = GeometryDataset(tiny_data[0]).frames[0]
    drop = GeometryTrainConfig(data="x", color_dropout_p=1.0)
    assert not augment_colors(frame, np.random.default_rng(0), drop).any()
    repaint = GeometryTrainConfig(data="x", repaint_p=1.0, color_jitter=0.0)
    rng = np.random.default_rng(1)
    before_hue = {j: frame.colors[frame.obj == j].mean(0) for j in np.unique(frame.obj)}
    cols = augment_colors(frame, rng, repaint)
    changed = 0
    for j in np.unique(frame.obj):
        c = cols[frame.obj == j]
        # One paint per object: every point's chroma points the same way (shading kept).
        unit = c / np.maximum(np.linalg.norm(c, axis=1, keepdims=True), 1e-6)
        bright = c.max(axis=1) > 0.05
        assert np.allclose(unit[bright], unit[bright][0], atol=0.02)
        changed += not np.allclose(c.mean(0), before_hue[j], atol=0.05)
    assert changed >= 1
    off = GeometryTrainConfig(data="x", color_jitter=0.0)
    assert np.allclose(augment_colors(frame, rng, off), frame.colors)


@pytest.mark.parametrize("paint", ["orange", "grey", "pink", "black", "none"])
def test_objectness_does_not_depend_on_hue(paint):
    """The bin-picking weights see an object by its shape: the same fish on the same floor,
    painted any colour (or with no colours given), is an object and gets grasps."""
    from dyngrasp.learned.pipeline import encode
    from dyngrasp.perception.detector import GraspDetector

    rgb = {"orange": (0.8, 0.4, 0.1), "grey": (0.5, 0.5, 0.5), "green": (0.2, 0.65, 0.25),
           "pink": (1.0, 0.55, 0.75), "black": (0.05, 0.05, 0.05), "none": None}[paint]
    cloud, colors = fish_on_floor()
    n_fish = len(fish_cloud())
    if rgb is not None:
        colors[:n_fish] = rgb
    det = GraspDetector.from_preset("bin_picking")
    given = None if rgb is None else colors
    learned = det.detector
    enc = encode(learned.net, learned.camera, cloud, np.zeros_like(cloud) if given is None else given)
    objectness = torch.softmax(enc.objectness, dim=1)[:, 1].detach().numpy()
    assert np.median(objectness[:n_fish]) > 0.5
    gg, _ = det.get_grasp(cloud, given, approach=np.array([0.0, 0.0, 1.0]), approach_thresh=np.radians(30))
    assert len(gg) >= 1


def test_augmentation_turns_then_paints_from_one_stream(tiny_data):
    """`augmented` draws the turn and jitter first, then the colours, from the same
    generator: recipes trained before `turned` was split out replay the same frames."""
    from dyngrasp.learned.dataset import GeometryDataset, augment_colors

    data = GeometryDataset(tiny_data[0])
    frame = data.frames[0]
    cfg = GeometryTrainConfig(data=[str(tiny_data[0])], repaint_p=0.5, exposure=(0.6, 1.4),
                              color_dropout_p=0.3)
    got = data.augmented(frame, np.random.default_rng(3), cfg)
    rng = np.random.default_rng(3)
    turned = data.turned(frame, rng, cfg.rotate_deg, cfg.point_jitter_m)
    colors = augment_colors(frame, rng, cfg)
    assert np.array_equal(got.points, turned.points) and np.array_equal(got.colors, colors)
    assert np.allclose(got.cam_T_world, turned.cam_T_world)
    assert not np.allclose(got.points, frame.points)
