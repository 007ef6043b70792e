"""``inclino calibrate`` and ``inclino compensate``: a thin layer over
:mod:`inclino.calibration` and :mod:`inclino.io.recording`."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import click
import numpy as np

from ..calibration import (
    CalibrationResult,
    TurntableSums,
    calibrate_multi_position,
    calibrate_multi_position_search,
    calibrate_six_position,
    detect_six_positions,
    detect_static,
    read_sections,
    reference_accel,
)
from ..calibration.result import default_gravity, default_unit_out
from ..errors import InputError
from ..io.atomic import check_output, write_text_atomic
from ..io.jsonio import dumps
from ..io.recording import (
    RATE_METADATA_KEYS,
    Recording,
    RecordingWriter,
    SkipReport,
    Unit,
    iter_recording,
    max_rows_in_memory,
    read_recording,
    recording_metadata,
    sample_rate_hz,
)
from ..units import G_N_MPS2
from ._recording_options import RecordingArgs, recording_options

__all__ = ["command", "compensate_command"]

METHOD_CHOICES = ("turntable", "six-position", "multi-position")


def _read_options(
    path: str,
    reading: RecordingArgs,
    check_unit: bool,
    calibration: CalibrationResult | None,
) -> tuple[dict[str, Any], bool]:
    """The reader's options for ``path`` (and whether to check its unit)."""
    options = reading.read_options()
    meta = recording_metadata(path)
    if options.get("unit") is None and calibration is not None and meta.get("unit") is None:
        options["unit"] = calibration.unit_in  # the calibration says what it reads
    counts_said = options.get("unit") == "counts" or (
        calibration is not None and meta.get("unit") == "counts"
    )  # by the user, or by a file read with a counts calibration
    if counts_said and options.get("counts_per_g") is None and "counts_per_g" not in meta:
        # The calibration needs no counts scale (M carries it); the reader does, to check.
        options["counts_per_g"], check_unit = 1.0, False
    return options, check_unit


def _read(
    path: str,
    reading: RecordingArgs,
    *,
    check_unit: bool = True,
    calibration: CalibrationResult | None = None,
    keep_extra: bool = False,
) -> Recording:
    options, check_unit = _read_options(path, reading, check_unit, calibration)
    rec = read_recording(
        path,
        check_unit=check_unit,
        keep_extra=keep_extra,
        max_rows=max_rows_in_memory(),  # six- and multi-position hold the whole recording
        **options,
    )
    if rec.skipped:
        click.echo(f"inclino: {path}: {rec.skipped.describe()}", err=True)
    # A reading of exactly (0, 0, 0) is a logger's fill value, never a sensor at rest.
    zero = np.all(rec.accel == 0.0, axis=1)
    if zero.any():
        first = int(rec.row[int(np.argmax(zero))])
        click.echo(
            f"inclino: {path}: {int(zero.sum())} rows skipped: ax, ay, az all exactly 0 "
            f"(a fill value, not a reading; first: line {first})",
            err=True,
        )
        rec = _keep_rows(rec, ~zero)
        if rec.n == 0:
            raise InputError(f"{path}: no usable samples (every row reads 0, 0, 0)")
    return rec


