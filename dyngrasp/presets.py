"""Named config presets and the command line's overrides, applied to a cell config.

A perception's preset is a YAML file under configs/ that is laid over the config when that
perception is chosen: `configs/oracle.yaml` holds what the simulator-truth baseline tunes
differently (its filter, its grasp depth), so that the controller never asks which perception
it has.
"""

from __future__ import annotations

from typing import Any

import yaml

from dyngrasp.config import CellConfig, parse_config
from dyngrasp.paths import REPO_ROOT

PERCEPTION_PRESETS = {"oracle": "configs/oracle.yaml"}
# `--strategy paper` is Algorithm 1 as printed (the paper's preset, not just its catch moment);
# `--strategy intercept` brings the descent time it was measured with.
STRATEGY_PRESETS = {"paper": "configs/paper.yaml", "intercept": "configs/intercept.yaml"}


def merged(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """`base` with `over` laid on it, section by section."""
    out = dict(base)
    for k, v in over.items():
        out[k] = merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def perception_preset(perception: str) -> dict[str, Any]:
    """The preset laid over a config when `perception` is chosen ({} when it has none)."""
    return _preset(PERCEPTION_PRESETS.get(perception))


def _preset(path: str | None) -> dict[str, Any]:
    return {} if path is None else yaml.safe_load((REPO_ROOT / path).read_text()) or {}


def with_overrides(cfg: CellConfig, **kw) -> CellConfig:
    """A copy of cfg with the harness flags applied (count, speed_scale, friction, perception,
    tracker, predictor, strategy, endpoint), validated like a file. A perception or strategy
    given here brings its preset (PERCEPTION_PRESETS, STRATEGY_PRESETS) and, without a
    tracker, that perception's default tracker."""
    d = cfg.model_dump()
    if kw.get("strategy") is not None:
        d = merged(d, _preset(STRATEGY_PRESETS.get(kw["strategy"])))
    if kw.get("perception") is not None:
        d = merged(d, perception_preset(kw["perception"]))
    fish, ctrl = d["sim"]["fish"], d["controller"]
    for key in ("count", "speed_scale", "friction"):
        if kw.get(key) is not None:
            fish[key] = kw[key]
    if kw.get("perception") is not None and kw.get("tracker") is None:
        ctrl["tracker"] = None     # that perception's default tracker (ControllerConfig.tracker)
    for key in ("perception", "tracker", "predictor", "strategy"):
        if kw.get(key) is not None:
            ctrl[key] = kw[key]
    if kw.get("endpoint") is not None:
        d["service"]["endpoint"] = kw["endpoint"]
    return parse_config(d, source="command line")
