"""Selection results in words: a candidate's error, a count, the parts that meet."""

from __future__ import annotations

import math
from collections.abc import Sequence

from ...design.selection import DEFAULT_TEMPERATURE_RESIDUAL, Candidate
from ...sensor.catalog import BUDGET_FIGURES

__all__ = [
    "candidate_row",
    "cell",
    "count",
    "err_text",
    "outcome",
    "pct_assumed",
    "short_missing",
]

_NUMBER_WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine")

#: Budget terms in plain words, for sentences.
_PLAIN_TERMS = {
    "bias": "bias",
    "bias_tc": "bias drift",
    "scale": "scale error",
    "scale_tc": "scale drift",
    "misalignment": "misalignment",
    "nonlinearity": "nonlinearity",
    "quantization": "quantisation",
    "noise": "noise",
    "calibration": "the calibration's own uncertainty",
}


def candidate_row(label: str, c: Candidate) -> tuple[str, str, str, float, float, str, str]:
    """A table row: label, part, verdict, pitch and roll error (deg), dominant, missing."""
    return (
        label,
        c.part,
        c.verdict,
        math.degrees(c.pitch_error_rad),
        math.degrees(c.roll_error_rad),
        c.dominant_term,
        ", ".join(c.missing) or "none",
    )


def err_text(c: Candidate) -> str:
    """A candidate's error for a sentence: the larger of pitch and roll, deg."""
    e = math.degrees(c.error_rad)
    return "more than 90 deg (no small angle)" if e > 90 else f"{e:.3f} deg"


def cell(c: Candidate) -> str:
    """A ranking cell: the verdict and the error (deg)."""
    e = math.degrees(c.error_rad)
    return f"{c.verdict} {'> 90' if e > 90 else f'{e:.3f}'}"


def _names(cands: Sequence[Candidate], limit: int = 6) -> str:
    shown = [f"{c.part} ({err_text(c)})" for c in cands[:limit]]
    more = len(cands) - limit
    return ", ".join(shown) + (f" and {more} more" if more > 0 else "")


def count(n: int) -> str:
    """A count in words up to nine ("no", "one", ...), in digits above."""
    return _NUMBER_WORDS[n] if n < len(_NUMBER_WORDS) else str(n)


def pct_assumed() -> str:
    """The drift fraction a temperature model is assumed to leave, as a percentage."""
    return f"{DEFAULT_TEMPERATURE_RESIDUAL:.0%}"


def short_missing(c: Candidate) -> str:
    """A candidate's missing figures by their short names (noise, offset_tc, ...)."""
    short = {keys[0]: term for term, keys in BUDGET_FIGURES.items()}
    return ", ".join(short.get(m, m) for m in c.missing)


def _plain(term: str) -> str:
    return _PLAIN_TERMS.get(term, term)


def outcome(ranked: Sequence[Candidate]) -> str:
    """'four do: A (x deg), ...' or 'none (best X, y deg, dominant z)'."""
    meet = [c for c in ranked if c.meets is True]
    if meet:
        return f"{count(len(meet))} {'does' if len(meet) == 1 else 'do'}: {_names(meet)}"
    best = next((c for c in ranked if c.complete), None)
    if best is None:
        return "none"
    return f"none (best {best.part}, {err_text(best)}, mostly {_plain(best.dominant_term)})"
