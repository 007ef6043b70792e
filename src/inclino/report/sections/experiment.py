"""The turntable experiment section: Figs 7-9 of both simulated sweeps against the model."""

from __future__ import annotations

from ..compute.experiment import ExperimentStudy
from ..document import Figure, Section, Table
from ..study import Study
from ._figures import PROTOCOL_FIGURES, analysis_table, experiment_figures_of

__all__ = ["render"]

_TITLE = "The turntable experiment (Figs 7-9), simulated"

_NOISELESS = (
    "The sensor model has no noise (its datasheet gives no noise figure, and an "
    "absent figure is a term of 0), so a simulated turntable experiment would be "
    "deterministic and its statistics degenerate: give the noise (--noise) to "
    "simulate it."
)


def _paragraphs(study: Study, exp: ExperimentStudy) -> list[str]:
    inp = study.inputs
    paragraphs = [
        "The paper's turntable experiment (Section 4) on a virtual turntable: the pitch "
        "sweep from -80 to 80 deg in 10 deg steps at roll 0, and the roll sweeps from 0 to "
        "360 deg in 10 deg steps at pitch 0, 10, 20, 40 and 60 deg, each position held for "
        f"{inp.experiment_samples} samples of the sensor "
        f"({inp.sensor_label or inp.error_label}). Each recording is "
        "analysed as a real one would be: the error at each position with its confidence "
        "interval, beside the model's prediction, with tests of consistency.",
    ]
    an0 = next(iter(exp.analyses.values())).analysis
    paragraphs.append(
        f"Angles from the recordings: pitch by {an0.pitch_formula}"
        + (
            " (atan2(-a_x, sqrt(a_y^2 + a_z^2)), not the paper's asin)"
            if an0.pitch_formula == "atan2"
            else ""
        )
        + f", roll by {an0.roll_formula} (atan2(a_y, a_z): the 0-360 deg sweep needs it); "
        "every error measured - true, the model the exact one for the same formulas."
    )
    return paragraphs


def render(study: Study) -> Section | None:
    """Both sweeps against the model: a summary, the pitch sweep's positions, Figs 7-9."""
    if study.noiseless:
        return Section("experiment", _TITLE, (_NOISELESS,))
    exp = study.experiment
    if exp is None:
        return None
    paragraphs = _paragraphs(study, exp)
    summary_rows = []
    for name, rec in exp.analyses.items():
        an, c = rec.analysis, rec.analysis.comparison
        summary_rows.append(
            (
                name,
                len(an.stats),
                int(exp.runs[name].rows),
                c.n_consistent if c is not None else None,
                c.chi2_pitch_p if c is not None else None,
                c.chi2_roll_p if c is not None else None,
            )
        )
        if c is not None:
            paragraphs.append(f"{name}: {c.summary()}.")
    items: list[Figure | Table] = [
        Table(
            "experiment-summary",
            "Experiment against the model",
            (
                "protocol",
                "positions",
                "samples",
                "positions consistent",
                "p (pitch means)",
                "p (roll means)",
            ),
            tuple(summary_rows),
            "A position is consistent when its mean and standard deviation of pitch and roll "
            "error all pass at alpha = 0.05 against the exact model; p: chi-squared test of "
            "the sum of z^2 of the means over the positions.",
        ),
        analysis_table(
            "experiment-pitch",
            "Pitch sweep: error per position",
            exp.analyses["paper-pitch"].analysis,
            "The roll sweep's 185 positions are in the data of its figures.",
        ),
    ]
    for name, rec in exp.analyses.items():
        items += experiment_figures_of(rec, name, PROTOCOL_FIGURES.get(name))
    c = exp.analyses["paper-pitch"].analysis.comparison
    highlights = (("virtual experiment (pitch sweep)", c.summary()),) if c is not None else ()
    return Section("experiment", _TITLE, tuple(paragraphs), tuple(items), highlights)
