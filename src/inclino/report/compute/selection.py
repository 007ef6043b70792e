"""The selection part of a study: the paper's question, every catalog part against the
target in each setting, the requirements for the target, and the user's part.

Settings (see :func:`selection_settings`): raw at 25 degC; calibrated (six-position) and
averaged at 25 degC; the same calibration over the temperature range; calibrated over the
range (six-position, then turntable), averaged.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from ...design.budget import Envelope
from ...design.selection import (
    DEFAULT_TEMPERATURE_RESIDUAL,
    CalibrationPlan,
    Candidate,
    Requirements,
    requirements,
    select_parts,
)
from ...sensor.catalog import PartSpec, load_catalog
from ..inputs import StudyInputs

__all__ = [
    "PAPER_ACCURACY_DEG",
    "PAPER_PART",
    "DriftNeed",
    "PartStudy",
    "SelectionStudy",
    "Setting",
    "drift_needed",
    "part_study",
    "selection_settings",
    "selection_study",
]

#: The paper's own predicted worst error for its sensor (roll at 60 deg pitch, Eq. 8), deg.
PAPER_ACCURACY_DEG = 1.9447
#: The paper's part.
PAPER_PART = "ADXL325"
#: The paper's envelope: |pitch| <= 60 deg, every roll.
PAPER_PITCH_RANGE_DEG = 60.0


@dataclass(frozen=True)
class Setting:
    """One setting the selection is answered for: how it is named in a sentence, and
    the options of :func:`~inclino.design.selection.select_parts`."""

    key: str
    column: str
    text: str
    hot: bool
    averaging_s: float | None
    plan: CalibrationPlan | None


@dataclass(frozen=True)
class DriftNeed:
    """The best complete part of the last setting, and the largest fraction of its
    datasheet's drift a temperature model may leave for it to meet the target (negative:
    not even a perfect model brings it within)."""

    part: str
    residual_fraction: float


@dataclass(frozen=True)
class SelectionStudy:
    """The selection's answers.

    Attributes
    ----------
    paper_raw, paper_calibrated : Candidate
        The paper's part in the paper's setting (±60 deg, its own predicted error, asin
        pitch), raw and calibrated (six-position, 25 degC).
    settings : tuple of Setting
    results : mapping of str to tuple of Candidate
        By setting key, ranked; a hot setting omits the parts bounded out (see ``floor_rad``).
    floor_rad : mapping of str to float
        Per part: its error at 25 degC less its calibration row (rad), a lower bound of its
        error in every hotter setting.
    need : DriftNeed or None
        None when the best part of the last setting meets the target (or none is complete).
    trange : str
        The temperature range in words ("-20..60 degC").
    envelope, envelope_hot : Envelope
        At 25 degC and over the temperature range.
    target_rad : float
    requirements : Requirements
        What a part must meet for the target over the envelope.
    """

    paper_raw: Candidate
    paper_calibrated: Candidate
    settings: tuple[Setting, ...]
    results: Mapping[str, tuple[Candidate, ...]]
    floor_rad: Mapping[str, float]
    need: DriftNeed | None
    trange: str
    envelope: Envelope
    envelope_hot: Envelope
    target_rad: float
    requirements: Requirements


@dataclass(frozen=True)
class PartStudy:
    """The user's part in every setting of the selection (by setting key)."""

    name: str
    by_setting: Mapping[str, Candidate]


def selection_settings(inputs: StudyInputs) -> tuple[Setting, ...]:
    """The five settings: raw, cal25, cal25-hot, calT, turnT (module docstring)."""
    lo, hi = inputs.temperature_c
    avg = inputs.averaging_s
    trange = f"{lo:g}..{hi:g} degC"
    six = CalibrationPlan()
    six_t = CalibrationPlan(temperature_c=(lo, hi))
    turn_t = CalibrationPlan(method="turntable", temperature_c=(lo, hi))
    frac = f"{DEFAULT_TEMPERATURE_RESIDUAL:.0%}"
    cal_how = (
        f"six-position, {six.dwell_s:g} s per position, references to "
        f"{math.degrees(six.reference_accuracy_rad):g} deg"
    )
    return (
        Setting(
            "raw",
            "raw, 25 degC",
            "raw: at 25 degC, one sample at 50 Hz, uncalibrated",
            False,
            None,
            None,
        ),
        Setting(
            "cal25",
            f"calibrated, {avg:g} s, 25 degC",
            f"calibrated ({cal_how}) and averaged for {avg:g} s, at 25 degC",
            False,
            avg,
            six,
        ),
        Setting(
            "cal25-hot",
            f"calibrated at 25 degC, {avg:g} s, {trange}",
            f"over {trange}, with that calibration made at 25 degC only (the datasheet's "
            f"whole bias and scale drift left) and averaged for {avg:g} s",
            True,
            avg,
            six,
        ),
        Setting(
            "calT",
            f"calibrated over {trange}, {avg:g} s",
            f"over {trange}, calibrated over {trange} (the six-position calibration repeated "
            f"across the range, a linear temperature model leaving {frac} of the datasheet's "
            f"drift, assumed) and averaged for {avg:g} s",
            True,
            avg,
            six_t,
        ),
        Setting(
            "turnT",
            f"turntable-calibrated over {trange}, {avg:g} s",
            f"over {trange}, with the paper's turntable calibration (202 positions) repeated "
            f"over {trange} instead (the same {frac} of the drift left) and averaged for "
            f"{avg:g} s",
            True,
            avg,
            turn_t,
        ),
    )


def _envelopes(inputs: StudyInputs) -> tuple[Envelope, Envelope]:
    lo, hi = inputs.temperature_c
    env = Envelope(math.radians(inputs.pitch_range_deg))
    env_hot = Envelope(
        math.radians(inputs.pitch_range_deg), temperature_min_c=lo, temperature_max_c=hi
    )
    return env, env_hot


