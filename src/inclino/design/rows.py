"""Tilt error statistics as rows: one dict per attitude, in degrees, each naming its sign.

:func:`stats_rows` is what ``inclino model`` prints and its ``--json`` holds.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..assumptions import MEASURED_MINUS_TRUE, PAPER_SIGN
from .propagation import TiltErrorStats

__all__ = ["stats_rows"]


def stats_rows(
    pitch_deg: np.ndarray,
    roll_deg: np.ndarray,
    stats: TiltErrorStats,
    *,
    paper_sign: bool | None = None,
) -> list[dict[str, Any]]:
    """One dict per attitude, angles and errors in degrees (the rows of ``inclino model``).

    The means are measured - true unless ``paper_sign`` (default: the sign ``stats`` is
    in): the paper's method's means are negated into measured - true, and back. Each row
    names its sign in ``error_sign``.
    """
    want_paper = stats.paper_sign if paper_sign is None else paper_sign
    flip = -1.0 if want_paper != stats.paper_sign else 1.0
    sign = PAPER_SIGN if want_paper else MEASURED_MINUS_TRUE
    rows = []
    flat = {
        "pitch_error_mean_deg": flip * np.rad2deg(stats.pitch_mean_rad).ravel(),
        "pitch_error_std_deg": np.rad2deg(stats.pitch_std_rad).ravel(),
        "roll_error_mean_deg": flip * np.rad2deg(stats.roll_mean_rad).ravel(),
        "roll_error_std_deg": np.rad2deg(stats.roll_std_rad).ravel(),
    }
    extra = {}
    if (
        stats.pitch_mean_se_rad is not None
        and stats.pitch_std_se_rad is not None
        and stats.roll_mean_se_rad is not None
        and stats.roll_std_se_rad is not None
    ):
        extra = {
            "pitch_error_mean_se_deg": np.rad2deg(stats.pitch_mean_se_rad).ravel(),
            "pitch_error_std_se_deg": np.rad2deg(stats.pitch_std_se_rad).ravel(),
            "roll_error_mean_se_deg": np.rad2deg(stats.roll_mean_se_rad).ravel(),
            "roll_error_std_se_deg": np.rad2deg(stats.roll_std_se_rad).ravel(),
        }
    for i, (p, r) in enumerate(zip(pitch_deg.ravel(), roll_deg.ravel())):
        row: dict[str, Any] = {"pitch_deg": float(p), "roll_deg": float(r)}
        row.update({k: float(v[i]) for k, v in flat.items()})
        row.update({k: float(v[i]) for k, v in extra.items()})
        if stats.n_samples is not None:
            row["n"] = int(stats.n_samples.ravel()[i])
        row["error_sign"] = sign
        rows.append(row)
    return rows
