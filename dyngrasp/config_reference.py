"""The config reference (docs/config-reference.md), generated from the typed configs so that
it never drifts from them: `dyngrasp docs config > docs/config-reference.md`."""

from __future__ import annotations

import json
import typing

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from dyngrasp.config import CellConfig

_BOUNDS = {"gt": ">", "ge": ">=", "lt": "<", "le": "<="}


def _type_name(annotation) -> str:
    text = getattr(annotation, "__name__", None) if typing.get_origin(annotation) is None else None
    return (text or str(annotation).replace("typing.", "")).replace(" | ", " or ")


def _constraints(field) -> str:
    parts = []
    for m in field.metadata:
        for attr, sym in _BOUNDS.items():
            value = getattr(m, attr, None)
            if value is not None:
                parts.append(f"{sym} {value}")
        pattern = getattr(m, "pattern", None)
        if pattern:
            parts.append(f"matches `{pattern}`")
    args = typing.get_args(field.annotation)
    if typing.get_origin(field.annotation) is typing.Literal:
        parts.append("one of " + ", ".join(f"`{a}`" for a in args))
    return ", ".join(parts)


def _default(value) -> str:
    if value is PydanticUndefined:
        return "(required)"
    if isinstance(value, BaseModel):
        value = value.model_dump(mode="json")
    elif isinstance(value, tuple) and value and isinstance(value[0], BaseModel):
        value = [v.model_dump(mode="json") for v in value]
    text = json.dumps(value, default=str)
    return f"`{text}`" if len(text) <= 80 else f"`{text[:77]}...`"


def _section(model: type[BaseModel], path: str, out: list[str]) -> None:
    rows, nested = [], []
    for name, field in model.model_fields.items():
        ann = field.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            nested.append((name, ann))
            continue
        # An optional section (`X | None`): its row says so, its fields follow as a section.
        models = [a for a in typing.get_args(ann) if isinstance(a, type) and issubclass(a, BaseModel)]
        if len(models) == 1 and type(None) in typing.get_args(ann):
            nested.append((name, models[0]))
        cells = [f"`{name}`", _type_name(ann), _default(field.default), _constraints(field),
                 field.description or ""]
        # A "|" in a cell (a union type, a pattern's alternatives) would split it: escaped.
        rows.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    title = path or "(top level)"
    out += [f"## `{title}`", "", (model.__doc__ or "").strip().splitlines()[0], ""]
    if rows:
        out += ["| field | type | default | allowed | meaning |", "|---|---|---|---|---|", *rows, ""]
    for name, sub in nested:
        _section(sub, f"{path}.{name}" if path else name, out)


def render() -> str:
    out = ["# Config reference", "",
           "Generated from `dyngrasp/config.py` by `dyngrasp docs config`; a test fails when it is "
           "stale. Every field is optional in a YAML cell file (`configs/cell.yaml`); an unknown "
           "field or a value outside its range is an error naming the file and the field. A "
           "section given in part keeps the defaults listed here for the fields it leaves out "
           "(`controller.kalman` included: its defaults are the camera filter's, not the "
           "`KalmanConfig` class's).", ""]
    _section(CellConfig, "", out)
    return "\n".join(out).rstrip() + "\n"
