"""JSON conversion shared by every output: numpy types, dataclasses, and no NaN.

JSON has no NaN or infinity; a non-finite number is written as ``null`` so that every
summary is valid JSON that any reader can parse.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np


def to_jsonable(obj):
    """``obj`` with numpy scalars and arrays, tuples and dataclasses turned into JSON types."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(dataclasses.asdict(obj))
    if isinstance(obj, Path):
        return str(obj)
    if obj is None or isinstance(obj, (str, int)):
        return obj
    return repr(obj)


def write_json(path: Path, data, indent: int = 2) -> None:
    Path(path).write_text(json.dumps(to_jsonable(data), indent=indent) + "\n")
