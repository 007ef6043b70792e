"""Rows of a recording kept or dropped, every per-row column alike.

:func:`fill_rows` finds the rows a logger wrote as a fill value (x, y and z exactly 0: never a
sensor at rest, which reads 1 g); :func:`keep_rows` keeps a subset of rows of a
:class:`~inclino.io.recording.Recording` with its time, temperature, reference and extra
columns.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .recording import Recording

__all__ = ["PER_ROW_COLUMNS", "fill_rows", "keep_rows"]

#: The optional per-row columns of a :class:`~inclino.io.recording.Recording`.
PER_ROW_COLUMNS: tuple[str, ...] = (
    "t",
    "temperature_c",
    "position",
    "ref_pitch_deg",
    "ref_roll_deg",
)


def fill_rows(accel: NDArray[Any]) -> NDArray[np.bool_]:
    """Rows of ``accel`` (n, 3), in any unit, that read exactly (0, 0, 0): a fill value."""
    zero: NDArray[np.bool_] = np.all(np.asarray(accel) == 0.0, axis=1)
    return zero


def keep_rows(rec: Recording, keep: NDArray[np.bool_]) -> Recording:
    """``rec`` without the rows where ``keep`` (n,) is False: accel, row numbers, every
    per-row column (:data:`PER_ROW_COLUMNS`) and every extra column alike."""
    per_row = {
        name: getattr(rec, name)[keep] for name in PER_ROW_COLUMNS if getattr(rec, name) is not None
    }
    extra = {k: v[keep] for k, v in rec.extra.items()}
    return replace(rec, accel=rec.accel[keep], row=rec.row[keep], extra=extra, **per_row)
