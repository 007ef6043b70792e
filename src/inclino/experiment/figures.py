"""Figs 7-9 of the paper (Section 4) from an analysed recording, with the model beside them.

Fig. 7
    Pitch error and its standard deviation against pitch, at roll 0 (the pitch sweep).
Fig. 8
    Roll error against roll, one curve per pitch (the roll sweeps).
Fig. 9
    Standard deviation of roll error against roll, one curve per pitch.

Measured values are markers with their confidence intervals as error bars; the model's
prediction (``propagate(method="exact")``), when there is one, is a line of the same colour.
Errors are measured - true (the paper's figures of the experiment do not state a sign).
Each figure is written as PNG and as the CSV of what it shows.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..io.atomic import atomic_output, atomic_path
from .analysis import ExperimentAnalysis

__all__ = [
    "ExperimentFigure",
    "experiment_figures",
    "plot_experiment_figure",
    "write_experiment_figures",
]

Array = NDArray[np.float64]
_COLORS = (
    "black",
    "tab:blue",
    "tab:green",
    "tab:orange",
    "tab:purple",
    "tab:red",
    "tab:brown",
    "tab:pink",
    "tab:olive",
    "tab:cyan",
)
#: At least this many distinct rolls at one pitch make a roll sweep.
MIN_SWEEP_POINTS: int = 3


@dataclass(frozen=True)
class _Curve:
    label: str
    x: Array
    y: Array
    ci: Array  # (m, 2)
    model: Array | None


@dataclass(frozen=True)
class ExperimentFigure:
    """One figure: name (file stem), title, axis labels, and its curves (deg)."""

    name: str
    title: str
    x_label: str
    y_label: str
    curves: tuple[_Curve, ...]

    def to_csv(self, path: Path) -> None:
        """One row per point: curve, x, measured, CI low, CI high, model (deg)."""
        with atomic_output(path, "w", force=True, newline="\n") as fh:  # never half-written
            fh.write(f"# {self.title}; measured - true, deg\n")
            fh.write("curve,x_deg,measured_deg,ci_low_deg,ci_high_deg,model_deg\n")
            for c in self.curves:
                model = c.model if c.model is not None else np.full(c.x.shape, np.nan)
                for x, y, (lo, hi), m in zip(c.x, c.y, c.ci, model, strict=True):
                    fh.write(f"{c.label},{x:.9g},{y:.9g},{lo:.9g},{hi:.9g},{m:.9g}\n")


def _is_zero_roll(roll_deg: Array) -> NDArray[np.bool_]:
    r = np.mod(roll_deg, 360.0)
    return (np.abs(r) < 1e-6) | (np.abs(r - 360.0) < 1e-6)


def experiment_figures(analysis: ExperimentAnalysis) -> list[ExperimentFigure]:
    """The figures the recording's positions support (pure; no I/O).

    Fig. 7 needs at least two pitches at roll 0; Figs 8-9 need, at some pitch, at least
    ``MIN_SWEEP_POINTS`` distinct rolls.
    """
    s = analysis.stats
    c = analysis.comparison
    d = np.rad2deg
    pitch, roll = d(s.ref_pitch_rad), d(s.ref_roll_rad)
    figs: list[ExperimentFigure] = []

    def curve(
        label: str, mask: NDArray[np.bool_], x: Array, y: Array, ci: Array, model: Array | None
    ) -> _Curve:
        order = np.argsort(x[mask], kind="stable")
        return _Curve(
            label,
            x[mask][order],
            d(y[mask])[order],
            d(ci[mask])[order],
            None if model is None else d(model[mask])[order],
        )

    sweep = _is_zero_roll(roll)
    if np.unique(pitch[sweep]).size >= 2:
        figs.append(
            ExperimentFigure(
                "fig7",
                "Fig. 7 Pitch error curve and standard deviation curve (roll 0)",
                "pitch (deg)",
                "pitch error (deg)",
                (
                    curve(
                        "mean",
                        sweep,
                        pitch,
                        s.pitch_error_mean,
                        s.pitch_mean_ci,
                        None if c is None else c.predicted.pitch_mean,
                    ),
                    curve(
                        "std",
                        sweep,
                        pitch,
                        s.pitch_error_std,
                        s.pitch_std_ci,
                        None if c is None else c.predicted.pitch_std,
                    ),
                ),
            )
        )
    groups = []
    for p in np.unique(np.round(pitch, 9)):
        m = np.abs(pitch - p) < 1e-6
        if np.unique(np.round(roll[m], 6)).size >= MIN_SWEEP_POINTS:
            groups.append((p, m))
    if groups:
        figs.append(
            ExperimentFigure(
                "fig8",
                "Fig. 8 Roll error curves",
                "roll (deg)",
                "roll error (deg), measured - true",
                tuple(
                    curve(
                        f"pitch {p:g}",
                        m,
                        roll,
                        s.roll_error_mean,
                        s.roll_mean_ci,
                        None if c is None else c.predicted.roll_mean,
                    )
                    for p, m in groups
                ),
            )
        )
        figs.append(
            ExperimentFigure(
                "fig9",
                "Fig. 9 Roll error standard deviation curves",
                "roll (deg)",
                "standard deviation of roll error (deg)",
                tuple(
                    curve(
                        f"pitch {p:g}",
                        m,
                        roll,
                        s.roll_error_std,
                        s.roll_std_ci,
                        None if c is None else c.predicted.roll_std,
                    )
                    for p, m in groups
                ),
            )
        )
    return figs


def plot_experiment_figure(fig_data: ExperimentFigure) -> Any:
    """A matplotlib Figure (no pyplot state, no display needed)."""
    from matplotlib.figure import Figure

    two_panels = fig_data.name == "fig7"
    fig = Figure(figsize=(6.4, 6.4 if two_panels else 4.8), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True) if two_panels else [fig.add_subplot()]
    for i, c in enumerate(fig_data.curves):
        ax = axes[i] if two_panels else axes[0]
        color = "black" if two_panels else _COLORS[i % len(_COLORS)]
        yerr = np.abs(np.stack([c.y - c.ci[:, 0], c.ci[:, 1] - c.y]))
        ax.errorbar(
            c.x,
            c.y,
            yerr=yerr,
            fmt="o",
            ms=3,
            color=color,
            capsize=2,
            label=f"{c.label} measured" if not two_panels else "measured (CI)",
        )
        if c.model is not None:
            ax.plot(
                c.x,
                c.model,
                "--",
                color="tab:red" if two_panels else color,
                lw=1.2,
                label=f"{c.label} model" if not two_panels else "model (exact)",
            )
    if two_panels:
        axes[0].set_ylabel("mean pitch error (deg),\nmeasured - true")
        axes[1].set_ylabel("std of pitch error (deg)")
        axes[1].set_xlabel(fig_data.x_label)
        for ax in axes:
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
    else:
        ax = axes[0]
        ax.set_xlabel(fig_data.x_label)
        ax.set_ylabel(fig_data.y_label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6, ncols=2)
    fig.suptitle(fig_data.title, fontsize=10)
    return fig


def write_experiment_figures(analysis: ExperimentAnalysis, out_dir: str | Path) -> list[Path]:
    """Write each figure as PNG and CSV into ``out_dir``; returns the paths written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for fd in experiment_figures(analysis):
        csv, png = out / f"{fd.name}.csv", out / f"{fd.name}.png"
        fd.to_csv(csv)
        with atomic_path(png, force=True) as tmp:
            plot_experiment_figure(fd).savefig(tmp, dpi=150, format="png")
        written += [png, csv]
    return written