class _Stream:
    """A recording chunk by chunk, as :func:`_read` reads it whole (memory bounded by the
    chunk): rows reading exactly (0, 0, 0) dropped; :meth:`notes` prints, once the file is
    read, what :func:`_read` prints (skipped rows, fill values)."""

    def __init__(
        self,
        path: str,
        reading: RecordingArgs,
        *,
        check_unit: bool,
        calibration: CalibrationResult | None = None,
        keep_extra: bool = False,
    ) -> None:
        self.path = path
        options, check_unit = _read_options(path, reading, check_unit, calibration)
        self.options: dict[str, Any] = {**options, "check_unit": check_unit}
        if keep_extra:
            self.options["keep_extra"] = True
        self.skipped = SkipReport()
        self.rows = 0  # usable rows read, fill values included
        self.zero = 0
        self.zero_first: int | None = None

    def __iter__(self) -> Any:
        for chunk in iter_recording(self.path, **self.options):
            self.skipped = self.skipped.merge(chunk.skipped)
            self.rows += chunk.n
            zero = np.all(chunk.accel == 0.0, axis=1)
            if zero.any():
                if self.zero_first is None:
                    self.zero_first = int(chunk.row[int(np.argmax(zero))])
                self.zero += int(zero.sum())
                chunk = _keep_rows(chunk, ~zero)
            yield chunk

    def notes(self) -> None:
        """Refuse a file without usable rows; print the skipped rows and fill values."""
        name = Path(self.path).name
        if self.rows == 0:
            why = self.skipped.describe() if self.skipped else "the file has a header but no rows"
            raise InputError(f"{name}: no usable samples ({why})")
        if self.skipped:
            click.echo(f"inclino: {self.path}: {self.skipped.describe()}", err=True)
        if self.zero:
            click.echo(
                f"inclino: {self.path}: {self.zero} rows skipped: ax, ay, az all exactly 0 "
                f"(a fill value, not a reading; first: line {self.zero_first})",
                err=True,
            )
            if self.zero == self.rows:
                raise InputError(f"{self.path}: no usable samples (every row reads 0, 0, 0)")


