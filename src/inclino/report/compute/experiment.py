"""The turntable part of a study: the simulated experiment, the fit, the calibration.

:func:`experiment_part` runs both of the paper's protocols on the virtual turntable and
analyses each recording; :func:`fit_part` fits the sensor's parameters to them;
:func:`compensation_part` calibrates the sensor from both sweeps, compensates the
recordings and analyses them again. :func:`compensate_and_analyse` is the step a
user's own recording goes through too.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ...calibration import CalibrationResult, calibrate_turntable, residual_error_model
from ...errors import InputError
from ...experiment import (
    ExperimentAnalysis,
    SimulatedRun,
    analyze_recording,
    paper_pitch,
    paper_roll,
    simulate_recording,
)
from ...experiment.figures import ExperimentFigure, experiment_figures
from ...experiment.fit import FitResult, fit_experiment
from ...io.recording import UNITS, RecordingWriter, Unit, iter_recording, read_recording
from ...random import spawn
from ...sensor.error_source import AccelErrorSource
from ..inputs import Progress, StudyInputs
from .sensor import LEVEL_G

__all__ = [
    "CHUNK_ROWS",
    "AnalysedRecording",
    "CompensationStudy",
    "ExperimentStudy",
    "FitStudy",
    "ReadOptions",
    "analysed",
    "compensate_and_analyse",
    "compensation_part",
    "experiment_part",
    "fit_part",
    "injected_parameters",
]

#: Rows read at a time from a recording (memory stays bounded on long files).
CHUNK_ROWS = 500_000

#: Metadata keys of a raw recording that its compensated copy does not keep.
_RAW_ONLY_METADATA = ("unit", "format_version", "counts_per_g", "zero_g_counts", "gravity_mps2")


@dataclass(frozen=True)
class ReadOptions:
    """How a user's recording is read: its unit and its ax, ay, az columns (None: its
    metadata, the default names)."""

    unit: str | None = None
    accel_columns: tuple[str, str, str] | None = None


@dataclass(frozen=True)
class AnalysedRecording:
    """A recording's analysis and its Figs 7-9 as data."""

    analysis: ExperimentAnalysis
    figures: tuple[ExperimentFigure, ...]


def analysed(analysis: ExperimentAnalysis) -> AnalysedRecording:
    """An analysis with its figures' data (:func:`inclino.experiment.figures.experiment_figures`)."""
    return AnalysedRecording(analysis, tuple(experiment_figures(analysis)))


@dataclass(frozen=True)
class ExperimentStudy:
    """Both paper protocols simulated and analysed.

    Attributes
    ----------
    runs : mapping of str to SimulatedRun
        By protocol name (paper-pitch, paper-roll): what the virtual turntable wrote.
    analyses : mapping of str to AnalysedRecording
        The same keys: each recording analysed against the sensor's exact model.
    """

    runs: Mapping[str, SimulatedRun]
    analyses: Mapping[str, AnalysedRecording]


@dataclass(frozen=True)
class FitStudy:
    """The sensor's parameters fitted to each protocol, beside the injected ones.

    Attributes
    ----------
    fits : mapping of str to FitResult
        By protocol name.
    injected : mapping of str to float
        The simulated sensor's own bias (g), scale error and misalignment, by fit name.
    """

    fits: Mapping[str, FitResult]
    injected: Mapping[str, float]


@dataclass(frozen=True)
class CompensationStudy:
    """The turntable calibration from both sweeps and the sweeps compensated with it.

    Attributes
    ----------
    calibration : CalibrationResult
        a_cal = M (a_raw - b), all 12 parameters with their covariance.
    path : Path
        Where its JSON was written.
    after : mapping of str to AnalysedRecording
        By protocol name: the compensated recording against the residual error model.
    """

    calibration: CalibrationResult
    path: Path
    after: Mapping[str, AnalysedRecording]


def experiment_part(inputs: StudyInputs, work_dir: Path) -> ExperimentStudy:
    """Both paper protocols on the virtual turntable with the test sensor (seeded by the
    second and third children of ``inputs.rng``), written into ``work_dir`` and analysed."""
    runs: dict[str, SimulatedRun] = {}
    analyses: dict[str, AnalysedRecording] = {}
    gens = spawn(inputs.rng, 3)[1:]
    protocols = (
        paper_pitch(samples=inputs.experiment_samples),
        paper_roll(samples=inputs.experiment_samples),
    )
    for proto, gen in zip(protocols, gens, strict=True):
        inputs.progress(
            f"experiment: {proto.name} on the virtual turntable "
            f"({len(proto)} positions x {inputs.experiment_samples} samples)"
        )
        path = work_dir / f"{proto.name}.parquet"
        run = simulate_recording(
            proto,
            inputs.test_sensor,
            path,
            rng=gen,
            metadata={"sensor": inputs.sensor_label or inputs.error_label},
        )
        inputs.progress(f"experiment: analysing {path.name}")
        runs[proto.name] = run
        analyses[proto.name] = analysed(analyze_recording(path, error=inputs.test_sensor))
    return ExperimentStudy(runs, analyses)


