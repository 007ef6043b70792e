"""The user's recording section: its summary, its error per position (compensated too,
with a calibration), or its noise terms when it has no reference angles."""

from __future__ import annotations

from typing import Any

from ...noise.figure import adev_figure
from ..compute.recording import RecordingScan, StaticNoise
from ..document import Figure, Section, Table
from ..images import figure_svg
from ..study import Study
from ._figures import analysis_table, experiment_figures_of

__all__ = ["render"]

_NOISE_TERMS = (
    ("noise_density", "noise density (µg/√Hz)"),
    ("bias_instability", "bias instability (µg)"),
    ("random_walk", "random walk (µg/√s)"),
)


def _summary(name: str, scan: RecordingScan) -> Table:
    rows: list[tuple[Any, ...]] = [
        ("file", scan.source or name),
        ("samples used", scan.n),
        ("unit in file", scan.unit),
        ("rows skipped", scan.skipped.total if scan.skipped is not None else 0),
    ]
    if scan.skipped:
        rows.append(("skipped, by reason", scan.skipped.describe()))
    if scan.t_first_s is not None and scan.t_last_s is not None and scan.n > 1:
        rows.append(("duration (s)", scan.t_last_s - scan.t_first_s))
    rows.append(("mean |a| (g)", scan.mean_norm_g))
    return Table("recording-summary", "The recording", ("item", "value"), tuple(rows))


def _static(static: StaticNoise) -> tuple[str, list[Figure | Table]]:
    """Noise terms of a recording without reference angles, read as one static record."""
    char = static.characterization
    if char is None or static.rate_hz is None:
        return (
            "The recording has no reference angles and no sampling rate (no t column "
            "and no sample_rate_hz metadata): give it (--rate HZ) to characterise its noise.",
            [],
        )
    rows = []
    for term, label in _NOISE_TERMS:
        for a, est in zip(char.axes, char.term(term), strict=True):
            rows.append(
                (
                    label,
                    a.axis,
                    est.value * 1e6 if est.resolved else None,
                    est.lo * 1e6,
                    est.hi * 1e6,
                    est.tau_s,
                    "resolved" if est.resolved else "cannot tell (upper bound)",
                )
            )
    fig = adev_figure(char)
    items: list[Figure | Table] = [
        Figure(
            "recording-adev",
            "Allan deviation of the recording",
            svg=figure_svg(fig, name="recording-adev"),
            data_json=char.to_dict(),
            caption="Overlapping Allan deviation of each axis with its intervals and the "
            "fitted noise terms.",
        ),
        Table(
            "recording-noise-terms",
            "Noise terms of the recording",
            ("term", "axis", "value", "low", "high", "read at tau (s)", "status"),
            tuple(rows),
            f"Intervals at {char.confidence:g} probability; 'cannot tell': the record is "
            f"too short or the term too small to resolve ({char.duration_s:.1f} s at "
            f"{static.rate_hz:g} Hz).",
        ),
    ]
    return (
        "No reference angles: the recording is read as a static record and its noise "
        "characterised (white noise, bias instability, random walk).",
        items,
    )


def render(study: Study) -> Section | None:
    """The user's recording (none without one)."""
    rec = study.recording
    if rec is None:
        return None
    items: list[Figure | Table] = [_summary(rec.name, rec.scan)]
    paragraphs = [f"Recording {rec.name}: {rec.scan.n} samples."]
    highlights: tuple[tuple[str, str], ...] = ()
    if rec.analysis is not None:
        an = rec.analysis.analysis
        items.append(
            analysis_table(
                "recording-positions",
                "Tilt error per position against the model",
                an,
                "Error = measured - reference, in the recording's formulas; model = the exact "
                "mean and standard deviation of the report's sensor at the reference attitude.",
            )
        )
        items += experiment_figures_of(rec.analysis, "recording")
        if an.comparison is not None:
            paragraphs.append(an.comparison.summary() + ".")
            highlights = (("your recording", an.comparison.summary()),)
    if rec.compensated is not None:
        comp = rec.compensated.analysis
        items.append(
            analysis_table(
                "recording-compensated",
                "After compensation: tilt error per position",
                comp,
                "The recording compensated with your calibration, against the calibration's "
                "residual error model.",
            )
        )
        items += experiment_figures_of(rec.compensated, "recording-compensated")
        if comp.comparison is not None:
            paragraphs.append(
                f"Compensated with {rec.calibration_name}: {comp.comparison.summary()}."
            )
    if rec.static is not None:
        text, static_items = _static(rec.static)
        items += static_items
        paragraphs.append(text)
    return Section("recording", "Your recording", tuple(paragraphs), tuple(items), highlights)
