"""`eval catch --video`: a short run writes an mp4 with frames, and filming changes nothing."""

import imageio.v2 as imageio

from dyngrasp.config import CellConfig
from dyngrasp.eval.catch import run_catch
from dyngrasp.presets import with_overrides


def test_video_has_frames_and_does_not_change_the_run(tmp_path):
    cfg = with_overrides(CellConfig(), count=1, perception="oracle")
    filmed = run_catch(cfg, 1, 0, 3.0, tmp_path / "a", video=tmp_path / "catch.mp4")
    plain = run_catch(cfg, 1, 0, 3.0, tmp_path / "b")
    for key in ("attempts", "catches", "lost_tracks"):
        assert filmed[key] == plain[key]
    frames = [f for f in imageio.get_reader(tmp_path / "catch.mp4")]
    assert len(frames) >= 20                      # 3 s at ~10 frames per second
    assert frames[0].shape[1] > frames[0].shape[0] and frames[-1].std() > 0
