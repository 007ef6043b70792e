"""Drawing helpers the sections share: a paper figure, an analysis table, Figs 7-9 of an
analysis, an error budget. Each draws data it is given; none computes a result."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from ...design.budget import ErrorBudget, plot_budget
from ...experiment import ExperimentAnalysis
from ...experiment.figures import plot_experiment_figure
from ...paper import FigureData, plot_figure
from ..compute.experiment import AnalysedRecording
from ..document import Figure, Table
from ..images import figure_svg

__all__ = [
    "PROTOCOL_FIGURES",
    "analysis_table",
    "budget_svg",
    "experiment_figures_of",
    "paper_figure",
]

#: The experiment figures shown for each paper protocol (the roll sweep's positions at
#: roll 0 would make a Fig. 7 too; the pitch sweep's is the paper's).
PROTOCOL_FIGURES = {"paper-pitch": ("fig7",), "paper-roll": ("fig8", "fig9")}

#: The compensated experiment's figures: numbered after the paper's (Figs 10-12), each
#: naming the paper's figure it repeats, so that no number is shown twice.
_COMPENSATED_NUMBERS = {
    "fig7": ("Fig. 10", "Fig. 7"),
    "fig8": ("Fig. 11", "Fig. 8"),
    "fig9": ("Fig. 12", "Fig. 9"),
}

#: Per-position columns of an analysis: its row key and the table's header.
_ANALYSIS_COLUMNS = (
    ("position", "position"),
    ("ref_pitch_deg", "ref pitch (deg)"),
    ("ref_roll_deg", "ref roll (deg)"),
    ("n", "samples"),
    ("pitch_error_mean_deg", "mean pitch err (deg)"),
    ("model_pitch_error_mean_deg", "model pitch err (deg)"),
    ("pitch_error_std_deg", "std pitch err (deg)"),
    ("model_pitch_error_std_deg", "model pitch std (deg)"),
    ("roll_error_mean_deg", "mean roll err (deg)"),
    ("model_roll_error_mean_deg", "model roll err (deg)"),
    ("roll_error_std_deg", "std roll err (deg)"),
    ("model_roll_error_std_deg", "model roll std (deg)"),
    ("consistent", "consistent"),
)


def paper_figure(fig_data: FigureData, *, caption: str = "", name: str | None = None) -> Figure:
    """A report Figure of a :class:`inclino.paper.FigureData` drawn by ``plot_figure``."""
    nm = name or fig_data.name
    fig = plot_figure(fig_data)
    return Figure(
        name=nm,
        title=fig_data.title,
        svg=figure_svg(fig, name=nm),
        data=fig_data,
        caption=caption or fig_data.note,
    )


def analysis_table(name: str, title: str, analysis: ExperimentAnalysis, caption: str) -> Table:
    """Per-position rows of an :class:`inclino.experiment.ExperimentAnalysis` (deg)."""
    rows = analysis.rows()
    present = [(k, h) for k, h in _ANALYSIS_COLUMNS if rows and k in rows[0]]
    return Table(
        name,
        title,
        tuple(h for _, h in present),
        tuple(tuple(r[k] for k, _ in present) for r in rows),
        caption,
    )


def experiment_figures_of(
    rec: AnalysedRecording,
    prefix: str,
    only: Sequence[str] | None = None,
    *,
    compensated: bool = False,
) -> list[Figure]:
    """Figs 7-9 of an analysis (those named in ``only``, default all); ``compensated``:
    renumbered Figs 10-12, titled as the compensated repeat of the paper's figure."""
    analysis = rec.analysis
    out = []
    for fd in rec.figures:
        if only is not None and fd.name not in only:
            continue
        name = f"{prefix}-{fd.name}"
        caption = (
            "Measured mean or standard deviation of the error at each position with its "
            f"confidence interval, and the model's prediction (measured - true; pitch "
            f"{analysis.pitch_formula}, roll {analysis.roll_formula})."
        )
        if compensated:
            new, old = _COMPENSATED_NUMBERS.get(fd.name, ("", ""))
            title = fd.title.replace(old, new, 1) + " after compensation"
            fd = replace(fd, title=title)
            caption = (
                f"{old} repeated on the compensated recording: "
                + caption[0].lower()
                + caption[1:]
                + " Model: the calibration's residual error."
            )
        fig = plot_experiment_figure(fd)
        out.append(Figure(name, fd.title, svg=figure_svg(fig, name=name), data=fd, caption=caption))
    return out


def budget_svg(budget: ErrorBudget, name: str) -> str:
    """An error budget drawn stacked (``plot_budget``), as inline SVG."""
    import matplotlib.pyplot as plt

    fig = plot_budget(budget, stacked=True)
    try:
        return figure_svg(fig, name=name)
    finally:
        plt.close(fig)
