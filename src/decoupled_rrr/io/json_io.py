"""The one JSON writer: numpy values and enums converted, non-finite floats written as null, and
every object written with its ``"units"`` (:func:`~.units.with_units`: the dotted path of each
numeric value -> its unit, SI with radians)."""

from __future__ import annotations

import enum
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_write_text
from .columns import Quantity
from .json_keys import JSON_KEYS
from .units import with_units

__all__ = ["json_ready", "dumps", "write_json"]


def json_ready(obj):
    """``obj`` with numpy scalars/arrays, enums and paths made JSON types; NaN and inf become None.

    Examples
    --------
    >>> json_ready({"a": np.float64(1.5), "b": [np.inf, np.int64(2)], "c": np.array([True])})
    {'a': 1.5, 'b': [None, 2], 'c': [True]}
    """
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, enum.Enum):
        return json_ready(obj.value)
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dumps(obj, **kwargs) -> str:
    """Strict JSON text of ``obj`` after :func:`json_ready` (never NaN or Infinity)."""
    return json.dumps(json_ready(obj), allow_nan=False, **kwargs)


def write_json(
    path: str | os.PathLike, obj: Any, *, units: bool = True, keys: Sequence[Quantity] = JSON_KEYS
) -> None:
    """Write ``obj`` as indented strict JSON, atomically; a dict gets its ``"units"`` object (last,
    replacing an older one; the units of the table ``keys``) unless ``units`` is False."""
    obj = json_ready(obj)
    atomic_write_text(path, dumps(with_units(obj, keys) if units else obj, indent=2) + "\n")