class _RefCheck:
    """:func:`_drop_ref_mismatch` across chunks: each position's first reference angles are
    kept (at most :data:`inclino.calibration.turntable.MAX_ORIENTATIONS` positions)."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.first: dict[int, tuple[float, float]] = {}
        self.bad = 0
        self.bad_first: tuple[int, int] | None = None

    def keep(self, rec: Recording) -> Recording:
        if rec.position is None or rec.ref_pitch_deg is None or rec.ref_roll_deg is None:
            return rec
        if rec.n == 0:
            return rec
        from ..calibration.turntable import MAX_ORIENTATIONS

        pos = rec.position.astype(np.int64)
        ref = np.stack([rec.ref_pitch_deg, rec.ref_roll_deg], axis=1)
        uniq, first = np.unique(pos, return_index=True)
        for p, i in zip(uniq.tolist(), first.tolist(), strict=True):
            self.first.setdefault(p, (float(ref[i, 0]), float(ref[i, 1])))
        if len(self.first) > MAX_ORIENTATIONS:
            raise InputError(
                f"{self.path}: more than {MAX_ORIENTATIONS} positions: a turntable recording "
                "holds a few"
            )
        want = np.array([self.first[p] for p in uniq.tolist()])[np.searchsorted(uniq, pos)]
        bad = np.any(ref != want, axis=1)
        if not bad.any():
            return rec
        if self.bad_first is None:
            i = int(np.argmax(bad))
            self.bad_first = (int(rec.row[i]), int(pos[i]))
        self.bad += int(bad.sum())
        return _keep_rows(rec, ~bad)

    def notes(self) -> None:
        if self.bad and self.bad_first is not None:
            click.echo(
                f"inclino: {self.path}: {self.bad} rows skipped whose reference angles differ "
                f"from their position's first row (first: line {self.bad_first[0]}, position "
                f"{self.bad_first[1]}); give each orientation its own position",
                err=True,
            )


def _turntable_streamed(
    file: str, reading: RecordingArgs, gravity: float | None
) -> CalibrationResult:
    """The turntable calibration from the recording's sums, chunk by chunk (memory does
    not grow with the file: :class:`~inclino.calibration.TurntableSums`)."""
    stream = _Stream(file, reading, check_unit=True)
    refs = _RefCheck(file)
    sums: TurntableSums | None = None
    for chunk in stream:
        if sums is None:
            if chunk.ref_pitch_deg is None or chunk.ref_roll_deg is None:
                raise InputError(
                    f"{file}: the turntable method needs columns ref_pitch_deg and ref_roll_deg"
                )
            _check_gravity(gravity, chunk.unit)
            sums = TurntableSums(unit=chunk.unit, gravity=gravity)
        chunk = refs.keep(chunk)
        assert chunk.ref_pitch_deg is not None and chunk.ref_roll_deg is not None
        sums.add(chunk.accel, np.radians(chunk.ref_pitch_deg), np.radians(chunk.ref_roll_deg))
    stream.notes()
    refs.notes()
    assert sums is not None
    return sums.result()


def _check_gravity(gravity: float | None, unit: str) -> None:
    if gravity is not None:
        # Local gravity lies within 0.3 % of g_n on Earth: half to twice g_n in the output
        # unit is generous, and catches 9.81 given for a calibration in g (or 1 in m/s^2).
        g_n = default_gravity(default_unit_out(unit))
        if not 0.5 * g_n <= gravity <= 2.0 * g_n:
            raise InputError(
                f"--gravity is local gravity in the output unit (about {g_n:g} "
                f"{default_unit_out(unit)}), got {gravity!r}"
            )


def _keep_rows(rec: Recording, keep: np.ndarray) -> Recording:
    """``rec`` without the rows where ``keep`` is False (every per-row column)."""
    per_row = {
        name: getattr(rec, name)[keep]
        for name in ("t", "temperature_c", "position", "ref_pitch_deg", "ref_roll_deg")
        if getattr(rec, name) is not None
    }
    extra = {k: v[keep] for k, v in rec.extra.items()}
    return replace(rec, accel=rec.accel[keep], row=rec.row[keep], extra=extra, **per_row)


def _drop_ref_mismatch(rec: Recording, path: str) -> Recording:
    """Rows whose reference angles differ from their position's first row are skipped and
    counted: a table that moved within a position would bias the fit without a trace."""
    if rec.position is None or rec.ref_pitch_deg is None or rec.ref_roll_deg is None:
        return rec
    _, first, inverse = np.unique(rec.position, return_index=True, return_inverse=True)
    ref = np.stack([rec.ref_pitch_deg, rec.ref_roll_deg], axis=1)
    bad = np.any(ref != ref[first][inverse], axis=1)
    if not bad.any():
        return rec
    i = int(np.argmax(bad))
    click.echo(
        f"inclino: {path}: {int(bad.sum())} rows skipped whose reference angles differ "
        f"from their position's first row (first: line {int(rec.row[i])}, position "
        f"{int(rec.position[i])}); give each orientation its own position",
        err=True,
    )
    return _keep_rows(rec, ~bad)


class _Median:
    """The median of a stream of values >= 0 in bounded memory: exact while the stream fits
    in its first chunk; else from a histogram of 2^20 bins over [0, 4 m0) (m0 the first
    chunk's median), to half a bin, 2e-6 m0; beyond the histogram, inf."""

    BINS = 1 << 20

    def __init__(self) -> None:
        self.first: np.ndarray | None = None
        self.hist: np.ndarray | None = None
        self.top = 1.0
        self.above = 0
        self.n = 0

    def add(self, values: np.ndarray) -> None:
        v = values[np.isfinite(values)]
        if not v.size:
            return
        if self.first is None:
            self.first = v.copy()
            m0 = float(np.median(v))
            self.top = 4.0 * m0 if m0 > 0 else 1.0
            self.hist = np.zeros(self.BINS, dtype=np.int64)
        assert self.hist is not None
        idx = np.floor(v * (self.BINS / self.top)).astype(np.int64)
        inside = idx < self.BINS
        self.above += int(v.size - np.count_nonzero(inside))
        self.hist += np.bincount(idx[inside], minlength=self.BINS)
        self.n += int(v.size)

    def value(self) -> float:
        if self.first is None or self.hist is None:
            return float("nan")
        if self.n == self.first.size:
            return float(np.median(self.first))
        rank = (self.n - 1) / 2.0  # 0-based rank of the median
        cum = np.cumsum(self.hist)
        k = int(np.searchsorted(cum, rank, side="right"))
        if k >= self.BINS:
            return float("inf")
        return (k + 0.5) * self.top / self.BINS


def _check_compensated(norm: float, cal: CalibrationResult, file: str, cal_path: str) -> None:
    """The compensated median |a| must be near the calibration's gravity (a sensor mostly
    at rest, as the reader's unit check assumes): otherwise the data are not in unit_in."""
    if not 0.5 * cal.gravity <= norm <= 2.0 * cal.gravity:
        raise InputError(
            f"{file}: compensated with {Path(cal_path).name}, the median |a| is {norm:.4g} "
            f"{cal.unit_out}, not about {cal.gravity:g}: the data are not in the "
            f"calibration's unit_in {cal.unit_in!r} (check --unit and the file's metadata)"
        )


def _named(exc: InputError, *paths: str) -> InputError:
    """``exc`` naming the files (at the end) unless the message already names one."""
    text = str(exc)
    if any(Path(p).name in text for p in paths):
        return exc
    return InputError(f"{text} (in {' with '.join(paths)})")


def _norm_rows(
    cal: CalibrationResult, rec: Recording, ranges: dict[str, tuple[int, int]]
) -> list[dict[str, Any]]:
    rows = []
    for name, (start, end) in ranges.items():
        seg = rec.accel[start:end]
        before = float(np.mean(np.linalg.norm(seg, axis=1)))
        temp = None if rec.temperature_c is None else rec.temperature_c[start:end]
        after_vec = cal.apply(
            seg, unit=rec.unit, temperature_c=temp if cal.temperature is not None else None
        )
        after = float(np.mean(np.linalg.norm(after_vec, axis=1)))
        rows.append(
            {
                "name": name,
                "start": int(start),
                "end": int(end),
                "norm_before": before,
                "norm_after": after,
            }
        )
    return rows


def _print_result(cal: CalibrationResult, sections: list[dict[str, Any]]) -> None:
    std = cal.parameter_std
    u_in, u_out = cal.unit_in, cal.unit_out
    click.echo(f"method: {cal.method}   unit: {u_in} -> {u_out}   gravity: {cal.gravity:g} {u_out}")
    click.echo(f"samples: {cal.n_samples}   intervals: {cal.n_intervals}")
    click.echo(f"bias b ({u_in}):")
    for i, ax in enumerate("xyz"):
        click.echo(f"  b_{ax} = {cal.bias[i]: .6f} +- {std['bias'][i]:.6f}")
    click.echo(f"matrix M ({u_out}/{u_in}), a_cal = M (a_raw - b):")
    for i in range(3):
        cells = "  ".join(f"{cal.matrix[i, j]: .6f} +- {std['matrix'][i, j]:.6f}" for j in range(3))
        click.echo(f"  {cells}")
    click.echo(f"residual rms: {cal.residual_rms:.6g} {u_out}")
    if cal.placement_tilt_deg is not None:
        tilt = ", ".join(f"{ax} {t:.3f}" for ax, t in zip("xyz", cal.placement_tilt_deg))
        click.echo(f"placement tilt per pair (common-mode, deg): {tilt}")
    if cal.temperature is not None:
        tm = cal.temperature
        click.echo(f"temperature model about {tm.reference_c:g} degC, degree {tm.degree}")
    if sections:
        click.echo(f"|a| per static section (mean, {u_in} before -> {u_out} after):")
        for r in sections:
            click.echo(
                f"  {r['name']:>8}  [{r['start']}, {r['end']})  "
                f"{r['norm_before']:.5f} -> {r['norm_after']:.5f}"
            )


@click.command("calibrate")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "--method",
    type=click.Choice(METHOD_CHOICES),
    required=True,
    help="turntable: known orientations (ref_pitch_deg, ref_roll_deg); six-position: "
    "each axis at +1 g and -1 g; multi-position: static intervals, no reference.",
)
@recording_options()
@click.option(
    "--gravity",
    type=float,
    default=None,
    help="Local gravity in the output unit (default g_n: 1 g or 9.80665 m/s^2).",
)
@click.option(
    "--sections",
    "sections_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Six-position: JSON of {name: {start, end}} samples for x_p, x_a, y_p, y_a, "
    "z_p, z_a (end exclusive); default: detect them.",
)
@click.option(
    "--init-static",
    "init_static_s",
    type=float,
    default=2.0,
    show_default=True,
    help="Seconds at rest at the start that set the static threshold.",
)
@click.option(
    "--threshold",
    "threshold_text",
    default="4",
    show_default=True,
    help="Static when the window's variance magnitude < THRESHOLD x the initial one; "
    "'auto' (multi-position): try 1 to 10, keep the smallest residual "
    "(Tedaldi et al. 2014).",
)
@click.option(
    "--window",
    "window_s",
    type=float,
    default=1.0,
    show_default=True,
    help="Sliding window of the static detector (s).",
)
@click.option(
    "--min-static",
    "min_static_s",
    type=float,
    default=0.5,
    show_default=True,
    help="Shortest static interval kept (s).",
)
@click.option(
    "--parameters",
    type=click.Choice(("9", "12")),
    default="9",
    show_default=True,
    help="Multi-position: 9 (bias, scale, triangular misalignment) or 12 (needs "
    "ref_pitch_deg/ref_roll_deg).",
)
@click.option(
    "--loss",
    type=click.Choice(("linear", "soft_l1", "huber", "cauchy")),
    default="soft_l1",
    show_default=True,
    help="Multi-position robust loss.",
)
@click.option(
    "--temperature-degree",
    type=click.IntRange(0, 5),  # _MAX_TEMPERATURE_DEGREE
    default=0,
    show_default=True,
    help="Turntable: degree of b(T) and scale(T) (needs temperature_c); 0 = none.",
)
@click.option(
    "--out",
    "out_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Write the calibration JSON here.",
)
@click.option("--force", is_flag=True, help="Replace --out if it exists.")
@click.option("--json", "as_json", is_flag=True, help="Print the calibration as JSON.")
def command(
    file: str,
    method: str,
    reading: RecordingArgs,
    gravity: float | None,
    sections_path: str | None,
    init_static_s: float,
    threshold_text: str,
    window_s: float,
    min_static_s: float,
    parameters: str,
    loss: str,
    temperature_degree: int,
    out_path: str | None,
    force: bool,
    as_json: bool,
) -> None:
    """Calibrate an accelerometer from a recording: a_cal = M (a_raw - b)."""
    if out_path:  # before any work
        check_output(out_path, force=force, inputs=(file, sections_path))
    rate_hz = reading.rate_hz
    auto = threshold_text.strip().lower() == "auto"
    try:
        threshold_factor = 4.0 if auto else float(threshold_text)
    except ValueError:
        raise InputError(
            f"--threshold must be a number or 'auto', got {threshold_text!r}"
        ) from None
    _check_options(
        threshold_factor=threshold_factor,
        init_static_s=init_static_s,
        window_s=window_s,
        min_static_s=min_static_s,
        rate_hz=rate_hz,
        gravity=gravity,
        temperature_degree=temperature_degree,
    )
    if method == "turntable" and temperature_degree == 0:  # streamed: any file size
        try:
            cal = _turntable_streamed(file, reading, gravity)
        except InputError as exc:
            raise _named(exc, file) from None
        _report(cal, None, method, {}, (file, sections_path), out_path, as_json, force)
        return
    rec = _read(file, reading, check_unit=method != "multi-position")
    if method == "multi-position" and rec.unit != "counts":
        # Counts carry an unknown offset (the fit finds it); g and m/s^2 must read 1 g at rest.
        norm_g = float(np.median(np.linalg.norm(rec.accel_g(), axis=1)))
        if not 0.5 <= norm_g <= 2.0:
            raise InputError(
                f"{file}: the median |a| is {norm_g:.4g} g in unit {rec.unit!r}, far from 1 g "
                "for a sensor mostly at rest: give the file's real unit (--unit g|mps2|counts "
                "or its '# unit:' line)"
            )
    try:
        cal, sections = _calibrate(
            file,
            rec,
            method,
            gravity=gravity,
            sections_path=sections_path,
            init_static_s=init_static_s,
            threshold_factor=threshold_factor,
            auto=auto,
            window_s=window_s,
            min_static_s=min_static_s,
            rate_hz=rate_hz,
            parameters=parameters,
            loss=loss,
            temperature_degree=temperature_degree,
        )
    except InputError as exc:
        raise _named(exc, *((file, sections_path) if sections_path else (file,))) from None
    _report(cal, rec, method, sections, (file, sections_path), out_path, as_json, force)