def _study_parts(inputs: StudyInputs) -> list[PartSpec]:
    """Every catalog part, and the user's part when the catalog lacks it."""
    cat = load_catalog()
    parts = list(cat.values())
    if inputs.part is not None and all(p.name != cat.get(inputs.part).name for p in parts):
        parts.append(cat.get(inputs.part))
    return parts


def _candidate_floor(c: Candidate) -> float:
    """A candidate's error less its calibration row (rad): what drift cannot lower."""
    row = next((t for t in c.budget.terms if t.name == "calibration"), None)
    cal = 0.0 if row is None else max(row.pitch_rad, row.roll_rad)
    return c.error_rad - cal


def _rank_settings(
    inputs: StudyInputs, settings: tuple[Setting, ...]
) -> tuple[dict[str, tuple[Candidate, ...]], dict[str, float]]:
    """Every part in every setting; a hot setting skips the parts bounded out."""
    env, env_hot = _envelopes(inputs)
    target = math.radians(inputs.target_deg)
    parts = _study_parts(inputs)
    results: dict[str, tuple[Candidate, ...]] = {}
    floor: dict[str, float] = {}
    complete: set[str] = set()
    for st in settings:
        inputs.progress(f"selection: every catalog part, {st.column}")
        todo = parts
        if st.hot:
            # A part whose error at 25 degC, less its calibration row, already exceeds the
            # target fails every hotter setting too (drift only adds; the rest is the
            # same): a bound, kept for the table, instead of its budget.
            # The five lowest bounds are kept whatever they are, so that the closest part
            # of each setting is computed, not bounded.
            low = sorted(v for k, v in floor.items() if k in complete)[:5]
            keep = low[-1] if low else 0.0
            todo = [p for p in parts if floor.get(p.name, 0.0) <= max(target, keep)]
        results[st.key] = tuple(
            select_parts(
                todo,
                env_hot if st.hot else env,
                target,
                averaging_s=st.averaging_s,
                calibration=st.plan,
                compare_raw=False,
            )
        )
        if st.key in ("cal25", "calT"):
            # calT's bound holds for turnT too: the same drift, another calibration row.
            for c in results[st.key]:
                if c.complete:
                    complete.add(c.part)
                floor[c.part] = _candidate_floor(c)
    return results, floor


def drift_needed(part: PartSpec, inputs: StudyInputs, *, bisections: int = 8) -> float:
    """The largest fraction f of the datasheet's drift a turntable calibration over the
    temperature range may leave for ``part`` to meet the target (bisection on
    [0, DEFAULT_TEMPERATURE_RESIDUAL], ``bisections`` halvings; -1 when not even f = 0
    meets it)."""
    lo, hi = inputs.temperature_c
    _env, env_hot = _envelopes(inputs)
    target = math.radians(inputs.target_deg)

    def meets(f: float) -> bool:
        plan = CalibrationPlan(method="turntable", temperature_c=(lo, hi), temperature_residual=f)
        c = select_parts(
            [part],
            env_hot,
            target,
            averaging_s=inputs.averaging_s,
            calibration=plan,
            compare_raw=False,
        )[0]
        return c.meets is True

    if not meets(0.0):
        return -1.0
    a, b = 0.0, DEFAULT_TEMPERATURE_RESIDUAL
    for _ in range(bisections):
        mid = 0.5 * (a + b)
        a, b = (mid, b) if meets(mid) else (a, mid)
    return a


def selection_study(inputs: StudyInputs) -> SelectionStudy:
    """The selection's answers (see :class:`SelectionStudy`)."""
    cat = load_catalog()
    inputs.progress(f"selection: the paper's question for the {PAPER_PART}")
    paper_env = Envelope(math.radians(PAPER_PITCH_RANGE_DEG))
    paper_acc = math.radians(PAPER_ACCURACY_DEG)
    adxl = cat.get(PAPER_PART)
    raw = select_parts([adxl], paper_env, paper_acc, pitch_formula="asin")[0]
    plan = CalibrationPlan()  # six-position, as `inclino select --calibrated`
    cal = select_parts([adxl], paper_env, paper_acc, pitch_formula="asin", calibration=plan)[0]
    settings = selection_settings(inputs)
    results, floor = _rank_settings(inputs, settings)
    # What it takes: the largest drift fraction at which the best part of the last
    # setting (every figure known) meets the target.
    need: DriftNeed | None = None
    best = next((c for c in results["turnT"] if c.complete), None)
    if best is not None and best.meets is not True:
        need = DriftNeed(best.part, drift_needed(cat.get(best.part), inputs))
    env, env_hot = _envelopes(inputs)
    target = math.radians(inputs.target_deg)
    inputs.progress("selection: requirements for the target")
    lo, hi = inputs.temperature_c
    return SelectionStudy(
        paper_raw=raw,
        paper_calibrated=cal,
        settings=settings,
        results=results,
        floor_rad=floor,
        need=need,
        trange=f"{lo:g}..{hi:g} degC",
        envelope=env,
        envelope_hot=env_hot,
        target_rad=target,
        requirements=requirements(env, target),
    )


def part_study(inputs: StudyInputs, selection: SelectionStudy) -> PartStudy | None:
    """The user's part (``inputs.part``; None without one) in every setting."""
    if inputs.part is None:
        return None
    part = load_catalog().get(inputs.part)
    mine = {
        st.key: select_parts(
            [part],
            selection.envelope_hot if st.hot else selection.envelope,
            selection.target_rad,
            averaging_s=st.averaging_s,
            calibration=st.plan,
        )[0]
        for st in selection.settings
    }
    return PartStudy(part.name, mine)
