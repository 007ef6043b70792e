"""The user's recording part of a study: one streaming scan, then either its error per
position against the model (with a reference) or its noise terms (a static record)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...calibration import CalibrationResult
from ...errors import InputError
from ...experiment import analyze_recording
from ...io.recording import (
    Recording,
    SkipReport,
    iter_recording,
    max_rows_in_memory,
    read_recording,
    sample_rate_hz,
)
from ...noise.characterize import Characterization, characterize
from ..inputs import Progress, StudyInputs
from .experiment import CHUNK_ROWS, AnalysedRecording, ReadOptions, analysed, compensate_and_analyse

__all__ = ["RecordingScan", "RecordingStudy", "StaticNoise", "recording_part", "scan_recording"]


@dataclass(frozen=True)
class RecordingScan:
    """What one pass over a recording found.

    Attributes
    ----------
    n : int
        Samples used.
    skipped : SkipReport or None
        Rows skipped, by reason (None: no chunk read).
    unit : str
        Unit of ax, ay, az in the file.
    t_first_s, t_last_s : float or None
        First and last time stamp (s), when the file has a t column.
    mean_norm_g : float
        Mean |a| over the samples (g); nan without samples.
    has_reference : bool
        Whether it has reference angles.
    source : str
    """

    n: int
    skipped: SkipReport | None
    unit: str
    t_first_s: float | None
    t_last_s: float | None
    mean_norm_g: float
    has_reference: bool
    source: str


@dataclass(frozen=True)
class StaticNoise:
    """A recording without reference angles read as one static record.

    ``characterization`` is None when its sampling rate is unknown (``rate_hz`` None)."""

    rate_hz: float | None
    characterization: Characterization | None


@dataclass(frozen=True)
class RecordingStudy:
    """A user's recording, scanned and analysed.

    Attributes
    ----------
    name : str
        Its file name.
    scan : RecordingScan
    analysis : AnalysedRecording or None
        With reference angles: the error per position against the report's sensor.
    calibration_name : str or None
        The calibration it was compensated with (with reference angles and a calibration).
    compensated : AnalysedRecording or None
        The recording compensated with it, against its residual error model.
    static : StaticNoise or None
        Without reference angles: its noise terms.
    """

    name: str
    scan: RecordingScan
    analysis: AnalysedRecording | None = None
    calibration_name: str | None = None
    compensated: AnalysedRecording | None = None
    static: StaticNoise | None = None


def scan_recording(path: Path, options: ReadOptions, progress: Progress) -> RecordingScan:
    """One streaming pass: counts, skipped rows, duration, mean |a| (progress at most once
    a second)."""
    n = 0
    skipped: SkipReport | None = None
    unit, has_reference, source = "", False, ""
    t_first: float | None = None
    t_last: float | None = None
    norm_sum = 0.0
    last = time.monotonic()
    chunks = iter_recording(
        path, chunk_rows=CHUNK_ROWS, unit=options.unit, accel_columns=options.accel_columns
    )
    for i, chunk in enumerate(chunks):
        if i == 0:
            unit, has_reference, source = str(chunk.unit), chunk.has_reference, chunk.source
            skipped = chunk.skipped
        elif skipped is not None:
            skipped = skipped.merge(chunk.skipped)
        if time.monotonic() - last > 1.0:  # at most one message a second
            last = time.monotonic()
            progress(f"recording: {n + chunk.n} samples read")
        if chunk.n:
            norm_sum += float(np.linalg.norm(chunk.accel_g(), axis=-1).sum())
            if chunk.t is not None:
                if t_first is None:
                    t_first = float(chunk.t[0])
                t_last = float(chunk.t[-1])
        n += chunk.n
    return RecordingScan(
        n=n,
        skipped=skipped,
        unit=unit,
        t_first_s=t_first,
        t_last_s=t_last,
        mean_norm_g=norm_sum / n if n else math.nan,
        has_reference=has_reference,
        source=source,
    )


def _rate_hz(rec: Recording) -> float | None:
    """Sampling rate of a recording (:func:`inclino.io.recording.sample_rate_hz`), or None."""
    try:
        return sample_rate_hz(rec)
    except InputError:
        return None


def static_noise(rec: Recording, rate_hz: float | None, progress: Progress) -> StaticNoise:
    """Noise terms of a recording without reference angles, read as one static record."""
    rate = rate_hz or _rate_hz(rec)
    if rate is None:
        return StaticNoise(None, None)
    progress(f"recording: Allan deviation and noise terms ({rec.n} samples)")
    char = characterize(rec.accel_g(), rate, temperature_c=rec.temperature_c, source=rec.source)
    return StaticNoise(rate, char)


def recording_part(inputs: StudyInputs, work_dir: Path) -> RecordingStudy | None:
    """The user's recording (None without one); raises InputError when it has no usable
    sample (a report on no data would be a report on nothing)."""
    path = inputs.recording
    if path is None:
        return None
    inputs.progress(f"recording: reading {path.name}")
    options = ReadOptions(unit=inputs.recording_unit, accel_columns=inputs.recording_columns)
    scan = scan_recording(path, options, inputs.progress)
    if scan.n == 0:
        why = scan.skipped.describe() if scan.skipped else "no data rows"
        raise InputError(
            f"{path.name}: no usable samples ({why}); fix the file or leave out --recording"
        )
    if not scan.has_reference:
        # the Allan deviation needs every sample: held whole, up to the stated limit
        rec = read_recording(
            path,
            unit=options.unit,
            accel_columns=options.accel_columns,
            max_rows=max_rows_in_memory(),
        )
        static = static_noise(rec, inputs.recording_rate_hz, inputs.progress)
        return RecordingStudy(path.name, scan, static=static)
    inputs.progress("recording: error per position beside the model")
    an = analyze_recording(
        path,
        error=inputs.test_sensor,
        chunk_rows=CHUNK_ROWS,
        unit=options.unit,
        accel_columns=options.accel_columns,
    )
    if inputs.calibration is None:
        return RecordingStudy(path.name, scan, analysis=analysed(an))
    cal = CalibrationResult.load(inputs.calibration)
    inputs.progress(f"recording: compensating with {inputs.calibration.name}")
    out = work_dir / "recording-compensated.parquet"
    comp = compensate_and_analyse(inputs.test_sensor, path, options, cal, out)
    return RecordingStudy(
        path.name,
        scan,
        analysis=analysed(an),
        calibration_name=inputs.calibration.name,
        compensated=analysed(comp),
    )
