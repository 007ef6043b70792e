"""The paper's simulation (Section 3, Figs 3-6) reproduced, with ``exact`` and Monte Carlo beside it.

Settings: accelerometer error N(0.012 g_n, (0.001 g_n)^2) on each axis, independent; pitch by
asin (Eq. 3), roll by atan2. The paper's Figs 3 and 5 plot E(d theta) and E(d gamma) in its own
sign (true - measured); here every curve of those figures is drawn in that sign so that they
can be compared, and the CSV files say so. One more figure compares sigma of pitch error for
the asin and atan2 pitch formulas from 0 to 89 deg.

:func:`paper_study` computes the data (pure, no I/O); :func:`write_paper_figures` writes
PNG, SVG and CSV files.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .design.propagation import TiltErrorStats, propagate
from .io.atomic import atomic_output, atomic_path, check_output
from .protocol import PAPER_ROLL_SWEEP_PITCHES_DEG
from .random import RngLike, spawn
from .sensor.error_source import AccelErrorSource, GaussianAccelError

__all__ = [
    "PAPER_FIGURE_NAMES",
    "PAPER_SIGN_LABEL",
    "FigureData",
    "paper_study",
    "write_paper_figures",
]

#: The y label's sign of the figures drawn in the paper's sign (Figs 3 and 5).
PAPER_SIGN_LABEL = "true - measured (paper's sign)"
#: The figures :func:`paper_study` makes, in order (their file names).
PAPER_FIGURE_NAMES: tuple[str, ...] = ("fig3", "fig4", "fig5", "fig6", "pitch-formulas")

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FigureData:
    """The curves of one figure: ``x`` and named ``series`` (all in degrees)."""

    name: str
    title: str
    x_label: str
    y_label: str
    x: Array
    series: dict[str, Array] = field(default_factory=dict)
    note: str = ""
    log_y: bool = False

    def to_csv(self, path: Path, *, force: bool = True) -> None:
        """Write ``x`` and every series as columns, with a commented header line (atomic:
        :func:`inclino.io.atomic.atomic_output`; an existing file is replaced only with force)."""
        names = ["x_deg", *self.series]
        data = np.column_stack([self.x, *self.series.values()])
        header = f"{self.title}. {self.note}".strip()
        with atomic_output(path, "w", force=force, newline="\n") as fh:
            fh.write(f"# {header}\n")
            fh.write(",".join(names) + "\n")
            np.savetxt(fh, data, delimiter=",", fmt="%.9g")


def _deg(x: Array) -> Array:
    return np.rad2deg(x)


def paper_study(
    *,
    error: AccelErrorSource | None = None,
    samples: int = 20_000,
    rng: RngLike = 0,
    pitch_step_deg: float = 1.0,
    roll_step_deg: float = 5.0,
    progress: Callable[[str], None] | None = None,
) -> list[FigureData]:
    """The data of Figs 3-6 and of the asin/atan2 comparison.

    Parameters
    ----------
    error : AccelErrorSource, optional
        Default: the paper's N(0.012 g, 0.001 g) per axis.
    samples : int
        Monte Carlo draws per attitude.
    rng : seed or Generator
    pitch_step_deg, roll_step_deg : float
        Grid spacing of the pitch (Figs 3-4) and roll (Figs 5-6) axes.
    progress : callable, optional
        Called with a short message before each step.

    Returns
    -------
    list of FigureData
        fig3 .. fig6 in the paper's sign for the means, and ``pitch-formulas``.
    """
    err = error if error is not None else GaussianAccelError.paper()
    say = progress or (lambda _msg: None)
    gens = spawn(rng, 3)  # one stream per sweep: each figure's numbers stand alone
    say("pitch sweep (Figs 3-4)")
    figures = _pitch_figures(err, samples, gens[0], pitch_step_deg)
    say("roll sweeps (Figs 5-6)")
    figures += _roll_figures(err, samples, gens[1], roll_step_deg)
    say("pitch formulas: asin against atan2")
    figures.append(_formula_figure(err, samples, gens[2], pitch_step_deg))
    return figures


#: The note of the figures whose means are in the paper's sign (Figs 3 and 5).
_SIGN_NOTE = "Means in the paper's sign (true - measured), deg."


def _four_methods(
    pitch_deg: Array,
    roll_deg: Array,
    err: AccelErrorSource,
    samples: int,
    gen: np.random.Generator,
) -> dict[str, TiltErrorStats]:
    """paper, linear, exact and Monte Carlo (asin pitch) on one grid of attitudes."""
    p, r = np.deg2rad(pitch_deg), np.deg2rad(roll_deg)
    out = {
        m: propagate(p, r, err, method=m, pitch_formula="asin")
        for m in ("paper", "linear", "exact")
    }
    out["monte-carlo"] = propagate(
        p, r, err, method="monte-carlo", pitch_formula="asin", samples=samples, rng=gen
    )
    return out


def _pitch_figures(
    err: AccelErrorSource, samples: int, gen: np.random.Generator, step_deg: float
) -> list[FigureData]:
    """Figs 3 and 4: mean (paper's sign) and sigma of pitch error, pitch -60..60 deg, roll 0."""
    pitch = np.arange(-60.0, 60.0 + 1e-9, step_deg)
    s = _four_methods(pitch, np.zeros_like(pitch), err, samples, gen)
    mc = s["monte-carlo"]
    assert mc.pitch_mean_se_rad is not None and mc.pitch_std_se_rad is not None
    fig3 = FigureData(
        "fig3",
        "Fig. 3 Pitch error curve",
        "pitch (deg)",
        f"E(d pitch) (deg), {PAPER_SIGN_LABEL}",
        pitch,
        {
            "paper_eq7": _deg(s["paper"].pitch_mean_rad),
            "exact": -_deg(s["exact"].pitch_mean_rad),
            "monte_carlo": -_deg(mc.pitch_mean_rad),
            "monte_carlo_se": _deg(mc.pitch_mean_se_rad),
        },
        _SIGN_NOTE,
    )
    fig4 = FigureData(
        "fig4",
        "Fig. 4 Pitch standard deviation curve",
        "pitch (deg)",
        "sigma(d pitch) (deg)",
        pitch,
        {
            "paper_eq9": _deg(s["paper"].pitch_std_rad),
            "exact": _deg(s["exact"].pitch_std_rad),
            "monte_carlo": _deg(mc.pitch_std_rad),
            "monte_carlo_se": _deg(mc.pitch_std_se_rad),
        },
        "Standard deviations, deg.",
    )
    return [fig3, fig4]


def _roll_figures(
    err: AccelErrorSource, samples: int, gen: np.random.Generator, step_deg: float
) -> list[FigureData]:
    """Figs 5 and 6: mean (paper's sign) and sigma of roll error, roll 0..360 deg, at each
    of ``PAPER_ROLL_SWEEP_PITCHES_DEG`` (the paper's roll experiment, Section 4.2)."""
    roll = np.arange(0.0, 360.0 + 1e-9, step_deg)
    pitches = np.array(PAPER_ROLL_SWEEP_PITCHES_DEG)
    gp, gr = np.meshgrid(pitches, roll, indexing="ij")
    s = _four_methods(gp, gr, err, samples, gen)
    mc = s["monte-carlo"]
    assert mc.roll_mean_se_rad is not None and mc.roll_std_se_rad is not None
    mean_series: dict[str, Array] = {}
    std_series: dict[str, Array] = {}
    for i, p in enumerate(pitches):
        tag = f"pitch{p:g}"
        mean_series[f"{tag}_paper_eq8"] = _deg(s["paper"].roll_mean_rad[i])
        mean_series[f"{tag}_exact"] = -_deg(s["exact"].roll_mean_rad[i])
        mean_series[f"{tag}_monte_carlo"] = -_deg(mc.roll_mean_rad[i])
        mean_series[f"{tag}_monte_carlo_se"] = _deg(mc.roll_mean_se_rad[i])
        std_series[f"{tag}_paper_eq10"] = _deg(s["paper"].roll_std_rad[i])
        std_series[f"{tag}_exact"] = _deg(s["exact"].roll_std_rad[i])
        std_series[f"{tag}_monte_carlo"] = _deg(mc.roll_std_rad[i])
        std_series[f"{tag}_monte_carlo_se"] = _deg(mc.roll_std_se_rad[i])
    fig5 = FigureData(
        "fig5",
        "Fig. 5 Mathematical expectation of roll error under different pitches",
        "roll (deg)",
        f"E(d roll) (deg), {PAPER_SIGN_LABEL}",
        roll,
        mean_series,
        _SIGN_NOTE,
    )
    fig6 = FigureData(
        "fig6",
        "Fig. 6 Standard deviation of roll error under different pitches",
        "roll (deg)",
        "sigma(d roll) (deg)",
        roll,
        std_series,
        "Standard deviations, deg.",
    )
    return [fig5, fig6]


def _formula_figure(
    err: AccelErrorSource, samples: int, gen: np.random.Generator, step_deg: float
) -> FigureData:
    """sigma of pitch error for the asin and atan2 formulas, pitch 0..89 deg, roll 0."""
    pitch = np.arange(0.0, 89.0 + 1e-9, step_deg)
    zero = np.zeros_like(pitch)
    series: dict[str, Array] = {}
    for formula, g in (("asin", gen), ("atan2", gen.spawn(1)[0])):
        ex = propagate(np.deg2rad(pitch), zero, err, method="exact", pitch_formula=formula)  # type: ignore[arg-type]
        m = propagate(
            np.deg2rad(pitch),
            zero,
            err,
            method="monte-carlo",
            pitch_formula=formula,  # type: ignore[arg-type]
            samples=samples,
            rng=g,
        )
        lin = propagate(np.deg2rad(pitch), zero, err, method="linear", pitch_formula=formula)  # type: ignore[arg-type]
        series[f"{formula}_linear"] = _deg(lin.pitch_std_rad)
        series[f"{formula}_exact"] = _deg(ex.pitch_std_rad)
        series[f"{formula}_monte_carlo"] = _deg(m.pitch_std_rad)
    return FigureData(
        "pitch-formulas",
        "Standard deviation of pitch error: asin (Eq. 3) against atan2",
        "pitch (deg)",
        "sigma(d pitch) (deg)",
        pitch,
        series,
        "Roll 0; asin loses its domain where |a_x| + bias > 1 g (NaN). Log axis: "
        "atan2 stays near 0.058 deg where asin grows as 1/cos(pitch).",
        log_y=True,
    )


_STYLE: dict[str, dict[str, Any]] = {
    "paper": dict(color="black", lw=1.6, label="paper (Eqs 7-10)"),
    "linear": dict(color="tab:gray", lw=1.0, ls=":", label="first order"),
    "exact": dict(color="tab:blue", lw=1.2, ls="--", label="exact"),
    "monte_carlo": dict(color="tab:red", lw=0, marker="o", ms=2.5, label="Monte Carlo"),
}


def _kind(name: str) -> str:
    for k in ("monte_carlo", "exact", "linear"):
        if name.endswith(k):
            return k
    return "paper"


def plot_figure(fig_data: FigureData):  # type: ignore[no-untyped-def]
    """A matplotlib Figure of one FigureData (Agg backend, no display needed)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.8), layout="constrained")
    ax = fig.add_subplot()
    groups: dict[str, list[str]] = {}
    for name in fig_data.series:
        if name.endswith("_se"):
            continue
        prefix = name.split("_")[0] if name.startswith(("pitch", "asin", "atan2")) else ""
        groups.setdefault(prefix, []).append(name)
    colors = ["black", "tab:blue", "tab:green", "tab:orange", "tab:purple"]
    multi = len(groups) > 1
    for gi, (prefix, names) in enumerate(groups.items()):
        for name in names:
            kind = _kind(name)
            style = dict(_STYLE[kind])
            if multi:
                style["color"] = colors[gi % len(colors)]
                style["label"] = f"{prefix.replace('pitch', 'pitch ')} {style['label']}"
            y = fig_data.series[name]
            se = fig_data.series.get(f"{name}_se")
            if kind == "monte_carlo" and se is not None:
                ax.errorbar(
                    fig_data.x,
                    y,
                    yerr=2 * se,
                    fmt="o",
                    ms=2.5,
                    color=style["color"],
                    label=f"{style['label']} (±2 SE)",
                )
            else:
                ax.plot(fig_data.x, y, **style)
    ax.set_xlabel(fig_data.x_label)
    ax.set_ylabel(fig_data.y_label)
    ax.set_title(fig_data.title, fontsize=10)
    # A log axis needs a positive value (a noiseless sensor has sigma 0 everywhere).
    log_y = fig_data.log_y and any(
        bool(np.any(np.asarray(v)[np.isfinite(v)] > 0)) for v in fig_data.series.values()
    )
    if log_y:
        ax.set_yscale("log")
    ax.grid(True, alpha=0.3, which="both" if log_y else "major")
    if multi:
        fig.legend(fontsize=6, ncols=3, loc="outside lower center")
    else:
        ax.legend(fontsize=7)
    return fig


def write_paper_figures(
    out_dir: Path,
    *,
    samples: int = 20_000,
    rng: RngLike = 0,
    progress: Callable[[str], None] | None = None,
    force: bool = True,
) -> list[Path]:
    """Write every figure of :func:`paper_study` as PNG, SVG and CSV into ``out_dir``.

    Every file is written atomically (:mod:`inclino.io.atomic`). With ``force=False`` nothing
    is written if any of the files already exists (InputError naming it).

    Returns the paths written.
    """
    planned = [
        out_dir / f"{name}{ext}" for name in PAPER_FIGURE_NAMES for ext in (".csv", ".png", ".svg")
    ]
    for path in planned:  # all checked before anything is computed or written
        check_output(path, force=force)
    studies = list(paper_study(samples=samples, rng=rng, progress=progress))
    out_dir.mkdir(parents=True, exist_ok=True)
    assert tuple(fd.name for fd in studies) == PAPER_FIGURE_NAMES
    written: list[Path] = []
    for fd in studies:
        csv = out_dir / f"{fd.name}.csv"
        fd.to_csv(csv, force=force)
        fig = plot_figure(fd)
        png, svg = out_dir / f"{fd.name}.png", out_dir / f"{fd.name}.svg"
        with atomic_path(png, force=force) as tmp:
            fig.savefig(tmp, dpi=150, format="png")
        with atomic_path(svg, force=force) as tmp:
            fig.savefig(tmp, metadata={"Date": None}, format="svg")
        written += [csv, png, svg]
    return written
