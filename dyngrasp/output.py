"""Printing of benchmark/evaluation results: a text table, or exactly one JSON object last."""

from __future__ import annotations

import json
import sys
from typing import Any


def emit(result: dict[str, Any], as_json: bool, title: str) -> None:
    """Print result; with as_json the last stdout line is one JSON object."""
    if as_json:
        sys.stdout.write(json.dumps(result, default=jsonable) + "\n")
        return
    print(title)
    width = max(len(k) for k in result) if result else 0
    for key, value in result.items():
        if isinstance(value, float):
            value = f"{value:.4g}"
        elif isinstance(value, (dict, list)):
            value = json.dumps(value, default=jsonable)
        print(f"  {key:<{width}}  {value}")


def progress(msg: str) -> None:
    """Progress goes to stderr so that stdout stays machine-readable."""
    print(msg, file=sys.stderr, flush=True)


def jsonable(obj: Any) -> Any:
    try:
        import numpy as np

        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, np.ndarray):
            return obj.tolist()
    except ImportError:  # pragma: no cover
        pass
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
