"""Angles from data: pitch and roll of a recording, per sample or per window, with sigma.

:func:`iter_tilt` turns a recording (a file path, a :class:`~inclino.io.recording.Recording`,
its chunks, an ``(n, 3)`` array or a pandas DataFrame) into rows of pitch and roll, chunk by
chunk with bounded memory; :func:`tilt_recording` collects them (a :class:`TiltTable`, or a
pandas DataFrame with ``as_frame=True``); :class:`TiltSummary` gives rows, skipped rows by
reason and the mean and spread of each angle. The command ``inclino tilt`` is a thin layer
over them. docs/tilt.md has the long form.

Per window w of n samples (n = 1 without averaging), in g_n after the calibration:

    a_w = (1/n) sum a_k,   pitch, roll = tilt(a_w)   (the mean vector, not the mean angle)

and the standard deviation of each angle is the linear propagation (paper Eqs 9-10
generalised) of the covariance of a_w through the gradient of the formula at a_w:

    sigma_angle^2 = g^T (Sigma_noise(n) + Sigma_cal(a_w) + Sigma_temp) g,   g = d angle / d a

- Sigma_noise(n) = diag(s_i^2), the sensor's noise averaged over tau = n / f_s (the Allan
  variance of the model, IEEE 952 Annex C, one-sided density ND, flicker B, random walk K):

      s_i^2 = min(v_i, max(v_i / n, ND_i^2 / (2 tau))) + (0.664 B_i)^2 + K_i^2 tau / 3

  with v_i the variance of one reading (white noise over the sensor's bandwidth, plus the
  quantiser's LSB^2 / 12 when the noise dithers it): v_i / n when the samples are
  independent (bandwidth at or above f_s / 2), ND^2 / (2 tau) when the filter correlates
  them, one reading's v_i at n = 1;
- Sigma_cal(a_w) = J(a_w) C J(a_w)^T, the calibration's own parameter covariance C through
  its application Jacobian (:class:`~inclino.calibration.uncertainty.CalibratedAccelError`);
- Sigma_temp = diag(r_i^2), the residual of the calibration's temperature model, applied
  when the recording has temperature and the calibration a temperature model.

The noise part is the scatter of one window about the next (the Allan deviation of the
angle at tau); the calibration and temperature parts are systematic: they are the same for
every window of a record and do not show in its scatter.

Angles follow :mod:`inclino.tilt` (docs/conventions.md): pitch in [-90, 90] deg, roll in
(-180, 180] deg, positive pitch when x_b points up (a_x < 0), positive roll when y_b points
down (a_y > 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _kernels
from ._parallel import prefetch
from .calibration.result import CalibrationResult
from .calibration.uncertainty import CalibratedAccelError
from .errors import InputError
from .flags import TiltFlag
from .io.recording import Recording, SkipReport, iter_recording, sample_rate_hz
from .noise.averaging import AllanModel
from .sensor.model import SensorModel
from .tilt import PitchFormula, pitch_derivatives, roll_derivatives, tilt, wrap_angle
from .units import BIAS_INSTABILITY_FACTOR, G_N_MPS2

__all__ = [
    "TILT_COLUMNS",
    "TiltSummary",
    "TiltTable",
    "WindowNoise",
    "calibrated_chunk",
    "iter_tilt",
    "recording_chunks",
    "resolve_sensor",
    "tilt_recording",
    "time_windows",
    "window_angles",
]

#: The output columns, in order (``temperature_c`` follows when the input has it).
TILT_COLUMNS: tuple[str, ...] = (
    "t",
    "pitch_deg",
    "roll_deg",
    "pitch_sigma_deg",
    "roll_sigma_deg",
    "flags",
    "n_samples",
)

Array = NDArray[np.float64]


# --------------------------------------------------------------------------------------
# The noise of a window mean
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class WindowNoise:
    """Per-axis noise of the mean of n consecutive readings (module docstring).

    Parameters
    ----------
    sample_var_g2 : ndarray, shape (3,), g_n^2
        v: variance of one reading (white noise and quantisation).
    density_g_per_rthz : ndarray, shape (3,), g_n / sqrt(Hz), one-sided
        ND.
    bias_instability_g : ndarray, shape (3,), g_n
        B (the Allan floor is 0.664 B).
    random_walk_g_per_rts : ndarray, shape (3,), g_n / sqrt(s)
        K.
    """

    sample_var_g2: Array
    density_g_per_rthz: Array
    bias_instability_g: Array
    random_walk_g_per_rts: Array

    @classmethod
    def none(cls) -> WindowNoise:
        """No sensor model: zero noise (sigma is then the calibration's part alone)."""
        z = np.zeros(3)
        return cls(z, z, z, z)

    @classmethod
    def from_sensor(cls, model: SensorModel, rate_hz: float) -> WindowNoise:
        """The noise terms of a sensor model read at ``rate_hz``.

        v is the model's one-reading variance (white over its bandwidth, quantised); a
        model without a bandwidth (e.g. from ``inclino characterize``) is taken as sampled
        white noise, v = ND^2 f_s / 2, plus LSB^2 / 12 when it has an output scale.
        """
        allan = AllanModel.from_sensor(model) if _has_density(model) else None
        nd = np.zeros(3) if allan is None else allan.noise_density_g_per_rthz
        noise_only = model.only("noise", "quantization")
        noise_only = replace(noise_only, averaging_s=None)
        try:
            level = np.array([0.0, 0.0, 1.0])
            v = np.diag(noise_only.noise_covariance(level)).copy()
        except ValueError:  # a density without a bandwidth
            v = nd**2 * rate_hz / 2.0
            lsb = model.lsb_g
            if lsb is not None:
                v = v + lsb**2 / 12.0
        return cls(
            sample_var_g2=np.asarray(v, dtype=np.float64),
            density_g_per_rthz=np.asarray(nd, dtype=np.float64),
            bias_instability_g=np.asarray(model.bias_instability_g, dtype=np.float64),
            random_walk_g_per_rts=np.asarray(model.random_walk_g_per_rts, dtype=np.float64),
        )

    def variance_g2(self, n: ArrayLike, rate_hz: float) -> Array:
        """s_i^2 of the mean of ``n`` readings at ``rate_hz`` (module docstring), (m, 3)."""
        n_arr = np.asarray(n, dtype=np.float64).reshape(-1, 1)
        tau = n_arr / rate_hz
        v = self.sample_var_g2
        white = np.minimum(v, np.maximum(v / n_arr, self.density_g_per_rthz**2 / (2.0 * tau)))
        flicker = (BIAS_INSTABILITY_FACTOR * self.bias_instability_g) ** 2
        walk = self.random_walk_g_per_rts**2 * tau / 3.0
        out: Array = white + flicker + walk
        return out


def _has_density(model: SensorModel) -> bool:
    try:
        model.white_noise_density_g_per_rthz()
    except ValueError:
        return model.noise_density_g_per_rthz is not None
    return True


def resolve_sensor(sensor: SensorModel | str | Path, rate_hz: float) -> SensorModel:
    """A sensor model from an object, a ``.toml`` model file or a catalog part's name.

    A catalog part is taken at the bandwidth ``rate_hz / 2`` (a digital part's output
    filter at that output data rate), clipped into what the part offers; a model file is
    used as written.
    """
    if isinstance(sensor, SensorModel):
        return sensor
    from .sensor import load_sensor

    p = Path(sensor)
    if str(sensor).lower().endswith(".toml") or p.is_file():
        return load_sensor(p)
    return load_sensor(str(sensor), bandwidth_hz=rate_hz / 2.0)


# --------------------------------------------------------------------------------------
# Output rows
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TiltTable:
    """Rows of angles (one chunk of :func:`iter_tilt`, or all of them).

    Attributes
    ----------
    t : ndarray, shape (m,), s
        Mean time of the window's samples (the file's time column, else index / rate).
    pitch_deg, roll_deg : ndarray, shape (m,), deg
        Angles of the window's mean vector (NaN where a flag says why).
    pitch_sigma_deg, roll_sigma_deg : ndarray, shape (m,), deg
        Their standard deviation (module docstring); NaN where the angle is.
    flags : ndarray of uint8, shape (m,)
        :class:`~inclino.flags.TiltFlag` bits of the window's mean vector, plus
        ``SATURATED`` when one of its samples reached the sensor's full scale.
    n_samples : ndarray of int64, shape (m,)
        Samples averaged.
    temperature_c : ndarray, shape (m,), deg C, or None
        Mean temperature of the window, when the input has it.
    skipped : SkipReport
        Input rows not used, by reason (this chunk's, or the whole input's).
    samples_read : int
        Input samples consumed by this chunk (used or not).
    pitch_noise_sigma_deg, roll_noise_sigma_deg : ndarray, shape (m,), deg, or None
        The noise part of the sigma alone (what the scatter of windows shows); not an
        output column.
    notes : tuple of str
        What the sigma leaves out (on the first chunk that has rows).
    """

    t: Array
    pitch_deg: Array
    roll_deg: Array
    pitch_sigma_deg: Array
    roll_sigma_deg: Array
    flags: NDArray[np.uint8]
    n_samples: NDArray[np.int64]
    temperature_c: Array | None = None
    skipped: SkipReport = field(default_factory=SkipReport)
    samples_read: int = 0
    pitch_noise_sigma_deg: Array | None = None
    roll_noise_sigma_deg: Array | None = None
    notes: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def columns(self) -> dict[str, NDArray[Any]]:
        """The output columns by name, in order (``TILT_COLUMNS`` [+ ``temperature_c``])."""
        out: dict[str, NDArray[Any]] = {c: getattr(self, c) for c in TILT_COLUMNS}
        if self.temperature_c is not None:
            out["temperature_c"] = self.temperature_c
        return out

    def to_pandas(self) -> Any:
        """A pandas DataFrame of :meth:`columns` (pandas must be installed)."""
        import pandas as pd  # type: ignore[import-untyped,unused-ignore]

        return pd.DataFrame(self.columns())

    @staticmethod
    def concatenate(parts: Sequence[TiltTable]) -> TiltTable:
        """One table from consecutive chunks."""
        if not parts:
            return _empty_table(False)
        skipped = SkipReport()
        for p in parts:
            skipped = skipped.merge(p.skipped)
        temp = None
        full = [p for p in parts if len(p)]
        if full and all(p.temperature_c is not None for p in full):
            temp = np.concatenate([p.temperature_c for p in full if p.temperature_c is not None])
        noise: dict[str, Array | None] = {}
        for c in ("pitch_noise_sigma_deg", "roll_noise_sigma_deg"):
            vals = [getattr(p, c) for p in full]
            noise[c] = np.concatenate(vals) if full and all(v is not None for v in vals) else None
        return TiltTable(
            **{c: np.concatenate([getattr(p, c) for p in parts]) for c in TILT_COLUMNS},
            temperature_c=temp,
            skipped=skipped,
            samples_read=sum(p.samples_read for p in parts),
            notes=tuple(dict.fromkeys(n for p in parts for n in p.notes)),
            pitch_noise_sigma_deg=noise["pitch_noise_sigma_deg"],
            roll_noise_sigma_deg=noise["roll_noise_sigma_deg"],
        )


def _empty_table(with_temp: bool, skipped: SkipReport | None = None, read: int = 0) -> TiltTable:
    z = np.zeros(0)
    return TiltTable(
        t=z,
        pitch_deg=z,
        roll_deg=z,
        pitch_sigma_deg=z,
        roll_sigma_deg=z,
        flags=np.zeros(0, dtype=np.uint8),
        n_samples=np.zeros(0, dtype=np.int64),
        temperature_c=z if with_temp else None,
        skipped=skipped or SkipReport(),
        samples_read=read,
    )


class TiltSummary:
    """Running summary of :func:`iter_tilt` rows: count, skipped rows, mean and spread.

    ``add`` each :class:`TiltTable`; :meth:`to_dict` gives ``rows``, ``samples_used``,
    ``samples_read``, ``skipped`` (by reason), ``notes`` (what the sigma leaves out), and
    per angle its ``mean_deg``, ``std_deg`` (the spread of the rows), ``mean_sigma_deg``
    (the mean reported sigma), ``mean_noise_sigma_deg`` (its noise part, which the
    scatter of windows shows) and the rows with a finite angle; roll's mean and spread are taken on the circle (about the first
    row), so a record about 180 deg does not average to 0.
    """

    def __init__(self) -> None:
        self.rows = 0
        self.samples_used = 0
        self.samples_read = 0
        self.skipped = SkipReport()
        self.flagged = 0
        self._ref: float | None = None
        self._acc = {k: np.zeros(5) for k in ("pitch", "roll")}  # n, sum, sum sq, sigmas
        self.notes: list[str] = []

    def add(self, table: TiltTable) -> None:
        """Fold one chunk of rows in."""
        self.rows += len(table)
        self.samples_used += int(table.n_samples.sum())
        self.samples_read += table.samples_read
        self.skipped = self.skipped.merge(table.skipped)
        self.notes += [n for n in table.notes if n not in self.notes]
        self.flagged += int(np.count_nonzero(table.flags))
        for name, values, sigma, noise in (
            ("pitch", table.pitch_deg, table.pitch_sigma_deg, table.pitch_noise_sigma_deg),
            ("roll", table.roll_deg, table.roll_sigma_deg, table.roll_noise_sigma_deg),
        ):
            ok = np.isfinite(values)
            if not ok.any():
                continue
            v = values[ok]
            if name == "roll":
                if self._ref is None:
                    self._ref = float(v[0])
                v = np.rad2deg(wrap_angle(np.deg2rad(v - self._ref)))
            acc = self._acc[name]
            noise_sum = np.nansum(noise[ok]) if noise is not None else np.nan
            acc += (v.size, v.sum(), (v * v).sum(), np.nansum(sigma[ok]), noise_sum)

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "rows": self.rows,
            "samples_read": self.samples_read,
            "samples_used": self.samples_used,
            "rows_flagged": self.flagged,
            "skipped": self.skipped.to_dict(),
            "notes": list(self.notes),
        }
        for name in ("pitch", "roll"):
            n, s, s2, ss, sn = (float(x) for x in self._acc[name])
            mean = s / n if n else float("nan")
            var = max(s2 / n - mean * mean, 0.0) * n / (n - 1) if n > 1 else float("nan")
            if name == "roll" and n and self._ref is not None:
                mean = float(np.rad2deg(wrap_angle(np.deg2rad(mean + self._ref))))
            out[name] = {
                "rows": int(n),
                "mean_deg": mean,
                "std_deg": math.sqrt(var) if var == var else float("nan"),
                "mean_sigma_deg": ss / n if n else float("nan"),
                "mean_noise_sigma_deg": sn / n if n else float("nan"),
            }
        return out


