"""`eval catch --report`: a short run writes a well-formed HTML page whose images all open."""

from html.parser import HTMLParser

import matplotlib.pyplot as plt

from dyngrasp.config import CellConfig
from dyngrasp.eval.catch import run_catch
from dyngrasp.presets import with_overrides


class _Images(HTMLParser):
    def __init__(self):
        super().__init__()
        self.src, self.tags = [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        if tag == "img":
            self.src.append(dict(attrs)["src"])


def test_catch_report_is_well_formed(tmp_path):
    cfg = with_overrides(CellConfig(), count=2)
    summary = run_catch(cfg, 1, 0, 15.0, tmp_path / "runs", tmp_path / "report")
    page = (tmp_path / "report" / "index.html").read_text()
    parser = _Images()
    parser.feed(page)
    parser.close()
    assert {"html", "table", "img"} <= set(parser.tags)
    assert len(parser.src) == 3 + summary["attempts"]   # 3 summary plots + one per attempt
    for src in parser.src:
        image = plt.imread(tmp_path / "report" / src)
        assert image.shape[0] > 50 and image.shape[1] > 50 and image.std() > 0


def test_grasps_report_is_well_formed(tmp_path):
    from dyngrasp.eval.grasps import run_grasps

    summary = run_grasps(CellConfig(), "procedural", scenes=1, seed=0, per_scene=2,
                         show_progress=False, report_dir=tmp_path / "report")
    page = (tmp_path / "report" / "index.html").read_text()
    parser = _Images()
    parser.feed(page)
    parser.close()
    assert {"html", "table", "img"} <= set(parser.tags)
    assert len(parser.src) == 2 + (1 if summary["attempts"] else 0)   # 2 summary plots + bin 0
    for src in parser.src:
        image = plt.imread(tmp_path / "report" / src)
        assert image.shape[0] > 50 and image.shape[1] > 50 and image.std() > 0
