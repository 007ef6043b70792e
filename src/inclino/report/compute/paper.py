"""The paper's simulation part of a study: Figs 3-6 and the pitch formulas, as data."""

from __future__ import annotations

from dataclasses import dataclass

from ...paper import FigureData, paper_study
from ..inputs import StudyInputs

__all__ = ["PaperStudy", "paper_part"]


@dataclass(frozen=True)
class PaperStudy:
    """The paper's figures (exact, first order and Monte Carlo), by name.

    Attributes
    ----------
    figures : tuple of FigureData
        fig3, fig4, fig5, fig6 and pitch-formulas, in :func:`inclino.paper.paper_study`'s
        order.
    """

    figures: tuple[FigureData, ...]

    def figure(self, name: str) -> FigureData:
        """The figure called ``name`` (KeyError if absent)."""
        return {f.name: f for f in self.figures}[name]


def paper_part(inputs: StudyInputs) -> PaperStudy:
    """Figs 3-6 for the study's error model, exact and Monte Carlo (``inputs.samples``
    draws per attitude, seeded by ``inputs.rng``)."""
    inputs.progress(
        f"error model: Figs 3-6, exact and Monte Carlo ({inputs.samples} draws per attitude)"
    )
    figs = paper_study(
        error=inputs.error,
        samples=inputs.samples,
        rng=inputs.rng,
        progress=lambda m: inputs.progress(f"  {m}"),
    )
    return PaperStudy(tuple(figs))