# --------------------------------------------------------------------------------------
# The stream
# --------------------------------------------------------------------------------------


@dataclass
class _Carry:
    """The open window at the end of a chunk, as sums (bounded memory for any window)."""

    label: int
    n: int
    sum_a: Array
    sum_t: float
    sum_temp: float
    saturated: bool


def _arrays_recording(
    accel: ArrayLike,
    t: ArrayLike | None,
    temperature_c: ArrayLike | None,
    unit: str | None,
) -> Recording:
    a = np.asarray(accel, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"readings must have shape (n, 3), got {a.shape}")
    n = a.shape[0]

    def col(x: ArrayLike | None, name: str) -> Array | None:
        if x is None:
            return None
        v = np.asarray(x, dtype=np.float64).reshape(-1)
        if v.shape != (n,):
            raise InputError(f"{name} must have {n} values, got {v.shape[0]}")
        return v

    u = unit or "g"
    return Recording(
        accel=a,
        unit=u,  # type: ignore[arg-type]
        row=np.arange(1, n + 1, dtype=np.int64),
        counts_per_g=1.0 if u == "counts" else None,
        zero_g_counts=np.zeros(3) if u == "counts" else None,
        t=col(t, "t"),
        temperature_c=col(temperature_c, "temperature_c"),
        source="readings",
        unit_source="argument" if unit else "default",
    )


