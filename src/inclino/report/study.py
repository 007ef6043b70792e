"""A study: every result a report shows, computed once, before anything is drawn.

:func:`build_study` calls the compute functions of :mod:`inclino.report.compute` for the
sections asked for (by key) and returns a frozen :class:`Study`; the sections
(:mod:`inclino.report.sections`) only render it. A part a section does not need, or whose
inputs are absent (no recording given), stays None.
"""

from __future__ import annotations

import tempfile
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path

from ..calibration import CalibrationResult
from .compute.experiment import (
    CompensationStudy,
    ExperimentStudy,
    FitStudy,
    compensation_part,
    experiment_part,
    fit_part,
)
from .compute.noise import NOISE_SAMPLES, NoiseStudy, noise_part
from .compute.paper import PaperStudy, paper_part
from .compute.recording import RecordingStudy, recording_part
from .compute.selection import PartStudy, SelectionStudy, part_study, selection_study
from .compute.sensor import SensorStudy, is_noiseless, sensor_study
from .inputs import StudyInputs

__all__ = ["SECTION_KEYS", "Study", "build_study"]

#: The keys of the study's sections, in the order they are computed and shown.
SECTION_KEYS = (
    "sensor",
    "recording",
    "calibration",
    "error-model",
    "noise",
    "experiment",
    "fit",
    "calibration-demo",
    "selection",
    "your-part",
)


@dataclass(frozen=True)
class Study:
    """The inputs of one report and every result its sections show.

    Attributes
    ----------
    inputs : StudyInputs
        What it was made from (its labels and settings are shown).
    noiseless : bool
        The experiment's sensor has no noise: no Allan deviation, no simulated experiment.
    sensor, recording, calibration, paper, noise, experiment, fit, compensation,
    selection, part
        One result per section (see each type); None when not asked for or its inputs
        are absent.
    """

    inputs: StudyInputs
    noiseless: bool
    sensor: SensorStudy | None = None
    recording: RecordingStudy | None = None
    calibration: CalibrationResult | None = None
    paper: PaperStudy | None = None
    noise: NoiseStudy | None = None
    experiment: ExperimentStudy | None = None
    fit: FitStudy | None = None
    compensation: CompensationStudy | None = None
    selection: SelectionStudy | None = None
    part: PartStudy | None = None


def build_study(inputs: StudyInputs, sections: Collection[str] = SECTION_KEYS) -> Study:
    """Compute what the sections with these keys show (unknown keys need nothing).

    Simulated recordings go to ``inputs.work_dir`` (created), else to a temporary
    directory removed afterwards (the study keeps no open file).

    Raises
    ------
    InputError
        A user's file that cannot be used (e.g. a recording without a usable sample).
    """
    if inputs.work_dir is not None:
        inputs.work_dir.mkdir(parents=True, exist_ok=True)
        return _build(inputs, set(sections), inputs.work_dir)
    with tempfile.TemporaryDirectory(prefix="inclino-report-") as tmp:
        return _build(inputs, set(sections), Path(tmp))


def _build(inputs: StudyInputs, want: set[str], work_dir: Path) -> Study:
    noiseless = is_noiseless(inputs.test_sensor)
    sensor = sensor_study(inputs) if "sensor" in want else None
    # the user's own data first (and so a bad file fails before the long steps)
    recording = recording_part(inputs, work_dir) if "recording" in want else None
    calibration = None
    if "calibration" in want and inputs.calibration is not None:
        calibration = CalibrationResult.load(inputs.calibration)
    paper = paper_part(inputs) if "error-model" in want else None
    noise = None
    if "noise" in want and inputs.recording is None:
        inputs.progress(
            f"noise: Allan deviation of a simulated static record ({NOISE_SAMPLES} samples)"
        )
        noise = None if noiseless else noise_part(inputs)
    experiment = fit = compensation = None
    if want & {"experiment", "fit", "calibration-demo"} and not noiseless:
        experiment = experiment_part(inputs, work_dir)
        fit = fit_part(inputs, experiment) if "fit" in want else None
        if "calibration-demo" in want:
            compensation = compensation_part(inputs, experiment, work_dir)
    selection = part = None
    if want & {"selection", "your-part"}:
        selection = selection_study(inputs)
        part = part_study(inputs, selection) if "your-part" in want else None
    return Study(
        inputs=inputs,
        noiseless=noiseless,
        sensor=sensor,
        recording=recording,
        calibration=calibration,
        paper=paper,
        noise=noise,
        experiment=experiment,
        fit=fit,
        compensation=compensation,
        selection=selection,
        part=part,
    )