#: Durations and rates beyond these are typos (a day at rest, a 1 MHz logger).
_MAX_SECONDS = 86_400.0
_MAX_RATE_HZ = 1e6
_MAX_TEMPERATURE_DEGREE = 5


def _check_options(
    *,
    threshold_factor: float,
    init_static_s: float,
    window_s: float,
    min_static_s: float,
    rate_hz: float | None,
    gravity: float | None,
    temperature_degree: int,
) -> None:
    """Refuse option values no recording can have (NaN, inf, <= 0, absurd sizes)."""

    def finite_in(name: str, value: float, lo: float, hi: float, *, lo_open: bool) -> None:
        ok = math.isfinite(value) and (value > lo if lo_open else value >= lo) and value <= hi
        if not ok:
            bound = f"> {lo:g}" if lo_open else f">= {lo:g}"
            raise InputError(f"{name} must be a number {bound} and <= {hi:g}, got {value!r}")

    finite_in("--threshold", threshold_factor, 0.0, 1e6, lo_open=True)
    finite_in("--init-static", init_static_s, 0.0, _MAX_SECONDS, lo_open=True)
    finite_in("--window", window_s, 0.0, _MAX_SECONDS, lo_open=True)
    finite_in("--min-static", min_static_s, 0.0, _MAX_SECONDS, lo_open=False)
    if rate_hz is not None:
        finite_in("--rate", rate_hz, 0.0, _MAX_RATE_HZ, lo_open=True)
    if gravity is not None and not math.isfinite(gravity):
        raise InputError(f"--gravity must be a finite number, got {gravity!r}")
    if not 0 <= temperature_degree <= _MAX_TEMPERATURE_DEGREE:
        raise InputError(
            f"--temperature-degree must be 0 to {_MAX_TEMPERATURE_DEGREE}, got {temperature_degree}"
        )


