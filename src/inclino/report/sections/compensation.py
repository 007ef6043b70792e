"""The calibration-and-compensation section: the turntable calibration from both sweeps,
the largest mean error before and after, and Figs 10-12 (Figs 7-9 compensated)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...calibration import CalibrationResult
from ..compute.experiment import CompensationStudy, ExperimentStudy
from ..document import Figure, Section, Table
from ..images import figure_svg
from ..study import Study
from ._figures import PROTOCOL_FIGURES, experiment_figures_of

__all__ = ["render"]

_PARAGRAPH = (
    "The paper names error compensation as a use and does none. Here the two sweeps "
    "calibrate the sensor (turntable method: known orientations, all 12 parameters of "
    "M and b with their covariance), the recordings are compensated, and analysed again "
    "against the calibration's residual error model."
)

#: One row of the before/after table: protocol, angle, before (deg), after (deg).
Row = tuple[str, str, float, float]


def _calibration_table(cal: CalibrationResult) -> Table:
    std = cal.parameter_std
    b_sd = np.asarray(std.get("bias", np.full(3, np.nan)))
    m_sd = np.asarray(std.get("matrix", np.full((3, 3), np.nan))).reshape(3, 3)
    rows = tuple(
        (
            f"row {i + 1}",
            *map(float, cal.matrix[i]),
            *map(float, m_sd[i]),
            float(cal.bias[i]),
            float(b_sd[i]),
        )
        for i in range(3)
    )
    return Table(
        "calibration-result",
        "Turntable calibration: a_cal = M (a_raw - b)",
        (
            "",
            "M[:,1]",
            "M[:,2]",
            "M[:,3]",
            "sd M[:,1]",
            "sd M[:,2]",
            "sd M[:,3]",
            "b (g)",
            "sd b (g)",
        ),
        rows,
        f"Linear least squares of all 12 parameters over {cal.n_intervals} positions "
        f"({cal.n_samples} samples); residual RMS {cal.residual_rms:.3g} g. "
        "The calibration JSON is written beside the recordings.",
    )


def _before_after(exp: ExperimentStudy, comp: CompensationStudy) -> list[Row]:
    """The largest |mean error| per protocol and angle, raw and compensated (deg)."""
    rows: list[Row] = []
    for n, rec in exp.analyses.items():
        raw, done = rec.analysis.stats, comp.after[n].analysis.stats
        curves = (
            ("pitch", raw.pitch_error_mean_rad, done.pitch_error_mean_rad),
            ("roll", raw.roll_error_mean_rad, done.roll_error_mean_rad),
        )
        for curve, before_rad, after_rad in curves:
            b = np.nanmax(np.abs(before_rad))
            a = np.nanmax(np.abs(after_rad))
            rows.append((n, curve, math.degrees(b), math.degrees(a)))
    return rows


def _pitch_figure(exp: ExperimentStudy, comp: CompensationStudy) -> Figure:
    """The pitch sweep's mean pitch error before and after, with the models."""
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    an_b, an_a = exp.analyses["paper-pitch"].analysis, comp.after["paper-pitch"].analysis
    x = np.rad2deg(an_b.stats.ref_pitch_rad)
    for an, label, color in ((an_b, "raw", "tab:red"), (an_a, "compensated", "tab:blue")):
        y = np.rad2deg(an.stats.pitch_error_mean_rad)
        ci = np.rad2deg(an.stats.pitch_mean_ci_rad)
        ax.errorbar(
            x,
            y,
            yerr=[y - ci[:, 0], ci[:, 1] - y],
            fmt="o-",
            ms=3,
            lw=1,
            color=color,
            label=f"{label} (CI)",
        )
        if an.comparison is not None:
            ax.plot(
                x,
                np.rad2deg(an.comparison.predicted.pitch_mean),
                "--",
                color=color,
                lw=1,
                label=f"{label}: model",
            )
    ax.axhline(0.0, color="black", lw=0.6)
    ax.set_xlabel("pitch (deg)")
    ax.set_ylabel("mean pitch error (deg)")
    ax.set_title("Pitch sweep before and after compensation", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    data: dict[str, Any] = {
        "pitch_deg": x.tolist(),
        "raw_mean_deg": np.rad2deg(an_b.stats.pitch_error_mean_rad).tolist(),
        "compensated_mean_deg": np.rad2deg(an_a.stats.pitch_error_mean_rad).tolist(),
    }
    return Figure(
        "compensated-pitch",
        "Pitch sweep before and after compensation",
        svg=figure_svg(fig, name="compensated-pitch"),
        data_json=data,
        caption="Mean pitch error (measured - true) with its confidence "
        "interval; dashed: the model (raw: the sensor; compensated: "
        "the calibration's residual error model).",
    )


def render(study: Study) -> Section | None:
    """The calibration, the compensation's effect, and the compensated figures."""
    exp, comp = study.experiment, study.compensation
    if exp is None or comp is None:
        return None
    brow = _before_after(exp, comp)
    items: list[Figure | Table] = [
        _calibration_table(comp.calibration),
        Table(
            "compensation",
            "Largest mean tilt error before and after compensation",
            ("protocol", "angle", "before (deg)", "after (deg)"),
            tuple(brow),
        ),
        _pitch_figure(exp, comp),
    ]
    for n, rec in comp.after.items():
        items += experiment_figures_of(
            rec, f"{n}-compensated", PROTOCOL_FIGURES.get(n), compensated=True
        )
    worst_b = max(r[2] for r in brow)
    worst_a = max(r[3] for r in brow)
    return Section(
        "calibration-demo",
        "Calibration and compensation",
        (_PARAGRAPH,),
        tuple(items),
        (
            (
                "compensation",
                f"largest mean tilt error {worst_b:.3f} deg raw, {worst_a:.3f} deg compensated",
            ),
        ),
    )
