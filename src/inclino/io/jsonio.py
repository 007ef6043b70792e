"""JSON written by inclino: always valid JSON (NaN and infinities become null).

One place for the conversion that every ``--json`` output and every JSON file uses: numpy
scalars and arrays become Python numbers and lists, mappings and sequences are walked
recursively, and a non-finite float becomes ``null`` (``json.dumps`` would otherwise write
``NaN``, which is not JSON).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from inclino.errors import InputError

__all__ = ["json_safe", "dumps", "whole_count"]


def json_safe(x: Any) -> Any:
    """``x`` with numpy values converted and NaN/inf replaced by None, recursively."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, Mapping):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if hasattr(x, "tolist"):  # numpy scalars and arrays
        return json_safe(x.tolist())
    return x


def dumps(x: Any, *, indent: int | None = 2) -> str:
    """``json.dumps`` of :func:`json_safe` (never writes NaN)."""
    return json.dumps(json_safe(x), indent=indent, allow_nan=False)


def whole_count(value: Any, what: str) -> int:
    """A count read from JSON or TOML: a non-negative whole number, else InputError.

    An int, or a float with an integral, finite value (``6.0``); booleans, text, NaN,
    infinities (``Infinity`` is accepted by Python's JSON reader), fractions and negative
    values are refused with a one-line message naming ``what``.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{what} must be a whole number, got {value!r}")
    if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
        raise InputError(f"{what} must be a whole number, got {value!r}")
    n = int(value)
    if n < 0:
        raise InputError(f"{what} must not be negative, got {n}")
    return n