def _calibrate(
    file: str,
    rec: Recording,
    method: str,
    *,
    gravity: float | None,
    sections_path: str | None,
    init_static_s: float,
    threshold_factor: float,
    auto: bool,
    window_s: float,
    min_static_s: float,
    rate_hz: float | None,
    parameters: str,
    loss: str,
    temperature_degree: int,
) -> tuple[CalibrationResult, dict[str, tuple[int, int]]]:
    sections: dict[str, tuple[int, int]] = {}
    _check_gravity(gravity, rec.unit)
    if method == "turntable":
        if rec.ref_pitch_deg is None or rec.ref_roll_deg is None:
            raise InputError(
                f"{file}: the turntable method needs columns ref_pitch_deg and ref_roll_deg"
            )
        rec = _drop_ref_mismatch(rec, file)
        assert rec.ref_pitch_deg is not None and rec.ref_roll_deg is not None
        from ..calibration import calibrate_turntable

        cal = calibrate_turntable(  # with a temperature model: held whole (max_rows_in_memory)
            rec.accel,
            np.radians(rec.ref_pitch_deg),
            np.radians(rec.ref_roll_deg),
            unit=rec.unit,
            gravity=gravity,
            temperature_c=rec.temperature_c,
            temperature_degree=temperature_degree,
        )
    elif method == "six-position":
        if sections_path:
            sections = read_sections(sections_path)
            for name, (_start, end) in sections.items():
                if end > rec.n:
                    raise InputError(
                        f"sections {sections_path}: {name} ends at sample {end} but {file} "
                        f"has {rec.n} usable samples (end is exclusive): fix the sections"
                    )
        else:
            sections = detect_six_positions(
                rec.accel,
                rate_hz=sample_rate_hz(rec, rate_hz),
                init_static_s=init_static_s,
                window_s=window_s,
                threshold_factor=threshold_factor,
                min_duration_s=min_static_s,
            )
        cal = calibrate_six_position(rec.accel, sections, unit=rec.unit, gravity=gravity)
    else:
        rate = sample_rate_hz(rec, rate_hz)
        if auto and parameters == "9":
            cal, st, threshold_factor = calibrate_multi_position_search(
                rec.accel,
                rate_hz=rate,
                init_static_s=init_static_s,
                unit=rec.unit,
                window_s=window_s,
                min_duration_s=min_static_s,
                gravity=gravity,
                loss=loss,
            )
            click.echo(
                f"inclino: threshold factor {threshold_factor:g} gave the smallest residual",
                err=True,
            )
        st = detect_static(
            rec.accel,
            rate_hz=rate,
            init_static_s=init_static_s,
            window_s=window_s,
            threshold_factor=threshold_factor,
            min_duration_s=min_static_s,
        )
        reference = None
        if parameters == "12":
            if rec.ref_pitch_deg is None or rec.ref_roll_deg is None:
                raise InputError(
                    f"{file}: --parameters 12 needs columns ref_pitch_deg and ref_roll_deg "
                    "(|M (a - b)| = g cannot see a rotation of M); use --parameters 9"
                )
            mid = (st.starts + st.ends) // 2
            g_out = default_gravity(default_unit_out(rec.unit)) if gravity is None else gravity
            reference = reference_accel(
                np.radians(rec.ref_pitch_deg[mid]), np.radians(rec.ref_roll_deg[mid]), g_out
            )
        if not (auto and parameters == "9"):
            cal = calibrate_multi_position(
                st,
                unit=rec.unit,
                gravity=gravity,
                parameters=int(parameters),
                reference=reference,
                loss=loss,
            )
        sections = {f"#{k}": (int(s), int(e)) for k, (s, e) in enumerate(zip(st.starts, st.ends))}
    return cal, sections


