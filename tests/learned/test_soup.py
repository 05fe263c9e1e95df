"""`dyngrasp train soup`: geometry weights averaged parameter by parameter."""

import json
import subprocess
import sys

import pytest
import torch

from dyngrasp.exceptions import CheckpointError
from dyngrasp.learned.checkpoint import load_weights, save_weights
from dyngrasp.learned.network import GeometryNet, NetworkShape
from dyngrasp.learned.soup import soup


def test_the_soup_is_the_mean_of_its_ingredients(tmp_path):
    out = soup(["weights/geometry_v4.pt", "weights/geometry_v5.pt"], tmp_path / "s.pt")
    assert out["ingredients"] == ["weights/geometry_v4.pt", "weights/geometry_v5.pt"]
    s, meta = load_weights(tmp_path / "s.pt")
    a, b = load_weights("weights/geometry_v4.pt")[0], load_weights("weights/geometry_v5.pt")[0]
    moved = 0
    for (k, x), y, z in zip(s.state_dict().items(), a.state_dict().values(), b.state_dict().values()):
        if x.is_floating_point():
            assert torch.allclose(x, (y + z) / 2, atol=1e-6), k
            moved += int(not torch.allclose(x, y))
    assert moved > 10                                  # the two ingredients differ, the soup between
    assert meta["soup"] == out["ingredients"] and meta["depths_m"] == load_weights("weights/geometry_v5.pt")[1]["depths_m"]


def test_one_ingredient_or_another_shape_is_refused_by_name(tmp_path):
    with pytest.raises(CheckpointError, match="at least two"):
        soup(["weights/geometry_v5.pt"])
    save_weights(tmp_path / "small.pt", GeometryNet(NetworkShape(views=60)),
                 {"depths_m": [0.005, 0.01, 0.02, 0.03, 0.04]})
    with pytest.raises(CheckpointError, match="small.pt: network shape"):
        soup(["weights/geometry_v5.pt", tmp_path / "small.pt"])
    save_weights(tmp_path / "deep.pt", load_weights("weights/geometry_v5.pt")[0],
                 {"depths_m": [0.01, 0.02, 0.03, 0.04, 0.05]})
    with pytest.raises(CheckpointError, match="deep.pt: grasp depths"):
        soup(["weights/geometry_v5.pt", tmp_path / "deep.pt"])


def test_the_command_prints_one_json_object_last(tmp_path):
    run = subprocess.run([sys.executable, "-m", "dyngrasp.cli", "train", "soup", "weights/geometry_v4.pt",
                          "weights/geometry_v5.pt", "--export", str(tmp_path / "s.pt"), "--json"],
                         capture_output=True, text=True, check=True)
    assert json.loads(run.stdout.strip().splitlines()[-1])["export"] == str(tmp_path / "s.pt")
