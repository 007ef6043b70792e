"""The noise section: the Allan deviation of a simulated static record, drawn."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..compute.noise import NoiseStudy
from ..document import Figure, Section, Table
from ..images import figure_svg
from ..study import Study

__all__ = ["render"]

_TITLE = "Noise and averaging"

_NOISELESS = (
    "The sensor model has no noise (its datasheet gives no noise figure, and an "
    "absent figure is a term of 0): there is no Allan deviation to show. Give the "
    "noise (--noise) or characterise a static recording (inclino characterize).",
)


def _allan_figure(noise: NoiseStudy) -> Figure:
    """Each axis's deviation with its intervals (mg), and the white-noise line."""
    from matplotlib.figure import Figure as MplFigure

    rate_hz = noise.rate_hz
    fig = MplFigure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.add_subplot()
    axes: dict[str, Any] = {}
    data: dict[str, Any] = {"rate_hz": rate_hz, "samples": noise.samples, "axes": axes}
    colors = ("tab:blue", "tab:orange", "tab:green")
    for name, ad, color in zip("xyz", noise.adev, colors, strict=True):
        y = ad.adev * 1e3
        ax.errorbar(
            ad.tau_s,
            y,
            yerr=[y - ad.adev_lo * 1e3, ad.adev_hi * 1e3 - y],
            fmt="o-",
            ms=3,
            lw=1,
            color=color,
            label=f"{name} axis",
        )
        axes[name] = ad.to_dict()
    tau = noise.adev[0].tau_s
    ax.plot(
        tau,
        noise.noise_std_g * 1e3 / np.sqrt(tau * rate_hz),
        "k:",
        lw=1,
        label="white noise: sigma / sqrt(tau f_s)",
    )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("averaging time tau (s)")
    ax.set_ylabel("Allan deviation (mg)")
    ax.set_title("Allan deviation of the accelerometer at rest (simulated)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return Figure(
        "allan",
        "Allan deviation at rest",
        svg=figure_svg(fig, name="allan"),
        data_json=data,
        caption="Overlapping Allan deviation of each axis, with the white-noise line.",
    )


def render(study: Study) -> Section | None:
    """The Allan deviation of the model at rest (none with a recording: its own section
    characterises the user's data)."""
    if study.inputs.recording is not None:
        return None
    if study.noiseless:
        return Section("noise", _TITLE, _NOISELESS)
    noise = study.noise
    if noise is None:
        return None
    rows = tuple(
        (name, float(ad.adev[0]) * 1e3, float(ad.tau_s[-1]), float(ad.adev[-1]) * 1e3)
        for name, ad in zip("xyz", noise.adev, strict=True)
    )
    return Section(
        "noise",
        _TITLE,
        (
            f"A static record of {noise.samples} samples at an assumed {noise.rate_hz:g} Hz "
            "drawn from the error model, characterised by the overlapping Allan deviation "
            "with chi-squared intervals (one sigma). The paper's model has white noise only, "
            "so the deviation falls as 1/sqrt(tau) for ever; a real part levels off at its "
            "bias instability.",
        ),
        (
            _allan_figure(noise),
            Table(
                "allan-summary",
                "Allan deviation: shortest and longest averaging time",
                ("axis", "ADEV at tau0 (mg)", "longest tau (s)", "ADEV at longest tau (mg)"),
                rows,
            ),
        ),
    )
