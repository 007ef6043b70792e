"""The characterisation figure: log-log Allan deviation with the fitted lines, and averaging.

Left: per axis, the overlapping Allan deviation (µg) with its one-sigma chi-squared bars,
the fitted model and each term's own line (white -1/2, flicker flat at 0.664 B, random
walk +1/2), the points where each term was read marked. Right: the random pitch and roll
error (deg) against averaging time at one attitude, with the optimum and the target.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..io.atomic import atomic_path
from ..units import UG_PER_G, rad_to_deg
from .characterize import AveragingCurve, AveragingTarget, Characterization

__all__ = ["adev_figure", "save_adev_figure"]

_AXIS_COLORS = {"x": "tab:blue", "y": "tab:orange", "z": "tab:green"}
_TERM_STYLE = (("white", ":"), ("bias instability", "--"), ("random walk", "-."))


def adev_figure(
    char: Characterization,
    curve: AveragingCurve | None = None,
    target: AveragingTarget | None = None,
) -> Any:
    """A matplotlib Figure (Agg, no display) of a characterisation.

    Parameters
    ----------
    char : Characterization
    curve : AveragingCurve or None
        Adds the right panel (pitch and roll error against averaging time).
    target : AveragingTarget or None
        Marks the target and the time that reaches it on the right panel.
    """
    from matplotlib.figure import Figure

    ncols = 2 if curve is not None else 1
    fig = Figure(figsize=(6.4 * ncols, 4.8), layout="constrained")
    ax = fig.add_subplot(1, ncols, 1)
    for a in char.axes:
        color = _AXIS_COLORS[a.axis]
        ad = a.adev
        yerr = np.vstack([ad.adev - ad.adev_lo, ad.adev_hi - ad.adev]) * UG_PER_G
        ax.errorbar(
            ad.tau_s,
            ad.adev * UG_PER_G,
            yerr=yerr,
            fmt="o",
            ms=3,
            color=color,
            alpha=0.7,
            elinewidth=0.8,
            label=f"{a.axis}: data (1-sigma)",
        )
        tau = np.geomspace(ad.tau_s[0], ad.tau_s[-1], 200)
        ax.plot(
            tau, a.model_adev_g(tau) * UG_PER_G, "-", color=color, lw=1.5, label=f"{a.axis}: fit"
        )
        lines = a.term_adev_g(tau) * UG_PER_G
        for k, (est, (_, style)) in enumerate(zip(a.terms, _TERM_STYLE)):
            if np.any(lines[:, k] > 0):
                ax.plot(tau, lines[:, k], style, color=color, lw=0.9)
            if est.resolved:
                ax.plot([est.tau_s], [float(a.model_adev_g(est.tau_s)) * UG_PER_G], "kx", ms=7)
    for name, style in _TERM_STYLE:
        ax.plot([], [], style, color="gray", label=name)
    ax.plot([], [], "kx", label="where a resolved term was read")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("averaging time tau (s)")
    ax.set_ylabel("Allan deviation (µg)")
    ax.set_title(f"Overlapping Allan deviation, {char.duration_s:.4g} s at {char.rate_hz:g} Hz")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    if curve is not None:
        bx = fig.add_subplot(1, 2, 2)
        bx.plot(curve.tau_s, rad_to_deg(curve.pitch_std_rad), label="pitch")
        bx.plot(curve.tau_s, rad_to_deg(curve.roll_std_rad), label="roll")
        for j in range(2):
            t_opt = curve.optimal_tau_s[j]
            if np.isfinite(t_opt) and curve.tau_s[0] <= t_opt <= curve.tau_s[-1]:
                bx.plot([t_opt], [rad_to_deg(curve.best_std_rad[j])], "kv", ms=6)
            bx.axhline(float(rad_to_deg(curve.floor_std_rad[j])), color="gray", lw=0.8, ls=":")
        bx.axvline(
            char.longest_segment_s / 2.0,
            color="gray",
            lw=0.8,
            ls="--",
            label="longest observed tau",
        )
        if target is not None:
            bx.axhline(
                float(rad_to_deg(target.target_rad / target.k_sigma)),
                color="red",
                lw=1.0,
                label=f"target / {target.k_sigma:g}",
            )
            if np.isfinite(target.both_tau_s):
                bx.axvline(target.both_tau_s, color="red", lw=0.8, ls="--")
        bx.set_xscale("log")
        bx.set_yscale("log")
        bx.set_xlabel("averaging time (s)")
        bx.set_ylabel("random tilt error, 1 sigma (deg)")
        bx.set_title(
            f"Averaging at pitch {float(rad_to_deg(curve.pitch_rad)):.1f} deg, "
            f"roll {float(rad_to_deg(curve.roll_rad)):.1f} deg"
        )
        bx.grid(True, which="both", alpha=0.3)
        bx.legend(fontsize=8)
    return fig


def save_adev_figure(
    char: Characterization,
    out_dir: str | Path,
    *,
    curve: AveragingCurve | None = None,
    target: AveragingTarget | None = None,
    stem: str = "allan",
) -> list[Path]:
    """Write ``stem.png`` and ``stem.svg`` into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig = adev_figure(char, curve, target)
    png, svg = out / f"{stem}.png", out / f"{stem}.svg"
    with atomic_path(png, force=True) as tmp:  # never half-written (inclino.io.atomic)
        fig.savefig(tmp, dpi=150, format="png")
    with atomic_path(svg, force=True) as tmp:
        fig.savefig(tmp, metadata={"Date": None}, format="svg")
    return [png, svg]
