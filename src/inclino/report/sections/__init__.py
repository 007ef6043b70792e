"""The sections of a study report: each module renders one part of a built
:class:`~inclino.report.study.Study` into a :class:`~inclino.report.document.Section`.

A section's ``render(study)`` draws figures and lays out tables from the study's finished
results; it computes nothing (no workflow call, no random draw, no fit: those are in
:mod:`inclino.report.compute`), and returns None when its part is absent (e.g. no
recording given). :func:`build_sections` builds the study the builders need, then renders
them in order. Every error propagates (an ImportError too: every module a section uses is
part of the package or a declared dependency), so a section never fails in silence.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ..document import Section
from ..inputs import StudyInputs
from ..study import Study, build_study
from . import calibration, compensation, experiment, fit, noise, paper, part, recording, selection
from . import sensor as sensor_section

__all__ = ["SECTION_BUILDERS", "SectionBuilder", "build_sections", "render_sections"]


@dataclass(frozen=True)
class SectionBuilder:
    """One section: its key (what :func:`~inclino.report.study.build_study` computes for
    it), its title, and the function that renders it from the built study."""

    key: str
    title: str
    build: Callable[[Study], Section | None]


#: The sections of a study report, in order (the keys of ``study.SECTION_KEYS``).
SECTION_BUILDERS: tuple[SectionBuilder, ...] = (
    SectionBuilder("sensor", "The sensor", sensor_section.render),
    # the user's own data first (and so a bad file fails before the long steps)
    SectionBuilder("recording", "Your recording", recording.render),
    SectionBuilder("calibration", "Your calibration", calibration.render),
    SectionBuilder("error-model", "The paper's simulation (Figs 3-6)", paper.render),
    SectionBuilder("noise", "Noise and averaging", noise.render),
    SectionBuilder("experiment", "The turntable experiment (Figs 7-9)", experiment.render),
    SectionBuilder("fit", "The sensor's parameters fitted to the experiment", fit.render),
    SectionBuilder("calibration-demo", "Calibration and compensation", compensation.render),
    SectionBuilder("selection", "Sensor selection", selection.render),
    SectionBuilder("your-part", "Your part", part.render),
)


def render_sections(
    study: Study, builders: Sequence[SectionBuilder] = SECTION_BUILDERS
) -> list[Section]:
    """Render a built study, section by section, in order (a section whose part is
    absent makes none)."""
    sections: list[Section] = []
    for b in builders:
        sec = b.build(study)
        if sec is not None:
            sections.append(sec)
    return sections


def build_sections(
    inputs: StudyInputs, builders: Sequence[SectionBuilder] = SECTION_BUILDERS
) -> list[Section]:
    """Build the study the builders need (:func:`~inclino.report.study.build_study`, by
    their keys) and render it.

    Returns
    -------
    list of Section
        The sections made (a builder whose inputs are absent makes none).

    Raises
    ------
    Exception
        Whatever a computation or a section raises: no error is hidden.
    """
    return render_sections(build_study(inputs, [b.key for b in builders]), builders)
