import re
from pathlib import Path

from dyngrasp.config_reference import render

REFERENCE = Path(__file__).resolve().parents[2] / "docs" / "config-reference.md"


def test_the_committed_config_reference_is_current():
    assert REFERENCE.read_text() == render(), \
        "docs/config-reference.md is stale: run `dyngrasp docs config > docs/config-reference.md`"


def test_the_reference_names_every_section_and_the_ranges():
    text = render()
    for section in ("`controller`", "`controller.kalman`", "`service.auth`", "`perception.analytic`"):
        assert f"## {section}" in text
    assert "| `trigger_distance_m` | float | `0.055` | > 0 |" in text


def test_every_table_row_has_the_header_s_five_cells():
    rows = [line for line in render().splitlines() if line.startswith("| `")]
    cells = [len(re.split(r"(?<!\\)\|", line)) - 2 for line in rows]
    assert rows and set(cells) == {5}, [r for r, c in zip(rows, cells) if c != 5][:3]