def _frame_recording(frame: Any, unit: str | None) -> Recording:
    names = list(frame.columns)
    missing = [c for c in ("ax", "ay", "az") if c not in names]
    if missing:
        raise InputError(f"the DataFrame lacks column(s) {', '.join(missing)}")
    t_name = next((c for c in ("t", "time", "timestamp", "time_s") if c in names), None)
    return _arrays_recording(
        frame[["ax", "ay", "az"]].to_numpy(dtype=np.float64),
        None if t_name is None else frame[t_name].to_numpy(dtype=np.float64),
        frame["temperature_c"].to_numpy(dtype=np.float64) if "temperature_c" in names else None,
        unit,
    )


def recording_chunks(
    source: Any,
    *,
    calibration: CalibrationResult | None,
    unit: str | None,
    t: ArrayLike | None,
    temperature_c: ArrayLike | None,
    read_options: Mapping[str, Any],
) -> Iterator[Recording]:
    if isinstance(source, str | Path):
        opts = dict(read_options)
        if unit is not None:
            opts.setdefault("unit", unit)
        if calibration is not None:
            opts.setdefault("check_unit", False)  # checked after the calibration instead
            from .io.recording import recording_metadata

            meta_unit = recording_metadata(source).get("unit")
            if opts.get("unit") is None and meta_unit is None:
                opts["unit"] = calibration.unit_in  # the calibration says what it reads
            if (opts.get("unit") or meta_unit) == "counts" and opts.get("counts_per_g") is None:
                if "counts_per_g" not in recording_metadata(source):
                    opts["counts_per_g"] = 1.0  # the calibration carries the scale
        yield from iter_recording(source, **opts)
        return
    if isinstance(source, Recording):
        yield source
        return
    if hasattr(source, "columns") and hasattr(source, "to_numpy"):
        yield _frame_recording(source, unit or (calibration.unit_in if calibration else None))
        return
    if isinstance(source, np.ndarray) or (
        isinstance(source, list | tuple) and source and not isinstance(source[0], Recording)
    ):
        yield _arrays_recording(
            source, t, temperature_c, unit or (calibration.unit_in if calibration else None)
        )
        return
    if isinstance(source, Iterable):
        for chunk in source:
            if not isinstance(chunk, Recording):
                raise InputError(f"expected Recording chunks, got {type(chunk).__name__}")
            yield chunk
        return
    raise InputError(f"cannot read angles from a {type(source).__name__}")


