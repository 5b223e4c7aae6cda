"""JSON conversion shared by every record the package writes.

`json_ready` turns dataclasses, numpy scalars and arrays, tuples and
non-finite floats into plain JSON values (NaN and infinities become null), so
that every output is strict JSON.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, is_dataclass

import numpy as np

from .atomic import write_text_atomically


def json_ready(value):
    """Recursively convert to JSON types: dataclasses to dicts, numpy to Python, tuples to lists, non-finite to None.

    Raises
    ------
    TypeError
        For a value with no JSON form.
    """
    if is_dataclass(value) and not isinstance(value, type):
        return json_ready(asdict(value))
    if isinstance(value, dict):
        return {str(key): json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [json_ready(item) for item in value]
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    raise TypeError(f"cannot convert {type(value).__name__} to JSON")


def json_text(data) -> str:
    """Strict JSON of ``data`` (NaN written as null), ending in a newline."""
    return json.dumps(json_ready(data), indent=2, allow_nan=False) + "\n"


def write_json(path, data) -> None:
    """Write `json_text(data)` to ``path`` atomically."""
    write_text_atomically(path, json_text(data))