def _report(
    cal: CalibrationResult,
    rec: Recording | None,
    method: str,
    sections: dict[str, tuple[int, int]],
    inputs: tuple[str, str | None],
    out_path: str | None,
    as_json: bool,
    force: bool,
) -> None:
    file = inputs[0]
    rows = _norm_rows(cal, rec, sections) if rec is not None and method != "turntable" else []
    if out_path:
        write_text_atomic(out_path, cal.to_json() + "\n", force=force, inputs=inputs)
    for w in cal.warnings:
        click.echo(f"inclino: warning: {w}", err=True)
    if as_json:
        data = cal.to_dict()
        data["sections"] = rows
        data["source"] = str(file)
        click.echo(dumps(data))
    else:
        _print_result(cal, rows if method == "six-position" else [])
        if method == "multi-position" and rows:
            before = np.array([r["norm_before"] for r in rows])
            after = np.array([r["norm_after"] for r in rows])
            click.echo(
                f"|a| over {len(rows)} static intervals: spread (max - min) "
                f"{np.ptp(before):.5f} {cal.unit_in} before, {np.ptp(after):.5f} "
                f"{cal.unit_out} after"
            )
        if out_path:
            click.echo(f"wrote {out_path}")


@click.command("compensate")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "--calibration",
    "cal_path",
    type=click.Path(dir_okay=False),
    required=True,
    help="Calibration JSON written by inclino calibrate --out.",
)
@click.option(
    "--out",
    "out_path",
    type=click.Path(dir_okay=False),
    required=True,
    help="Compensated recording (CSV or .parquet), in the calibration's output unit.",
)
@recording_options(rate=False)
@click.option("--force", is_flag=True, help="Replace --out if it exists.")
@click.option("--json", "as_json", is_flag=True, help="Print a summary as JSON.")
def compensate_command(
    file: str,
    cal_path: str,
    out_path: str,
    reading: RecordingArgs,
    force: bool,
    as_json: bool,
) -> None:
    """Apply a calibration to a recording: a_cal = M (a_raw - b).

    The data's unit is the file's, else the calibration's unit_in; the time, the
    temperature and the file's other columns are kept (a time column named time,
    timestamp or time_s is written as t). Streamed chunk by chunk (memory does not grow
    with the file); the medians of |a| are those of :class:`_Median` (exact up to one
    chunk, else to 2e-6 relative).
    """
    check_output(out_path, force=force, inputs=(file, cal_path))  # before any work
    cal = CalibrationResult.load(cal_path)
    unit_out: Unit = "mps2" if cal.unit_out == "mps2" else "g"
    stream = _Stream(file, reading, check_unit=False, calibration=cal, keep_extra=True)
    before, after = _Median(), _Median()
    n = 0
    unit_in = ""
    writer: RecordingWriter | None = None
    try:
        for chunk in stream:
            try:
                out = cal.apply_recording(chunk)
            except InputError as exc:
                raise _named(exc, file, cal_path) from None
            comp = replace(
                chunk,
                accel=out,
                unit=unit_out,
                counts_per_g=None,
                zero_g_counts=None,
                gravity_mps2=G_N_MPS2,
                metadata={},
            )
            cols = comp.columns()
            extra = {
                k: "float64"
                if v.dtype.kind == "f"
                else "int64"
                if v.dtype.kind in "iub"
                else "string"
                for k, v in comp.extra.items()
                if k not in cols
            }
            if writer is None:
                meta = {
                    # the sampling rate goes with the samples (the time column is kept too)
                    **{k: v for k, v in chunk.metadata.items() if k in RATE_METADATA_KEYS},
                    "compensated_with": Path(cal_path).name,
                    "calibration_method": cal.method,
                }
                writer = RecordingWriter(
                    out_path,
                    columns=tuple(cols),
                    unit=unit_out,
                    metadata=meta,
                    force=force,
                    inputs=(file, cal_path),
                    extra_columns=extra,
                )
                writer.open()
            writer.write({**cols, **{k: comp.extra[k] for k in extra}})
            before.add(np.linalg.norm(chunk.accel, axis=1))
            after.add(np.linalg.norm(out, axis=1))
            n += chunk.n
            unit_in = chunk.unit
        stream.notes()
        _check_compensated(after.value(), cal, file, cal_path)
    except BaseException:
        if writer is not None:
            writer.discard()
        raise
    assert writer is not None
    writer.close()
    summary = {
        "n_samples": n,
        "unit_in": unit_in,
        "unit_out": cal.unit_out,
        "median_norm_before": before.value(),
        "median_norm_after": after.value(),
        "out": str(out_path),
    }
    if as_json:
        click.echo(dumps(summary))
    else:
        click.echo(
            f"compensated {summary['n_samples']} samples ({unit_in} -> {cal.unit_out}); "
            f"median |a| {summary['median_norm_before']:.5f} -> "
            f"{summary['median_norm_after']:.5f}; wrote {out_path}"
        )