def iter_tilt(
    source: str | Path | Recording | Iterable[Recording] | ArrayLike | Any,
    *,
    calibration: CalibrationResult | str | Path | None = None,
    sensor: SensorModel | str | Path | None = None,
    average_s: float | None = None,
    average_samples: int | None = None,
    rate_hz: float | None = None,
    formula: PitchFormula = "atan2",
    unit: str | None = None,
    t: ArrayLike | None = None,
    temperature_c: ArrayLike | None = None,
    temperature_residual_g: ArrayLike = 0.0,
    read_options: Mapping[str, Any] | None = None,
    progress: Callable[[int], None] | None = None,
) -> Iterator[TiltTable]:
    """Pitch and roll with their sigma, chunk by chunk (module docstring for the equations).

    Parameters
    ----------
    source : path, Recording, iterable of Recording, array_like (n, 3) or DataFrame
        A recording file (CSV or Parquet, read in chunks by
        :func:`~inclino.io.recording.iter_recording`), its chunks, or readings in ``unit``
        (a DataFrame: columns ``ax, ay, az`` [, ``t``] [, ``temperature_c``]).
    calibration : CalibrationResult, path or None
        Applied first, a_cal = D(T) M (a_raw - b(T)); the readings must be in its
        ``unit_in`` (a file without a unit is read in it); its temperature model is used
        when the data have ``temperature_c``.
    sensor : SensorModel, path, part name or None
        The noise model behind the sigma (:func:`resolve_sensor`); None: no noise term.
    average_s : float or None, s
        Windows of this duration (by the time column, else by index / rate).
    average_samples : int or None
        Windows of this many samples (exclusive with ``average_s``). Neither: one row per
        sample.
    rate_hz : float or None, Hz
        Overrides :func:`~inclino.io.recording.sample_rate_hz` (metadata, else the time
        column).
    formula : {"atan2", "asin"}
        Pitch formula (:func:`inclino.tilt.tilt`); roll is atan2.
    unit : {"g", "mps2", "counts"} or None
        Unit of the readings (default: the file's, else the calibration's unit_in, else g).
    t, temperature_c : array_like (n,) or None
        Time (s) and temperature (deg C) of array readings.
    temperature_residual_g : float or array_like (3,), g_n
        r: standard deviation of the temperature model's residual per axis.
    read_options : mapping or None
        Further keyword options of :func:`~inclino.io.recording.iter_recording`
        (``accel_columns``, ``time_column``, ``header``, ``counts_per_g`` ...).
    progress : callable or None
        Called after each chunk with the number of input samples read so far.

    Yields
    ------
    TiltTable
        The rows completed by each chunk (a window open at a chunk's end is carried, as
        sums, into the next); the last one closes the final, possibly shorter, window.

    Raises
    ------
    InputError
        Unreadable input, a calibration for another unit, data that are not in the
        calibration's unit (median |a_cal| far from 1 g), bad options, no usable sample
        (at the end: the message says why).
    """
    _check_options(formula, average_s, average_samples)
    cal = (
        CalibrationResult.load(calibration) if isinstance(calibration, str | Path) else calibration
    )
    temp_res = np.broadcast_to(np.asarray(temperature_residual_g, dtype=np.float64), (3,))
    if not np.all(np.isfinite(temp_res) & (temp_res >= 0)):
        raise InputError("the temperature residual must be finite and >= 0 g")
    to_g, gravity_g = _calibration_scale(cal)
    cal_error = None if cal is None else CalibratedAccelError(cal)

    state: dict[str, Any] = {"carry": None, "index": 0, "read": 0, "checked": False}
    rate: float | None = None
    noise = WindowNoise.none()
    range_g: float | None = None
    have_temp: bool | None = None
    notes: tuple[str, ...] = ()

    def angles(rec: Recording | None, a_g: Array | None, keep: Any) -> TiltTable:
        """The rows of the windows this chunk completes (None: the end, the open one)."""
        assert rate is not None
        rows = _windows(
            rec, a_g, keep, state=state, rate=rate, average_s=average_s,
            average_samples=average_samples, range_g=range_g, have_temp=bool(have_temp),
            final=rec is None,
        )  # fmt: skip
        return window_angles(
            rows, noise, rate, cal_error, cal, temp_res, formula, gravity_g, have_temp
        )

    chunks = recording_chunks(
        source,
        calibration=cal,
        unit=unit,
        t=t,
        temperature_c=temperature_c,
        read_options=read_options or {},
    )
    skipped_all = SkipReport()
    source_name = ""
    state["used"] = 0
    for rec in prefetch(chunks):  # the next chunk is read while this one is computed
        source_name = rec.source
        skipped_all = skipped_all.merge(rec.skipped)
        if rate is None and rec.n == 0:  # nothing usable yet: only its skipped rows
            state["read"] += rec.skipped.total
            yield _empty_table(False, rec.skipped, rec.skipped.total)
            continue
        if rate is None:  # the first chunk with samples: its rate, the noise, the notes
            rate, noise, range_g, have_temp, notes = _stream_setup(
                rec, rate_hz, sensor, cal, temp_res
            )
        a_g, keep, fill = calibrated_chunk(rec, cal, to_g, state)
        skipped = rec.skipped
        if fill:
            fill_report = SkipReport({"fill_zero": fill[0]}, {"fill_zero": fill[1]})
            skipped = skipped.merge(fill_report)
            skipped_all = skipped_all.merge(fill_report)
        state["used"] += rec.n - (fill[0] if fill else 0)
        n_in = rec.n + rec.skipped.total
        state["read"] += n_in
        table = angles(rec, a_g, keep)
        yield replace(table, skipped=skipped, samples_read=n_in, notes=notes)
        notes = ()
        if progress is not None:
            progress(int(state["read"]))
    if rate is None or state["used"] == 0:  # as read_recording: no result on nothing
        why = skipped_all.describe() if skipped_all else "no data rows"
        raise InputError(f"{source_name or 'the input'}: no usable samples ({why})")
    yield angles(None, None, None)


