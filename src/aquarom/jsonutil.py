"""JSON helpers: numpy- and dataclass-aware conversion, stable output."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .dataio import atomic_path

__all__ = ["to_jsonable", "dumps", "write_json_atomic"]


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples, dataclasses and Params to JSON types.

    Non-finite floats become ``None`` (JSON has no NaN) unless they are infinite,
    which become the strings ``"inf"`` / ``"-inf"``.
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        if math.isnan(f):
            return None
        if math.isinf(f):
            return "inf" if f > 0 else "-inf"
        return f
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()] if obj.ndim else to_jsonable(obj.item())
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set)):
        return [to_jsonable(v) for v in obj]
    if hasattr(obj, "to_dict") and callable(obj.to_dict):
        return to_jsonable(obj.to_dict())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(dataclasses.asdict(obj))
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def dumps(obj: Any, indent: int | None = 2) -> str:
    """Stable JSON text of ``obj`` (after :func:`to_jsonable`)."""
    return json.dumps(to_jsonable(obj), indent=indent, sort_keys=False, allow_nan=False)


def write_json_atomic(path: str | Path, obj: Any) -> Path:
    """Write JSON to ``path`` atomically (temp file, fsync, rename): never half-written."""

    text = dumps(obj) + "\n"  # serialise first: a failure leaves nothing behind
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)