def injected_parameters(sensor: AccelErrorSource) -> dict[str, float]:
    """The sensor's own bias, scale and misalignment (a SensorModel's), by fit name
    (bias_x, scale_x, mis_xy, ...): the terms the source has (a Gaussian error: its bias)."""
    out: dict[str, float] = {}
    for i, ax in enumerate("xyz"):
        b = getattr(sensor, "bias_g", None)
        sc = getattr(sensor, "scale_error", None)
        if b is not None:
            out[f"bias_{ax}"] = float(np.asarray(b)[i])
        if sc is not None:
            out[f"scale_{ax}"] = float(np.asarray(sc)[i])
    m = getattr(sensor, "misalignment", None)
    if m is not None:
        m = np.asarray(m)
        for i, a in enumerate("xyz"):
            for j, b in enumerate("xyz"):
                if i != j:
                    out[f"mis_{a}{b}"] = float(m[i, j])
    return out


def fit_part(inputs: StudyInputs, experiment: ExperimentStudy) -> FitStudy:
    """:func:`inclino.experiment.fit.fit_experiment` on each protocol's analysis."""
    fits: dict[str, FitResult] = {}
    for name, rec in experiment.analyses.items():
        inputs.progress(f"fit: sensor parameters from {name}")
        fits[name] = fit_experiment(rec.analysis.stats)
    return FitStudy(fits, injected_parameters(inputs.test_sensor))


def _recording_unit(unit: str) -> Unit:
    """A calibration's ``unit_out`` as a recording's unit (InputError if it is none)."""
    for u in UNITS:
        if u == unit:
            return u
    raise InputError(f"calibration unit_out {unit!r} is not one of {', '.join(UNITS)}")


def compensate_and_analyse(
    sensor: AccelErrorSource,
    path: Path,
    read_options: ReadOptions,
    cal: CalibrationResult,
    out: Path,
) -> ExperimentAnalysis:
    """Compensate a recording with a calibration chunk by chunk, write it to ``out``, and
    analyse it against the calibration's residual error model (the sensor's noise carried
    through M: sd_cal = |diag M| sd_raw)."""
    noise_sd = np.sqrt(np.diag(np.asarray(sensor.noise_covariance(np.array(LEVEL_G)))))
    residual = residual_error_model(cal, noise_std_g=np.abs(np.diag(cal.matrix)) * noise_sd)
    unit_out = _recording_unit(cal.unit_out)
    writer: RecordingWriter | None = None
    try:
        for chunk in iter_recording(
            path,
            chunk_rows=CHUNK_ROWS,
            unit=read_options.unit,
            accel_columns=read_options.accel_columns,
        ):
            comp = replace(chunk, accel=cal.apply_recording(chunk), unit=unit_out)
            cols = comp.columns()
            if writer is None:
                meta = {k: v for k, v in chunk.metadata.items() if k not in _RAW_ONLY_METADATA}
                writer = RecordingWriter(out, columns=tuple(cols), unit=cal.unit_out, metadata=meta)
                writer.open()
            writer.write(cols)
    finally:
        if writer is not None:
            writer.close()
    return analyze_recording(out, error=residual, chunk_rows=CHUNK_ROWS)


def compensation_part(
    inputs: StudyInputs, experiment: ExperimentStudy, work_dir: Path
) -> CompensationStudy:
    """Turntable least squares on both sweeps (all 12 parameters), saved as
    ``work_dir/calibration.json``; each sweep compensated and analysed again."""
    progress: Progress = inputs.progress
    progress("calibration: turntable least squares on both sweeps")
    recs = {n: read_recording(run.path) for n, run in experiment.runs.items()}
    acc = np.concatenate([r.accel_g() for r in recs.values()])
    ref_p = np.deg2rad(np.concatenate([np.asarray(r.ref_pitch_deg) for r in recs.values()]))
    ref_r = np.deg2rad(np.concatenate([np.asarray(r.ref_roll_deg) for r in recs.values()]))
    cal = calibrate_turntable(acc, ref_p, ref_r, unit="g")
    cal_path = work_dir / "calibration.json"
    cal.save(cal_path)
    after: dict[str, AnalysedRecording] = {}
    for n in recs:
        progress(f"calibration: compensating and analysing {n}")
        out = work_dir / f"{n}-compensated.parquet"
        an = compensate_and_analyse(
            inputs.test_sensor, experiment.runs[n].path, ReadOptions(), cal, out
        )
        after[n] = analysed(an)
    return CompensationStudy(cal, cal_path, after)