def _stream_setup(
    rec: Recording,
    rate_hz: float | None,
    sensor: SensorModel | str | Path | None,
    cal: CalibrationResult | None,
    temp_res: Array,
) -> tuple[float, WindowNoise, float | None, bool, tuple[str, ...]]:
    """From the first chunk with samples: the rate (Hz), the window noise model, the
    full scale (g_n, None: unknown), whether there is a temperature column, and the notes
    on what the sigma leaves out."""
    rate = sample_rate_hz(rec, rate_hz)
    model = None if sensor is None else resolve_sensor(sensor, rate)
    noise = WindowNoise.none() if model is None else WindowNoise.from_sensor(model, rate)
    have_temp = rec.temperature_c is not None
    notes = _notes(model, noise, cal, have_temp, temp_res)
    return rate, noise, None if model is None else model.range_g, have_temp, notes


def _check_options(formula: str, average_s: float | None, average_samples: int | None) -> None:
    """InputError for a pitch formula or an averaging that :func:`iter_tilt` cannot use."""
    if formula not in ("atan2", "asin"):
        raise InputError(f"unknown pitch formula {formula!r}; use 'atan2' or 'asin'")
    if average_s is not None and average_samples is not None:
        raise InputError("give --average SECONDS or --average-samples N, not both")
    if average_s is not None and not (math.isfinite(average_s) and average_s > 0):
        raise InputError(f"--average must be a duration > 0 s, got {average_s!r}")
    if average_samples is not None and not (
        isinstance(average_samples, int | np.integer) and average_samples >= 1
    ):
        raise InputError(f"--average-samples must be an integer >= 1, got {average_samples!r}")


def _calibration_scale(cal: CalibrationResult | None) -> tuple[float, float]:
    """(to_g, gravity_g): the factor from the calibration's ``unit_out`` to g_n, and its
    gravity in g_n (1, 1 without a calibration)."""
    if cal is None:
        return 1.0, 1.0
    to_g = 1.0 / G_N_MPS2 if cal.unit_out == "mps2" else 1.0
    return to_g, cal.gravity_out * to_g


def _notes(
    model: SensorModel | None,
    noise: WindowNoise,
    cal: CalibrationResult | None,
    have_temp: bool,
    temp_res: Array,
) -> tuple[str, ...]:
    """What the sigma leaves out, in words."""
    out = []
    if model is None:
        out.append("no sensor model (--sensor): the sigma has no noise term")
    elif not (np.any(noise.sample_var_g2 > 0) or _slow(noise)):
        out.append(f"sensor {model.name!r} has no noise figure: the sigma has no noise term")
    if cal is None:
        worst = 0.0 if model is None else float(np.max(np.abs(model.bias_g)))
        bias = f" (this model: up to {worst * 1e3:g} mg)" if worst > 0 else ""
        out.append(
            "no calibration (--calibration): the sigma leaves out the sensor's bias, scale "
            f"and misalignment{bias}"
        )
    elif cal.temperature is not None and have_temp and not np.any(temp_res):
        out.append("the temperature model's residual is taken as 0 (--temperature-residual)")
    elif cal.temperature is None and have_temp:
        out.append(
            "the calibration has no temperature model: drift with temperature is not in the sigma"
        )
    return tuple(out)


def calibrated_chunk(
    rec: Recording, cal: CalibrationResult | None, to_g: float, state: dict[str, Any]
) -> tuple[Array, NDArray[np.bool_] | None, tuple[int, str] | None]:
    """The chunk's readings in g_n after the calibration; the rows kept (None: all); the
    fill-value rows (0, 0, 0) dropped, counted with the first's line."""
    fill = None
    keep = None
    if rec.n and (rec.accel == 0.0).any():  # a flat test first: row tests are slower
        acc = rec.accel
        zero = (acc[:, 0] == 0.0) & (acc[:, 1] == 0.0) & (acc[:, 2] == 0.0)
        if zero.any():
            keep = ~zero
            i = int(np.argmax(zero))
            fill = (int(zero.sum()), f"row {int(rec.row[i])}: 0, 0, 0 (a fill value)")
    if cal is None:
        a = rec.accel if rec.unit == "g" else rec.accel_g()  # read only below
    else:
        temp = rec.temperature_c if cal.temperature is not None else None
        try:
            a = cal.apply(rec.accel, unit=str(rec.unit), temperature_c=temp)
        except InputError as exc:
            raise InputError(f"{rec.source}: {exc}") from None
        if to_g != 1.0:
            a *= to_g
        if not state["checked"] and rec.n:
            norms = np.linalg.norm(a if keep is None else a[keep], axis=1)
            norm = float(np.median(norms)) if norms.size else 1.0
            gravity_g = cal.gravity_out * to_g
            if not 0.5 * gravity_g <= norm <= 2.0 * gravity_g:
                raise InputError(
                    f"{rec.source}: calibrated, the median |a| is {norm:.4g} g, not about "
                    f"{gravity_g:g} g: the data are not in the calibration's unit_in "
                    f"{cal.unit_in!r} (check --unit and the file's metadata)"
                )
            state["checked"] = True
    return a, keep, fill


def _windows(
    rec: Recording | None,
    a_g: Array | None,
    keep: NDArray[np.bool_] | None,
    *,
    state: dict[str, Any],
    rate: float,
    average_s: float | None,
    average_samples: int | None,
    range_g: float | None,
    have_temp: bool,
    final: bool,
) -> dict[str, Any]:
    """Sums of the windows this chunk completes: ``n, sum_a, sum_t, sum_temp, saturated``."""
    carry: _Carry | None = state["carry"]
    if rec is None or a_g is None:  # the end: close the open window
        state["carry"] = None
        return _sums_empty() if carry is None else _carry_sums(carry)
    a_g, t, temp, index = _kept_columns(rec, a_g, keep, state, rate, average_samples, have_temp)
    n = a_g.shape[0]
    sat = None
    limit = None if range_g is None else range_g * (1.0 - 1e-9)
    if limit is not None and n and max(a_g.max(), -a_g.min()) >= limit:  # extremes first
        sat = (np.abs(a_g) >= limit).any(axis=1)
    if n == 0:
        return _sums_empty()
    if average_s is None and average_samples is None:  # one row per sample
        return {
            "n": np.ones(n, dtype=np.int64),
            "sum_a": a_g,
            "sum_t": t,
            "sum_temp": temp if temp is not None else np.zeros(n),
            "saturated": sat if sat is not None else np.zeros(n, dtype=bool),
        }
    if average_samples is not None:
        assert index is not None
        labels = index // int(average_samples)
        starts = np.flatnonzero(np.concatenate(([True], labels[1:] != labels[:-1])))
        seg_labels = labels[starts]
    else:
        assert average_s is not None
        if "t0" not in state:
            state["t0"] = float(t[0])
        starts, seg_labels = time_windows(t, state["t0"], average_s)
    counts = np.diff(np.append(starts, n))
    # per-window sums (the compiled kernel where built: np.add.reduceat's sums)
    sums = {
        "n": counts,
        "sum_a": _kernels.segment_sums(a_g, starts),
        "sum_t": _kernels.segment_sums(t, starts),
        "sum_temp": (
            _kernels.segment_sums(temp, starts) if temp is not None else np.zeros(starts.size)
        ),
        "saturated": (
            np.logical_or.reduceat(sat, starts) if sat is not None else np.zeros(starts.size, bool)
        ),
    }
    return _close_segments(sums, seg_labels, state)


def _carry_sums(carry: _Carry) -> dict[str, Any]:
    """The open window ``carry`` as one row of sums."""
    return {
        "n": np.array([carry.n]),
        "sum_a": carry.sum_a[None, :],
        "sum_t": np.array([carry.sum_t]),
        "sum_temp": np.array([carry.sum_temp]),
        "saturated": np.array([carry.saturated]),
    }


def _kept_columns(
    rec: Recording,
    a_g: Array,
    keep: NDArray[np.bool_] | None,
    state: dict[str, Any],
    rate: float,
    average_samples: int | None,
    have_temp: bool,
) -> tuple[Array, Array, Array | None, NDArray[np.int64] | None]:
    """The chunk's kept rows: readings (g_n), time (s; index / rate without a time column),
    temperature (None without) and the samples' running index (``average_samples`` only);
    advances the running index by the chunk's rows."""
    n_all = rec.n
    idx0 = int(state["index"])
    state["index"] = idx0 + n_all
    if rec.t is not None:
        t = rec.t
    else:
        t = (idx0 + np.arange(n_all, dtype=np.float64)) / rate
    temp = rec.temperature_c if have_temp and rec.temperature_c is not None else None
    index = idx0 + np.arange(n_all, dtype=np.int64) if average_samples is not None else None
    if keep is not None:
        a_g = a_g[keep]
        t = t[keep]
        temp = None if temp is None else temp[keep]
        index = None if index is None else index[keep]
    return a_g, t, temp, index


def _close_segments(
    sums: dict[str, Any], seg_labels: NDArray[np.int64], state: dict[str, Any]
) -> dict[str, Any]:
    """The windows of a chunk's segment sums that are complete: the carried window joins
    the first segment when they share its label (else it is complete and goes first), and
    the last segment stays open in ``state["carry"]`` (its window may go on in the next
    chunk)."""
    counts, sum_a, sum_t = sums["n"], sums["sum_a"], sums["sum_t"]
    sum_temp, saturated = sums["sum_temp"], sums["saturated"]
    carry: _Carry | None = state["carry"]
    prefix = None
    if carry is not None:
        if seg_labels[0] == carry.label:
            counts[0] += carry.n
            sum_a[0] += carry.sum_a
            sum_t[0] += carry.sum_t
            sum_temp[0] += carry.sum_temp
            saturated[0] |= carry.saturated
        else:
            prefix = carry
    state["carry"] = _Carry(
        int(seg_labels[-1]),
        int(counts[-1]),
        sum_a[-1].copy(),
        float(sum_t[-1]),
        float(sum_temp[-1]),
        bool(saturated[-1]),
    )
    out = {key: value[:-1] for key, value in sums.items()}
    if prefix is not None:
        out = {key: np.concatenate((_carry_sums(prefix)[key], out[key])) for key in out}
    return out


def time_windows(
    t_s: Array, t0_s: float, average_s: float
) -> tuple[NDArray[np.intp], NDArray[np.int64]]:
    """Where the windows of ``t_s`` start, and their index k: sample i is in window k when
    b_k <= t_i < b_(k+1), b_k = t0_s + k average_s (the same b_k in every chunk).

    Time that increases (the usual case): the starts are found by a binary search of the
    boundaries, O(windows log n), not a pass over every sample; otherwise each sample's
    window is looked up.
    """
    n = t_s.size
    mono = bool(np.all(t_s[1:] >= t_s[:-1]))
    lo, hi = (float(t_s[0]), float(t_s[-1])) if mono else (float(t_s.min()), float(t_s.max()))
    k_lo = math.floor((lo - t0_s) / average_s) - 1
    k_hi = math.floor((hi - t0_s) / average_s) + 1
    if k_hi - k_lo > 4 * n + 16:  # a gap of many empty windows: label every sample
        labels = np.floor((t_s - t0_s) / average_s).astype(np.int64)
        starts = np.flatnonzero(np.concatenate(([True], labels[1:] != labels[:-1])))
        return starts, labels[starts]
    b = t0_s + average_s * np.arange(k_lo, k_hi + 1, dtype=np.float64)
    if mono:
        pos = np.searchsorted(t_s, b, side="left")
        starts = np.unique(np.concatenate(([0], pos[(pos > 0) & (pos < n)])))
        seg = np.searchsorted(b, t_s[starts], side="right") - 1 + k_lo
        return starts, seg.astype(np.int64)
    labels = (np.searchsorted(b, t_s, side="right") - 1 + k_lo).astype(np.int64)
    starts = np.flatnonzero(np.concatenate(([True], labels[1:] != labels[:-1])))
    return starts, labels[starts]


def _sums_empty() -> dict[str, Any]:
    return {
        "n": np.zeros(0, dtype=np.int64),
        "sum_a": np.zeros((0, 3)),
        "sum_t": np.zeros(0),
        "sum_temp": np.zeros(0),
        "saturated": np.zeros(0, dtype=bool),
    }


def window_angles(
    rows: dict[str, Any],
    noise: WindowNoise,
    rate_hz: float,
    cal_error: CalibratedAccelError | None,
    cal: CalibrationResult | None,
    temperature_residual_g: Array,
    formula: PitchFormula,
    gravity_g: float,
    have_temp: bool | None,
) -> TiltTable:
    """Angles and sigma of window sums (module docstring)."""
    n = np.asarray(rows["n"], dtype=np.int64)
    m = n.size
    if m == 0:
        return _empty_table(bool(have_temp))
    nf = n.astype(np.float64)
    a = rows["sum_a"] / nf[:, None] if m and np.any(n != 1) else np.asarray(rows["sum_a"])
    res = tilt(a, pitch_formula=formula, gravity_g=gravity_g)
    flags = res.flags.astype(np.uint8)
    sat = np.asarray(rows["saturated"], dtype=bool)
    if sat.any():
        flags = flags | np.where(sat, np.uint8(TiltFlag.SATURATED), np.uint8(0))
    var = (
        noise.variance_g2(nf, rate_hz) if np.any(noise.sample_var_g2 > 0) or _slow(noise) else None
    )
    _, gp, _ = pitch_derivatives(a, formula=formula, gravity_g=gravity_g)
    _, gr, _ = roll_derivatives(a)
    var_p = np.zeros(m)
    var_r = np.zeros(m)
    if var is not None:
        var_p += np.einsum("ij,ij->i", gp * gp, var)
        var_r += np.einsum("ij,ij->i", gr * gr, var)
    with np.errstate(invalid="ignore"):
        noise_p = np.rad2deg(np.sqrt(var_p))
        noise_r = np.rad2deg(np.sqrt(var_r))
    if cal_error is not None and np.any(cal_error.calibration.parameter_covariance):
        c = cal_error.calibration_covariance(a)
        var_p += np.einsum("ni,nij,nj->n", gp, c, gp)
        var_r += np.einsum("ni,nij,nj->n", gr, c, gr)
    if (
        have_temp
        and cal is not None
        and cal.temperature is not None
        and np.any(temperature_residual_g)
    ):
        var_p += (gp * gp) @ temperature_residual_g**2
        var_r += (gr * gr) @ temperature_residual_g**2
    with np.errstate(invalid="ignore"):
        sp = np.rad2deg(np.sqrt(var_p))
        sr = np.rad2deg(np.sqrt(var_r))
    pitch_deg = res.pitch_deg + 0.0  # -0.0 (atan2 of -0) written as 0
    roll_deg = res.roll_deg + 0.0
    sp = np.where(np.isfinite(pitch_deg), sp, np.nan)
    sr = np.where(np.isfinite(roll_deg), sr, np.nan)
    return TiltTable(
        t=np.asarray(rows["sum_t"], dtype=np.float64) / nf,
        pitch_deg=np.asarray(pitch_deg, dtype=np.float64),
        roll_deg=np.asarray(roll_deg, dtype=np.float64),
        pitch_sigma_deg=sp,
        roll_sigma_deg=sr,
        flags=flags,
        n_samples=n,
        temperature_c=(np.asarray(rows["sum_temp"], dtype=np.float64) / nf) if have_temp else None,
        pitch_noise_sigma_deg=np.where(np.isfinite(pitch_deg), noise_p, np.nan),
        roll_noise_sigma_deg=np.where(np.isfinite(roll_deg), noise_r, np.nan),
    )


def _slow(noise: WindowNoise) -> bool:
    return bool(np.any(noise.bias_instability_g > 0) or np.any(noise.random_walk_g_per_rts > 0))


def tilt_recording(
    source: str | Path | Recording | Iterable[Recording] | ArrayLike | Any,
    *,
    as_frame: bool = False,
    **options: Any,
) -> Any:
    """All rows of :func:`iter_tilt` (same options) in one :class:`TiltTable`, or a pandas
    DataFrame with ``as_frame=True``.

    Examples
    --------
    >>> import numpy as np
    >>> from inclino.tilt import gravity_body
    >>> a = np.tile(gravity_body(np.deg2rad(10.0), np.deg2rad(-20.0)), (200, 1))
    >>> rows = tilt_recording(a, rate_hz=100.0, average_s=1.0)
    >>> np.round(rows.pitch_deg, 6).tolist(), np.round(rows.roll_deg, 6).tolist()
    ([10.0, 10.0], [-20.0, -20.0])
    >>> rows.n_samples.tolist()
    [100, 100]
    """
    table = TiltTable.concatenate(list(iter_tilt(source, **options)))
    return table.to_pandas() if as_frame else table
