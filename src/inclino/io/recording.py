"""Accelerometer recordings on disk: one documented format, CSV or Parquet, read in chunks.

The format (docs/data-format.md has the long form) is one row per sample:

``ax, ay, az``
    The specific force on each body axis, in the recording's unit (required).
``t``
    Time (s), optional.
``temperature_c``
    Sensor temperature (deg C), optional.
``position, ref_pitch_deg, ref_roll_deg``
    Turntable experiments: the position's integer index and the table's reference
    attitude (deg). Required by the experiment analysis, optional otherwise.

The unit of ``ax, ay, az`` is ``"g"`` (g_n), ``"mps2"`` (m/s^2) or ``"counts"`` (raw A/D
counts, with ``counts_per_g`` and ``zero_g_counts``). It is given by the file's metadata
(CSV: leading ``# key: value`` lines; Parquet: the schema's key-value metadata) or by the
caller; when both give it and they disagree, the reader refuses rather than guess.

Rows that cannot be used (wrong number of fields, a non-numeric or missing value, NaN, a
saturated axis, a reference angle out of range) are skipped and counted by reason in
:class:`SkipReport`, with the first line and column of each reason: never dropped in
silence. Problems that make the whole file unusable (a missing column, no usable row, a
unit that cannot be right) raise :class:`~inclino.errors.InputError` naming the file.

:func:`iter_recording` yields :class:`Recording` chunks of at most ``chunk_rows`` rows, so
a file larger than memory is processed with bounded memory; :func:`read_recording` reads
the whole file. :class:`RecordingWriter` writes the format in chunks, and
:func:`write_recording` writes a whole :class:`Recording`.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..units import G_N_MPS2

__all__ = [
    "ACCEL_COLUMNS",
    "EXPERIMENT_COLUMNS",
    "FORMAT_VERSION",
    "OPTIONAL_COLUMNS",
    "UNITS",
    "Recording",
    "RecordingWriter",
    "RATE_METADATA_KEYS",
    "SkipReport",
    "TIME_COLUMNS",
    "Unit",
    "iter_recording",
    "max_rows_in_memory",
    "read_recording",
    "recording_metadata",
    "sample_rate_hz",
    "write_recording",
]

Unit = Literal["g", "mps2", "counts"]
UNITS: tuple[Unit, ...] = ("g", "mps2", "counts")

#: Version of the on-disk format, written to the metadata as ``format_version``.
FORMAT_VERSION: str = "1"
#: The acceleration columns, always required.
ACCEL_COLUMNS: tuple[str, str, str] = ("ax", "ay", "az")
#: The columns a turntable experiment needs beyond ``ax, ay, az``.
EXPERIMENT_COLUMNS: tuple[str, str, str] = ("position", "ref_pitch_deg", "ref_roll_deg")
#: Columns read when present.
OPTIONAL_COLUMNS: tuple[str, ...] = ("t", "temperature_c") + EXPERIMENT_COLUMNS
_KNOWN_COLUMNS: tuple[str, ...] = OPTIONAL_COLUMNS + ACCEL_COLUMNS
#: Names recognised as the time column (s) when the file has no ``t``, in this order.
TIME_COLUMNS: tuple[str, ...] = ("t", "time", "timestamp", "time_s")
#: Metadata keys that give the sampling rate (Hz), in this order.
RATE_METADATA_KEYS: tuple[str, ...] = ("sample_rate_hz", "rate_hz", "odr_hz")

#: Types of the extra columns a writer takes, as pyarrow type names.
_EXTRA_TYPES: dict[str, str] = {"float64": "float64", "int64": "int64", "string": "string"}

#: Rows per chunk when streaming (about 60 bytes per row in memory per column set).
DEFAULT_CHUNK_ROWS: int = 1 << 16

#: Default of :func:`max_rows_in_memory`: 10 million rows (about 0.6 GB of columns).
MAX_ROWS_IN_MEMORY: int = 10_000_000


def max_rows_in_memory() -> int:
    """Rows a command that must hold a whole recording reads before it refuses the file
    (``read_recording(max_rows=...)``): the environment's ``INCLINO_MAX_ROWS``, else
    :data:`MAX_ROWS_IN_MEMORY`. Commands that stream (analyze, fit, turntable calibration,
    compensate, decode) have no such limit."""
    import os

    text = os.environ.get("INCLINO_MAX_ROWS", "").strip()
    if not text:
        return MAX_ROWS_IN_MEMORY
    if not text.isdigit() or not 0 < int(text) <= 10**12:
        raise InputError(f"INCLINO_MAX_ROWS must be a whole number of rows > 0, got {text[:30]!r}")
    return int(text)


#: Median |a| (in g_n) outside this range means the declared unit cannot be right for a
#: recording at rest.
PLAUSIBLE_NORM_G: tuple[float, float] = (0.5, 2.0)

#: Largest magnitude of a value kept: no accelerometer, A/D code (50 bits), time or
#: temperature reaches it; beyond it (or +-inf) the field is corrupted, and its square
#: would overflow the float64 arithmetic of the unit check and the fits.
MAX_ABS_VALUE: float = 1e15

#: Skip reasons, in the order they are reported.
SKIP_REASONS: tuple[str, ...] = (
    "malformed",
    "non_numeric",
    "missing",
    "position_not_integer",
    "out_of_range",
    "saturated",
    "ref_pitch_out_of_range",
    "ref_roll_out_of_range",
    "ref_mismatch",
    "angle_undefined",
    "too_few_samples",
    "fill_zero",
)
_REASON_TEXT: dict[str, str] = {
    "malformed": "with the wrong number of fields",
    "non_numeric": "with a non-numeric value",
    "missing": "with an empty or NaN value",
    "position_not_integer": "with a position that is not an integer",
    "out_of_range": "with an infinite value or one beyond 1e15 (a corrupted field)",
    "saturated": "with a saturated axis",
    "ref_pitch_out_of_range": "with ref_pitch_deg outside [-90, 90]",
    "ref_roll_out_of_range": "with ref_roll_deg outside [-360, 360]",
    "ref_mismatch": "whose reference angles differ from their position's first row",
    "angle_undefined": "whose pitch or roll is undefined (roll at pitch +/-90, |a| = 0)",
    "too_few_samples": "in positions with too few samples",
    "fill_zero": "reading exactly 0, 0, 0 (a logger's fill value, not a reading)",
}

_NUMBER_RE = r"^[+-]?(([0-9]+\.?[0-9]*)|(\.[0-9]+))([eE][+-]?[0-9]+)?$"
_SPECIAL_RE = r"^[+-]?(nan|inf|infinity)$"

Array = NDArray[np.float64]


# --------------------------------------------------------------------------------------
# Skipped rows
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SkipReport:
    """Rows skipped while reading, by reason.

    Attributes
    ----------
    counts : dict of str to int
        Rows skipped for each reason (keys from ``SKIP_REASONS``; a row is counted once,
        under its first reason).
    first : dict of str to str
        Where each reason first occurred, e.g. ``"line 7, column ay: 'abc'"``.
    """

    counts: Mapping[str, int] = field(default_factory=dict)
    first: Mapping[str, str] = field(default_factory=dict)

    @property
    def total(self) -> int:
        """Rows skipped in all."""
        return int(sum(self.counts.values()))

    def __bool__(self) -> bool:
        return self.total > 0

    def merge(self, other: SkipReport) -> SkipReport:
        """The report of this chunk followed by ``other``."""
        counts = dict(self.counts)
        first = dict(self.first)
        for reason, n in other.counts.items():
            counts[reason] = counts.get(reason, 0) + n
            if reason not in first and reason in other.first:
                first[reason] = other.first[reason]
        return SkipReport(counts=counts, first=first)

    def describe(self) -> str:
        """One line for people: ``"3 rows skipped: 2 with a non-numeric value (first:
        line 7, column ay: 'abc'); 1 ..."`` or ``"no rows skipped"``."""
        if not self:
            return "no rows skipped"
        parts = []
        for reason in sorted(self.counts, key=_reason_order):
            n = self.counts[reason]
            if n:
                where = self.first.get(reason)
                text = _REASON_TEXT.get(reason, reason)
                parts.append(f"{n} {text}" + (f" (first: {where})" if where else ""))
        total = self.total
        return f"{total} row{'s' if total != 1 else ''} skipped: " + "; ".join(parts)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``{"total": n, "counts": {...}, "first": {...}}``."""
        return {"total": self.total, "counts": dict(self.counts), "first": dict(self.first)}


def _reason_order(reason: str) -> int:
    return SKIP_REASONS.index(reason) if reason in SKIP_REASONS else len(SKIP_REASONS)


class _SkipCounter:
    """Mutable accumulator behind :class:`SkipReport` (private)."""

    def __init__(self) -> None:
        self.counts: dict[str, int] = {}
        self.first: dict[str, str] = {}

    def add(self, reason: str, n: int, where: str | None) -> None:
        if n <= 0:
            return
        self.counts[reason] = self.counts.get(reason, 0) + int(n)
        if where is not None and reason not in self.first:
            self.first[reason] = where

    def report(self) -> SkipReport:
        return SkipReport(counts=dict(self.counts), first=dict(self.first))


# --------------------------------------------------------------------------------------
# The recording
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Recording:
    """Samples of one recording (or of one chunk of it), column by column.

    Attributes
    ----------
    accel : ndarray, shape (n, 3), in ``unit``
        ``ax, ay, az`` as stored in the file (not converted); :meth:`accel_g` converts.
    unit : {"g", "mps2", "counts"}
    counts_per_g : float or None
        Counts per g_n (unit ``"counts"``).
    zero_g_counts : ndarray, shape (3,), or None
        Reading at 0 g on each axis, counts (unit ``"counts"``).
    gravity_mps2 : float
        m/s^2 per g used to convert unit ``"mps2"`` (default g_n = 9.80665).
    row : ndarray of int64, shape (n,)
        Where each sample is in the file: the 1-based line number for CSV, the 1-based
        row number for Parquet. Used in messages.
    t : ndarray, shape (n,), s, or None
    temperature_c : ndarray, shape (n,), deg C, or None
    position : ndarray of int64, shape (n,), or None
    ref_pitch_deg, ref_roll_deg : ndarray, shape (n,), deg, or None
    metadata : dict of str to str
        The file's metadata (``unit``, ``protocol``, ``sensor`` ...), as written.
    skipped : SkipReport
        Rows of this chunk (or file) that were not used, by reason.
    source : str
        The file's name, for messages.
    unit_source : {"metadata", "argument", "default"}
        Where ``unit`` came from.
    extra : dict of str to ndarray
        The file's other columns, as read (numbers as float64, text as str), when the
        reader was asked for them (``keep_extra=True``); empty otherwise.
    """

    accel: Array
    unit: Unit
    row: NDArray[np.int64]
    counts_per_g: float | None = None
    zero_g_counts: Array | None = None
    gravity_mps2: float = G_N_MPS2
    t: Array | None = None
    temperature_c: Array | None = None
    position: NDArray[np.int64] | None = None
    ref_pitch_deg: Array | None = None
    ref_roll_deg: Array | None = None
    metadata: Mapping[str, str] = field(default_factory=dict)
    skipped: SkipReport = field(default_factory=SkipReport)
    source: str = ""
    unit_source: str = "default"
    extra: Mapping[str, NDArray[Any]] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.accel.shape[0])

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self)

    @property
    def has_reference(self) -> bool:
        """True when the experiment columns (position, reference angles) are present."""
        return (
            self.position is not None
            and self.ref_pitch_deg is not None
            and self.ref_roll_deg is not None
        )

    def accel_g(self) -> Array:
        """``accel`` converted to g_n, shape (n, 3).

        g: as is; mps2: a / gravity_mps2; counts: (a - zero_g_counts) / counts_per_g.
        """
        return _to_g(
            self.accel, self.unit, self.counts_per_g, self.zero_g_counts, self.gravity_mps2
        )

    def columns(self) -> dict[str, NDArray[Any]]:
        """The present columns by name (``ax, ay, az`` in the file's unit)."""
        out: dict[str, NDArray[Any]] = {}
        for name in OPTIONAL_COLUMNS:
            value = getattr(self, name)
            if value is not None:
                out[name] = value
        for i, name in enumerate(ACCEL_COLUMNS):
            out[name] = self.accel[:, i]
        return out

    @staticmethod
    def concatenate(chunks: Sequence[Recording]) -> Recording:
        """One recording from consecutive chunks of the same file."""
        if not chunks:
            raise ValueError("no chunks to concatenate")
        first = chunks[0]
        skipped = SkipReport()
        for c in chunks:
            skipped = skipped.merge(c.skipped)

        def cat(name: str) -> NDArray[Any] | None:
            values = [getattr(c, name) for c in chunks]
            if any(v is None for v in values):
                return None
            return np.concatenate(values)

        return replace(
            first,
            accel=np.concatenate([c.accel for c in chunks]).reshape(-1, 3),
            row=np.concatenate([c.row for c in chunks]),
            t=cat("t"),
            temperature_c=cat("temperature_c"),
            position=cat("position"),
            ref_pitch_deg=cat("ref_pitch_deg"),
            ref_roll_deg=cat("ref_roll_deg"),
            skipped=skipped,
            extra={
                k: np.concatenate([c.extra[k] for c in chunks])
                for k in first.extra
                if all(k in c.extra for c in chunks)
            },
        )


def _to_g(
    accel: Array,
    unit: str,
    counts_per_g: float | None,
    zero_g_counts: Array | None,
    gravity_mps2: float,
) -> Array:
    a = np.asarray(accel, dtype=np.float64)
    if unit == "g":
        return a.copy()
    if unit == "mps2":
        return a / gravity_mps2
    if unit == "counts":
        if counts_per_g is None:
            raise InputError("unit 'counts' needs counts_per_g (--counts-per-g)")
        zero = np.zeros(3) if zero_g_counts is None else zero_g_counts
        return (a - zero) / counts_per_g
    raise InputError(f"unknown unit {unit!r}; use one of {', '.join(UNITS)}")


# --------------------------------------------------------------------------------------
# Options: what the caller says, what the file says
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Options:
    unit: Unit
    unit_source: str
    counts_per_g: float | None
    zero_g_counts: Array | None
    gravity_mps2: float
    full_scale_g: float | None
    check_unit: bool


def _parse_float(value: str, key: str, source: str) -> float:
    try:
        x = float(value)
    except ValueError:
        raise InputError(f"{source}: metadata {key!r} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{source}: metadata {key!r} must be finite, got {value!r}")
    return x


def _vec3_option(value: ArrayLike | str, key: str, source: str) -> Array:
    if isinstance(value, str):
        parts = [p for p in value.replace(",", " ").split() if p]
        v = np.array([_parse_float(p, key, source) for p in parts], dtype=np.float64)
    else:
        v = np.asarray(value, dtype=np.float64)
    if v.ndim == 0 or v.size == 1:
        v = np.full(3, float(v.reshape(-1)[0]))
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InputError(f"{source}: {key} must be one number or three, got {value!r}")
    return v


def _resolve(
    meta: Mapping[str, str],
    source: str,
    *,
    unit: str | None,
    counts_per_g: float | None,
    zero_g_counts: ArrayLike | None,
    gravity_mps2: float | None,
    full_scale_g: float | None,
    check_unit: bool,
) -> _Options:
    file_unit = meta.get("unit")
    if file_unit is not None:
        file_unit = file_unit.strip().lower()
        if file_unit not in UNITS:
            raise InputError(
                f"{source}: metadata unit {file_unit!r} is not one of {', '.join(UNITS)}"
            )
    if unit is not None and unit not in UNITS:
        raise InputError(f"unknown unit {unit!r}; use one of {', '.join(UNITS)}")
    if unit is not None and file_unit is not None and unit != file_unit:
        raise InputError(
            f"{source}: the file says unit {file_unit!r} but {unit!r} was asked for; "
            "drop the unit option or correct the file's metadata"
        )
    chosen = unit or file_unit or "g"
    unit_source = "argument" if unit else ("metadata" if file_unit else "default")

    cpg = counts_per_g
    if cpg is None and "counts_per_g" in meta:
        cpg = _parse_float(meta["counts_per_g"], "counts_per_g", source)
    zero: Array | None = None
    if zero_g_counts is not None:
        zero = _vec3_option(zero_g_counts, "zero_g_counts", source)
    elif "zero_g_counts" in meta:
        zero = _vec3_option(meta["zero_g_counts"], "zero_g_counts", source)
    if chosen == "counts":
        if cpg is None:
            raise InputError(
                f"{source}: unit 'counts' needs counts per g: pass --counts-per-g or add "
                "'# counts_per_g: N' to the file"
            )
        if not cpg or not math.isfinite(cpg):
            raise InputError(f"{source}: counts_per_g must be a non-zero number, got {cpg}")
        if zero is None:
            zero = np.zeros(3)
    grav = gravity_mps2
    if grav is None:
        grav = (
            _parse_float(meta["gravity_mps2"], "gravity_mps2", source)
            if "gravity_mps2" in meta
            else G_N_MPS2
        )
    if not grav > 0:
        raise InputError(f"{source}: gravity_mps2 must be > 0, got {grav}")
    fs = full_scale_g
    if fs is None and "full_scale_g" in meta:
        fs = _parse_float(meta["full_scale_g"], "full_scale_g", source)
    if fs is not None and not fs > 0:
        raise InputError(f"{source}: full_scale_g must be > 0, got {fs}")
    return _Options(
        unit=chosen,
        unit_source=unit_source,
        counts_per_g=cpg,
        zero_g_counts=zero,
        gravity_mps2=float(grav),
        full_scale_g=fs,
        check_unit=check_unit,
    )


# --------------------------------------------------------------------------------------
# Turning string or numeric columns into validated arrays
# --------------------------------------------------------------------------------------


def _column_to_float(col: Any) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_]]:
    """A pyarrow column (string or numeric) as float64, with masks (non_numeric, missing)."""
    import pyarrow as pa
    import pyarrow.compute as pc

    if isinstance(col, pa.ChunkedArray):
        col = col.combine_chunks()
    n = len(col)
    if pa.types.is_string(col.type) or pa.types.is_large_string(col.type):
        s = pc.utf8_trim_whitespace(col)
        lower = pc.utf8_lower(s)
        empty = pc.fill_null(pc.equal(pc.utf8_length(s), 0), True)
        is_num = pc.fill_null(pc.match_substring_regex(s, _NUMBER_RE), False)
        is_special = pc.fill_null(pc.match_substring_regex(lower, _SPECIAL_RE), False)
        valid = pc.or_(is_num, is_special)
        cleaned = pc.if_else(valid, lower, pa.scalar(None, pa.string()))
        values = pc.cast(cleaned, pa.float64()).to_numpy(zero_copy_only=False)
        values = np.asarray(values, dtype=np.float64)
        empty_np = np.asarray(empty.to_numpy(zero_copy_only=False), dtype=bool)
        valid_np = np.asarray(valid.to_numpy(zero_copy_only=False), dtype=bool)
        non_numeric = ~valid_np & ~empty_np
        missing = empty_np | (valid_np & np.isnan(values))
        values = np.where(valid_np, values, np.nan)
        return values, non_numeric, missing
    if (
        pa.types.is_integer(col.type)
        or pa.types.is_floating(col.type)
        or pa.types.is_boolean(col.type)
    ):
        values = np.asarray(
            pc.cast(col, pa.float64()).to_numpy(zero_copy_only=False), dtype=np.float64
        )
        missing = np.isnan(values)
        return values, np.zeros(n, dtype=bool), missing
    raise TypeError(f"column of type {col.type} cannot hold numbers")


def _where(rows: NDArray[np.int64], idx: int, column: str | None, value: Any, kind: str) -> str:
    text = f"{kind} {int(rows[idx])}"
    if column is not None:
        text += f", column {column}"
    if value is not None:
        text += f": {_shown(value)}"
    return text


#: Longest cell or line quoted in a skip report (a 3 MB field is not repeated whole).
_MAX_QUOTED = 60


def _shown(value: Any) -> str:
    """``repr(value)``, at most :data:`_MAX_QUOTED` characters of it."""
    text = repr(value)
    return text if len(text) <= _MAX_QUOTED else f"{text[: _MAX_QUOTED - 4]}...{text[-1]}"


def _build_chunk(
    table: Any,
    rows: NDArray[np.int64],
    row_kind: str,
    opts: _Options,
    meta: Mapping[str, str],
    source: str,
    skips: _SkipCounter,
) -> Recording:
    """Validate one chunk (a pyarrow Table) and make it a :class:`Recording`."""
    names = [c for c in _KNOWN_COLUMNS if c in table.column_names]
    n = table.num_rows
    bad = np.zeros(n, dtype=bool)
    data: dict[str, Array] = {}
    raw: dict[str, Any] = {}
    for name in names:
        col = table.column(name)
        try:
            values, non_numeric, missing = _column_to_float(col)
        except TypeError as exc:
            raise InputError(f"{source}: column {name}: {exc}") from None
        data[name] = values
        raw[name] = col
        for reason, mask in (("non_numeric", non_numeric), ("missing", missing)):
            if not mask.any():
                continue
            new = mask & ~bad
            if new.any():
                i = int(np.argmax(new))
                value = col[i].as_py() if reason == "non_numeric" else None
                skips.add(reason, int(new.sum()), _where(rows, i, name, value, row_kind))
                bad |= new

    def flag(
        reason: str, mask: NDArray[np.bool_], column: str | None, values: Array | None
    ) -> None:
        nonlocal bad
        new = mask & ~bad
        if new.any():
            i = int(np.argmax(new))
            value = None if values is None else float(values[i])
            skips.add(reason, int(new.sum()), _where(rows, i, column, value, row_kind))
            bad |= new

    with np.errstate(invalid="ignore"):
        for name in names:  # +-inf, 1e999 and other corrupted magnitudes cost their row
            v = data[name]
            # the extremes first (fmax/fmin skip NaN): the mask only when one is beyond
            if v.size and (np.fmax.reduce(v) > MAX_ABS_VALUE or np.fmin.reduce(v) < -MAX_ABS_VALUE):
                flag("out_of_range", np.abs(v) > MAX_ABS_VALUE, name, v)  # NaN: False
        if "position" in data:
            p = data["position"]
            flag("position_not_integer", np.isfinite(p) & (p != np.round(p)), "position", p)
        accel = np.stack([data[c] for c in ACCEL_COLUMNS], axis=-1)
        # read only below: in g, the readings themselves (no copy)
        accel_g = (
            accel
            if opts.unit == "g"
            else _to_g(accel, opts.unit, opts.counts_per_g, opts.zero_g_counts, opts.gravity_mps2)
        )
        if opts.full_scale_g is not None:
            sat = np.abs(accel_g) >= opts.full_scale_g * (1.0 - 1e-9)
            axis = np.argmax(sat, axis=-1)
            mask = sat.any(axis=-1) & ~bad
            if mask.any():
                i = int(np.argmax(mask))
                col = ACCEL_COLUMNS[int(axis[i])]
                flag("saturated", mask, col, accel[:, int(axis[i])])
        if "ref_pitch_deg" in data:
            v = data["ref_pitch_deg"]
            flag("ref_pitch_out_of_range", np.abs(v) > 90.0, "ref_pitch_deg", v)
        if "ref_roll_deg" in data:
            v = data["ref_roll_deg"]
            flag("ref_roll_out_of_range", np.abs(v) > 360.0, "ref_roll_deg", v)

    keep = ~bad
    every = not bad.any()  # no row skipped: no copies
    kept_rows = rows if every else rows[keep]
    accel = accel if every else accel[keep]
    lo, hi = PLAUSIBLE_NORM_G
    kept_g = accel_g if every or not opts.check_unit else accel_g[keep]
    if opts.check_unit and kept_rows.size and not _norms_within(kept_g, lo, hi):
        norm = float(np.median(np.linalg.norm(kept_g, axis=-1)))
        if not lo <= norm <= hi:
            hint = _unit_hint(norm, opts.unit, opts.gravity_mps2)
            raise InputError(
                f"{source}: the median |a| of {row_kind}s {int(kept_rows[0])}-"
                f"{int(kept_rows[-1])} is {norm:.4g} g in unit {opts.unit!r} "
                f"({opts.unit_source}), far from 1 g for a sensor at rest; {hint}"
            )
    opt = {
        name: (
            data[name][keep]
            if not every
            else data[name]
            if name == "position"
            else _own(data[name])
        )  # astype copies
        for name in OPTIONAL_COLUMNS
        if name in data
    }
    position = opt.get("position")
    import pyarrow as pa
    import pyarrow.compute as pc

    extra: dict[str, NDArray[Any]] = {}
    for name in table.column_names:
        if name in _KNOWN_COLUMNS or name.startswith("__"):
            continue
        col = table.column(name)
        if pa.types.is_string(col.type):  # CSV text: numbers when every cell is one
            try:
                col = pc.cast(col, pa.float64())
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
                pass
        values = np.asarray(col.to_numpy(zero_copy_only=False))
        if values.dtype.kind not in "fiub":
            values = values.astype(str)
        extra[name] = values if every else values[keep]
    return Recording(
        accel=accel,
        unit=opts.unit,
        row=kept_rows,
        counts_per_g=opts.counts_per_g,
        zero_g_counts=opts.zero_g_counts,
        gravity_mps2=opts.gravity_mps2,
        t=opt.get("t"),
        temperature_c=opt.get("temperature_c"),
        position=None if position is None else position.astype(np.int64),
        ref_pitch_deg=opt.get("ref_pitch_deg"),
        ref_roll_deg=opt.get("ref_roll_deg"),
        metadata=dict(meta),
        skipped=SkipReport(),
        source=source,
        unit_source=opts.unit_source,
        extra=extra,
    )


def _norms_within(a_g: Array, lo: float, hi: float) -> bool:
    """True when every |a| (rows of ``a_g``) lies in [lo, hi], with a margin of 1e-9 that
    covers the rounding of the squares: then so does the median, which need not be found."""
    with np.errstate(over="ignore", invalid="ignore"):  # inf: not within, checked exactly
        sq = a_g[:, 0] * a_g[:, 0]
        sq += a_g[:, 1] * a_g[:, 1]
        sq += a_g[:, 2] * a_g[:, 2]
    return bool(sq.min() >= lo * lo * (1.0 + 1e-9) and sq.max() <= hi * hi * (1.0 - 1e-9))


def _own(values: Array) -> Array:
    """``values`` if it is a writeable array of its own, else a copy (Arrow's zero-copy
    views are read-only)."""
    return values if values.flags.writeable and values.flags.owndata else values.copy()


def _unit_hint(norm_g: float, unit: str, gravity_mps2: float) -> str:
    if unit == "g" and 0.5 * gravity_mps2 <= norm_g <= 2.0 * gravity_mps2:
        return "the data look like m/s^2: use unit mps2 (--unit mps2 or '# unit: mps2')"
    if unit == "g" and norm_g > 20:
        return (
            "the data look like raw counts: use unit counts with --counts-per-g and --zero-g-counts"
        )
    if unit == "mps2" and 0.05 <= norm_g <= 0.2:
        return "the data look like g: use unit g (--unit g or '# unit: g')"
    if unit == "counts":
        return "check --counts-per-g and --zero-g-counts"
    return "check the unit (--unit g|mps2|counts) or pass check_unit=False for moving data"


# --------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------


def _csv_header(fh: Iterable[str], source: str) -> tuple[dict[str, str], list[str], int]:
    """Metadata lines, column names and the line number of the header (1-based)."""
    meta: dict[str, str] = {}
    line_no = 0
    for line in fh:
        line_no += 1
        if line_no == 1:  # a UTF-8 byte-order mark (Excel, Windows loggers) is no header
            line = line.removeprefix("\ufeff")
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            body = s[1:].strip()
            if ":" in body:
                key, _, value = body.partition(":")
                meta[key.strip()] = value.strip()
            continue
        names = [c.strip().strip('"') for c in s.split(",")]
        return meta, names, line_no
    raise InputError(f"{source}: no header line (expected e.g. 'ax,ay,az'); is the file empty?")


def _check_columns(
    names: Sequence[str], required: Sequence[str], source: str, rename: Mapping[str, str]
) -> None:
    seen = set()
    for c in names:
        if c in seen and c in _KNOWN_COLUMNS:
            raise InputError(f"{source}: column {c} appears twice in the header")
        seen.add(c)
    missing = [c for c in required if c not in names]
    if missing:
        have = ", ".join(names) if names else "none"
        hint = ""
        if rename:
            hint = f" (after renaming {dict(rename)})"
        raise InputError(
            f"{source}: missing column{'s' if len(missing) > 1 else ''} "
            f"{', '.join(missing)}{hint}; the file has: {have}"
        )


#: Bytes read from a CSV file at a time (the block reader; lines are never split).
_CSV_BLOCK_BYTES: int = 1 << 22
#: Arrow's default CSV block (pyarrow.csv.ReadOptions.block_size): a longer line needs a
#: larger block.
_ARROW_BLOCK_BYTES: int = 1 << 20
#: Parse clean chunks straight to float64 (False: every chunk as strings, checked cell by
#: cell; the reference the tests compare the fast path with).
_CSV_TYPED: bool = True
#: After a lone CR: Python's newline="" ends a line at \n, \r\n and a lone \r.
_LONE_CR = re.compile(rb"(?<=\r)(?!\n)")


def _line_ends(arr: NDArray[np.uint8], at_eof: bool, has_cr: bool = True) -> NDArray[np.intp]:
    """Exclusive end offsets of the complete lines in ``arr``: after each \\n and after
    each \\r not followed by \\n (a \\r at the end of the bytes only at the end of the file:
    its \\n may be in the next block). ``has_cr`` False: the bytes hold no \\r."""
    term = arr == 10
    if not has_cr:
        return np.flatnonzero(term) + 1
    cr = np.flatnonzero(arr == 13)
    if cr.size:
        nxt = cr + 1
        inside = nxt < arr.size
        term[cr[inside][arr[nxt[inside]] != 10]] = True
        if at_eof and not inside[-1]:
            term[cr[-1]] = True
    return np.flatnonzero(term) + 1


def _csv_data_lines(
    bf: io.BufferedReader, carry: bytes, first_line: int
) -> Iterator[tuple[bytes, NDArray[np.intp], NDArray[np.intp], NDArray[np.int64]]]:
    """The data lines after the header, block by block: ``(data, starts, ends, numbers)``
    of the lines that are neither blank nor ``#`` lines (the file's 1-based numbers).

    A line's first byte tells whether it can be blank or a comment (whitespace, ``#`` or
    not ASCII); only those few lines are decoded and tested as the line-by-line reader
    did (``not line.strip() or line.lstrip().startswith("#")``). The last line of the
    file gets the \\n it may lack.
    """
    line_no = first_line
    at_eof = False
    while not at_eof:
        block = bf.read(_CSV_BLOCK_BYTES)
        at_eof = not block
        data = carry + block
        if not data:
            return
        arr = np.frombuffer(data, dtype=np.uint8)
        ends = _line_ends(arr, at_eof, b"\r" in data)
        if at_eof and (ends.size == 0 or ends[-1] < len(data)):
            data += b"\n"
            ends = np.append(ends, len(data))
            arr = np.frombuffer(data, dtype=np.uint8)
        if ends.size == 0:
            carry = data
            continue
        carry = data[int(ends[-1]) :]
        starts = np.empty_like(ends)
        starts[0] = 0
        starts[1:] = ends[:-1]
        numbers = np.arange(line_no + 1, line_no + 1 + ends.size, dtype=np.int64)
        line_no += ends.size
        first = arr[starts]
        cand = np.flatnonzero((first <= 32) | (first == 35) | (first >= 128))
        if cand.size:
            drop = np.zeros(ends.size, dtype=bool)
            for i in cand.tolist():
                text = data[starts[i] : ends[i]].decode("utf-8", "replace")
                drop[i] = not text.strip() or text.lstrip().startswith("#")
            if drop.any():
                keep = ~drop
                starts, ends, numbers = starts[keep], ends[keep], numbers[keep]
        if ends.size:
            yield data, starts, ends, numbers


def _join_lines(data: bytes, starts: NDArray[np.intp], ends: NDArray[np.intp]) -> bytes:
    """The bytes of the given lines of ``data``, in order (contiguous runs sliced once)."""
    breaks = np.flatnonzero(starts[1:] != ends[:-1]) + 1
    if breaks.size == 0:
        return data[int(starts[0]) : int(ends[-1])]
    lo = np.concatenate([[0], breaks]).tolist()
    hi = np.concatenate([breaks, [starts.size]]).tolist()
    return b"".join(data[int(starts[a]) : int(ends[b - 1])] for a, b in zip(lo, hi, strict=True))


def _csv_chunks(
    lines: Iterator[tuple[bytes, NDArray[np.intp], NDArray[np.intp], NDArray[np.int64]]],
    chunk_rows: int,
) -> Iterator[tuple[bytes, NDArray[np.int64], NDArray[np.intp]]]:
    """Chunks of exactly ``chunk_rows`` data lines (the last may be shorter):
    ``(buffer, line numbers, offsets of the lines in the buffer (n + 1))``."""
    pending: list[tuple[bytes, NDArray[np.intp], NDArray[np.intp], NDArray[np.int64]]] = []
    count = 0
    done = False
    while True:
        while count < chunk_rows and not done:
            seg = next(lines, None)
            if seg is None:
                done = True
            else:
                pending.append(seg)
                count += seg[1].size
        if count == 0:
            return
        need = min(chunk_rows, count)
        parts: list[bytes] = []
        nums: list[NDArray[np.int64]] = []
        lens: list[NDArray[np.intp]] = []
        while need:
            data, s, e, num = pending[0]
            k = min(need, s.size)
            parts.append(_join_lines(data, s[:k], e[:k]))
            nums.append(num[:k])
            lens.append(e[:k] - s[:k])
            if k == s.size:
                pending.pop(0)
            else:
                pending[0] = (data, s[k:], e[k:], num[k:])
            need -= k
            count -= k
        offsets = np.zeros(sum(x.size for x in lens) + 1, dtype=np.intp)
        np.cumsum(np.concatenate(lens), out=offsets[1:])
        yield b"".join(parts), np.concatenate(nums), offsets


def _read_csv_header(
    bf: io.BufferedReader, source: str, header: bool = True
) -> tuple[dict[str, str], list[str], int, bytes]:
    """:func:`_csv_header` on a binary file, lines split and decoded as the text reader
    (``newline=""``, UTF-8 with replacement) does; also the bytes read past the header.

    ``header`` False: the first line that is neither blank nor ``#`` is data; the columns
    are named ``"1"``, ``"2"`` ... (1-based) and that line is returned with the bytes."""
    pending: list[bytes] = []
    last: list[bytes] = [b""]

    def text_lines() -> Iterator[str]:
        while True:
            raw = bf.readline()
            if not raw:
                return
            pending.extend(p for p in (_LONE_CR.split(raw) if b"\r" in raw else [raw]) if p)
            while pending:
                last[0] = pending.pop(0)
                yield last[0].decode("utf-8", "replace")

    try:
        meta, names, header_line = _csv_header(text_lines(), source)
    except InputError:
        if header:
            raise
        raise InputError(f"{source}: no data line; is the file empty?") from None
    if header:
        return meta, names, header_line, b"".join(pending)
    names = [str(i + 1) for i in range(len(names))]
    return meta, names, header_line - 1, last[0] + b"".join(pending)


def _is_extra(name: str, before: Sequence[str]) -> bool:
    """A column kept as an extra: a name of its own (not empty, not a placeholder, not a
    format column's, not repeated)."""
    return bool(name) and not name.startswith("__") and name not in before


def _column_plan(
    raw_names: Sequence[str],
    rename: Mapping[str, str],
    accel_columns: Sequence[str | int] | None,
    time_column: str | int | None,
    header: bool,
    source: str,
) -> dict[str, str]:
    """The file's column name -> format name map: ``rename``, then the acceleration
    columns (names or 1-based indices), then the time column (given, else the first of
    ``TIME_COLUMNS`` present)."""
    plan = dict(rename)

    def resolve(ref: str | int, what: str) -> str:
        text = str(ref).strip()
        if text in raw_names:
            return text
        if text.isdigit():
            i = int(text)
            if 1 <= i <= len(raw_names):
                return raw_names[i - 1]
            raise InputError(
                f"{source}: {what} column {i} is beyond the file's {len(raw_names)} columns"
            )
        have = ", ".join(raw_names)
        raise InputError(f"{source}: no column {text!r} ({what}); the file has: {have}")

    if accel_columns is None and not header and not rename:
        if len(raw_names) != 3:
            raise InputError(
                f"{source}: a file without a header has {len(raw_names)} columns: say which "
                "are x,y,z (--columns 2,3,4) and which is time (--time-column 1)"
            )
        accel_columns = ("1", "2", "3")
    if accel_columns is not None:
        refs = list(accel_columns)
        if len(refs) != 3:
            raise InputError(f"give three acceleration columns x,y,z, got {len(refs)}")
        for ref, name in zip(refs, ACCEL_COLUMNS, strict=True):
            plan[resolve(ref, name)] = name
    if time_column is not None:
        plan[resolve(time_column, "time")] = "t"
    else:
        mapped = [plan.get(c, c) for c in raw_names]
        if "t" not in mapped:
            for cand in TIME_COLUMNS:
                if cand in raw_names and cand not in plan:
                    plan[cand] = "t"
                    break
    targets = [v for v in plan.values() if v in _KNOWN_COLUMNS]
    for v in set(targets):
        if targets.count(v) > 1:
            raise InputError(f"{source}: two columns are mapped to {v}")
    for c in raw_names:  # a column of the format's own name that another one replaces
        if c in _KNOWN_COLUMNS and c not in plan and c in targets:
            plan[c] = f"__replaced_{c}"
    return plan


def _iter_csv(
    path: Path,
    *,
    chunk_rows: int,
    required: Sequence[str],
    rename: Mapping[str, str],
    option_kwargs: dict[str, Any],
    columns_kwargs: dict[str, Any],
) -> Iterator[Recording]:
    import pyarrow as pa
    import pyarrow.csv as pcsv

    source = path.name
    header = bool(columns_kwargs.get("header", True))
    with open(path, "rb") as bf:
        meta, raw_names, header_line, carry = _read_csv_header(bf, source, header)
        plan_kwargs = {k: v for k, v in columns_kwargs.items() if k != "keep_extra"}
        rename = _column_plan(raw_names, rename, source=source, **plan_kwargs)
        names = [rename.get(c, c) for c in raw_names]
        _check_columns(names, required, source, rename)
        opts = _resolve(meta, source, **option_kwargs)
        n_fields = len(names)
        # Columns that are not ours get placeholder names so that they are parsed and dropped.
        keep_extra = bool(columns_kwargs.get("keep_extra", False))
        parse_names = []
        for i, c in enumerate(names):
            own = c in _KNOWN_COLUMNS or (keep_extra and _is_extra(c, names[:i]))
            parse_names.append(c if own else f"__extra{i}")
        known = [c for c in parse_names if c in _KNOWN_COLUMNS]
        extras = [c for c in parse_names if c not in _KNOWN_COLUMNS and not c.startswith("__")]
        read_options = pcsv.ReadOptions(column_names=parse_names, use_threads=False)
        # Fast path: the known columns parsed straight to float64. Arrow accepts a subset of
        # what the string path's checks accept, with the same values (tested); a chunk with
        # any cell it refuses, or a NaN (arrow also reads 'nan(...)', the checks do not), is
        # parsed again as strings and checked cell by cell: the same rows, reasons, values.
        typed = pcsv.ConvertOptions(
            column_types={**{c: pa.float64() for c in known}, **{c: pa.string() for c in extras}},
            include_columns=known + extras,
            null_values=[],
            strings_can_be_null=False,
            quoted_strings_can_be_null=False,
        )
        strings = pcsv.ConvertOptions(
            column_types={c: pa.string() for c in parse_names},
            include_columns=known + extras,
            strings_can_be_null=False,
            quoted_strings_can_be_null=False,
        )
        emitted = False
        for buf, line_numbers, offsets in _csv_chunks(
            _csv_data_lines(bf, carry, header_line), chunk_rows
        ):
            unquoted: tuple[int, str] | None = None
            if b'"' in buf:  # rare: an unterminated quote would join lines in Arrow's parser
                buf, line_numbers, offsets, unquoted = _drop_unbalanced_quotes(
                    buf, line_numbers, offsets
                )
                if not line_numbers.size:
                    lost = _SkipCounter()
                    lost.add("malformed", unquoted[0], unquoted[1])
                    emitted = True
                    yield _empty(opts, meta, source, lost.report())
                    continue
            malformed: list[int] = []

            def on_invalid(row: Any, _bad: list[int] = malformed) -> str:
                _bad.append(int(row.number))
                return "skip"

            parse = pcsv.ParseOptions(invalid_row_handler=on_invalid, newlines_in_values=False)
            # Arrow refuses a line longer than its block ("straddles two block boundaries"):
            # a chunk with such a line gets a block that holds it, so that the line costs
            # only itself (skipped and counted like any bad row), never the whole file.
            longest = int(np.diff(offsets).max()) if offsets.size > 1 else 0
            chunk_read_options = read_options
            if longest >= _ARROW_BLOCK_BYTES // 2:
                chunk_read_options = pcsv.ReadOptions(
                    column_names=parse_names, use_threads=False, block_size=4 * longest + 4096
                )
            # what the text reader gave arrow: UTF-8, invalid bytes replaced
            text = buf if buf.isascii() else buf.decode("utf-8", "replace").encode("utf-8")
            table = None
            if _CSV_TYPED:
                try:
                    table = pcsv.read_csv(
                        pa.BufferReader(text),
                        read_options=chunk_read_options,
                        parse_options=parse,
                        convert_options=typed,
                    )
                    for c in known:
                        col = table.column(c)
                        if col.null_count or np.isnan(col.to_numpy()).any():
                            table = None
                            break
                except pa.ArrowInvalid:
                    table = None
            if table is None:
                malformed.clear()
                try:
                    table = pcsv.read_csv(
                        pa.BufferReader(text),
                        read_options=chunk_read_options,
                        parse_options=parse,
                        convert_options=strings,
                    )
                except pa.ArrowInvalid as exc:
                    raise InputError(
                        f"{source}: cannot parse lines {int(line_numbers[0])}-"
                        f"{int(line_numbers[-1])}: {exc}"
                    ) from None
            skips = _SkipCounter()
            if unquoted is not None and unquoted[0]:
                skips.add("malformed", unquoted[0], unquoted[1])
            kept_numbers = line_numbers
            if malformed:
                bad_idx = np.asarray(malformed, dtype=np.int64) - 1  # 1-based in the buffer
                bad_idx = bad_idx[(bad_idx >= 0) & (bad_idx < line_numbers.size)]
                where = None
                if bad_idx.size:
                    i = int(bad_idx[0])
                    first_text = (
                        buf[int(offsets[i]) : int(offsets[i + 1])]
                        .decode("utf-8", "replace")
                        .strip()
                    )
                    where = (
                        f"line {int(line_numbers[i])}: {_shown(first_text)}, expected "
                        f"{n_fields} fields"
                    )
                skips.add("malformed", len(malformed), where)
                keep = np.ones(line_numbers.size, dtype=bool)
                keep[bad_idx] = False
                kept_numbers = line_numbers[keep]
            if table.num_rows != kept_numbers.size:  # pragma: no cover - defensive
                raise InputError(
                    f"{source}: lines {int(line_numbers[0])}-{int(line_numbers[-1])} could "
                    "not be matched to rows"
                )
            chunk = _build_chunk(table, kept_numbers, "line", opts, meta, source, skips)
            emitted = True
            yield replace(chunk, skipped=skips.report())
        if not emitted:
            yield _empty(opts, meta, source, SkipReport())


def _drop_unbalanced_quotes(
    buf: bytes, numbers: NDArray[np.int64], offsets: NDArray[np.intp]
) -> tuple[bytes, NDArray[np.int64], NDArray[np.intp], tuple[int, str]]:
    """The lines of ``buf`` without those holding an odd number of ``"`` (an unterminated
    quoted field, which Arrow would join with the next line): ``(buf, numbers, offsets,
    (lines dropped, where the first was))``. Line ``i`` is ``buf[offsets[i]:offsets[i+1]]``."""
    arr = np.frombuffer(buf, dtype=np.uint8)
    quotes = np.concatenate(([0], np.cumsum(arr == 34)))
    odd = (quotes[offsets[1:]] - quotes[offsets[:-1]]) % 2 == 1
    if not odd.any():
        return buf, numbers, offsets, (0, "")
    i = int(np.argmax(odd))
    text = buf[int(offsets[i]) : int(offsets[i + 1])].decode("utf-8", "replace").strip()
    where = f"line {int(numbers[i])}: {text[:80]!r}, an unterminated quote"
    keep = np.flatnonzero(~odd)
    new_buf = b"".join(buf[int(offsets[k]) : int(offsets[k + 1])] for k in keep)  # rare path
    lengths = (offsets[1:] - offsets[:-1])[keep]
    new_offsets = np.concatenate(([0], np.cumsum(lengths))).astype(offsets.dtype)
    return new_buf, numbers[keep], new_offsets, (int(odd.sum()), where)


def _empty(opts: _Options, meta: Mapping[str, str], source: str, skipped: SkipReport) -> Recording:
    return Recording(
        accel=np.zeros((0, 3)),
        unit=opts.unit,
        row=np.zeros(0, dtype=np.int64),
        counts_per_g=opts.counts_per_g,
        zero_g_counts=opts.zero_g_counts,
        gravity_mps2=opts.gravity_mps2,
        metadata=dict(meta),
        skipped=skipped,
        source=source,
        unit_source=opts.unit_source,
    )


# --------------------------------------------------------------------------------------
# Parquet
# --------------------------------------------------------------------------------------


def _parquet_meta(schema: Any) -> dict[str, str]:
    raw = schema.metadata or {}
    out: dict[str, str] = {}
    for k, v in raw.items():
        key = k.decode("utf-8", "replace") if isinstance(k, bytes) else str(k)
        if key in ("pandas", "ARROW:schema"):
            continue
        out[key] = v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v)
    return out


def _iter_parquet(
    path: Path,
    *,
    chunk_rows: int,
    required: Sequence[str],
    rename: Mapping[str, str],
    option_kwargs: dict[str, Any],
    columns_kwargs: dict[str, Any],
    row_groups: tuple[int, int] | None = None,
) -> Iterator[Recording]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    source = path.name
    try:
        pf = pq.ParquetFile(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise InputError(f"{source}: not a readable Parquet file ({exc})") from None
    schema = pf.schema_arrow
    meta = _parquet_meta(schema)
    raw_names = list(schema.names)
    plan_kwargs = {k: v for k, v in columns_kwargs.items() if k != "keep_extra"}
    rename = _column_plan(raw_names, rename, source=source, **{**plan_kwargs, "header": True})
    names = [rename.get(c, c) for c in raw_names]
    _check_columns(names, required, source, rename)
    opts = _resolve(meta, source, **option_kwargs)
    keep_extra = bool(columns_kwargs.get("keep_extra", False))
    wanted = [
        raw
        for raw, new in zip(raw_names, names, strict=True)
        if new in _KNOWN_COLUMNS or (keep_extra and not new.startswith("__"))
    ]
    start = 0
    emitted = False

    # Row group by row group: ParquetFile.iter_batches keeps the decoded columns of the
    # whole file allocated, read_row_group frees each group; memory is then bounded by the
    # larger of one row group and chunk_rows (inclino writes groups of at most 65536 rows).
    groups = range(pf.metadata.num_row_groups)
    if row_groups is not None:
        groups = range(*row_groups)[: pf.metadata.num_row_groups]
        start = sum(pf.metadata.row_group(g).num_rows for g in range(groups.start))

    def tables() -> Iterator[Any]:
        for g in groups:
            group = pf.read_row_group(g, columns=wanted, use_threads=False)
            for off in range(0, group.num_rows, chunk_rows):
                yield group.slice(off, chunk_rows)

    for table in tables():
        table = table.rename_columns([rename.get(c, c) for c in table.column_names])
        rows = np.arange(start + 1, start + 1 + table.num_rows, dtype=np.int64)
        start += table.num_rows
        skips = _SkipCounter()
        chunk = _build_chunk(table, rows, "row", opts, meta, source, skips)
        emitted = True
        yield replace(chunk, skipped=skips.report())
    if not emitted:
        yield _empty(opts, meta, source, SkipReport())


# --------------------------------------------------------------------------------------
# Public readers
# --------------------------------------------------------------------------------------


def _format_of(path: Path, fmt: str | None) -> str:
    if fmt is not None:
        if fmt not in ("csv", "parquet"):
            raise InputError(f"unknown recording format {fmt!r}; use 'csv' or 'parquet'")
        return fmt
    suffix = path.suffix.lower()
    if suffix in (".parquet", ".pq"):
        return "parquet"
    if suffix in (".csv", ".txt", ""):
        return "csv"
    if suffix == ".gz" and path.name.lower().endswith(".csv.gz"):
        raise InputError(f"{path.name}: compressed CSV is not supported; decompress it first")
    raise InputError(
        f"{path.name}: cannot tell the format from the suffix {suffix!r}; use .csv or .parquet"
    )


def iter_recording(
    path: str | Path,
    *,
    chunk_rows: int = DEFAULT_CHUNK_ROWS,
    unit: Unit | str | None = None,
    counts_per_g: float | None = None,
    zero_g_counts: ArrayLike | None = None,
    gravity_mps2: float | None = None,
    full_scale_g: float | None = None,
    columns: Sequence[str] | None = (),
    rename: Mapping[str, str] | None = None,
    check_unit: bool = True,
    fmt: str | None = None,
    accel_columns: Sequence[str | int] | None = None,
    time_column: str | int | None = None,
    header: bool = True,
    keep_extra: bool = False,
    row_groups: tuple[int, int] | None = None,
) -> Iterator[Recording]:
    """Read a recording chunk by chunk, with memory bounded by ``chunk_rows``.

    Parameters
    ----------
    path : str or Path
        ``.csv`` or ``.parquet`` (or ``fmt``).
    chunk_rows : int
        Rows per chunk (before skipping); each chunk holds at most this many samples.
    unit : {"g", "mps2", "counts"} or None
        Unit of ``ax, ay, az``. None: the file's metadata, else ``"g"``. A unit that
        disagrees with the metadata is refused.
    counts_per_g : float or None
        Counts per g_n (unit counts); default from the metadata.
    zero_g_counts : float or array_like (3,) or None
        Counts at 0 g (unit counts); default from the metadata, else 0.
    gravity_mps2 : float or None
        m/s^2 per g for unit mps2; default from the metadata, else g_n = 9.80665.
    full_scale_g : float or None
        Samples with an axis at or beyond this magnitude (g_n) are skipped as saturated;
        default from the metadata, else no check.
    columns : sequence of str or None
        Columns required beyond ``ax, ay, az`` (e.g. ``EXPERIMENT_COLUMNS``); None: none.
    rename : mapping or None
        File column name -> format name, e.g. ``{"acc_x": "ax", ...}``.
    check_unit : bool
        Refuse a chunk whose median |a| is outside ``PLAUSIBLE_NORM_G`` (a recording at
        rest reads about 1 g); turn off for moving data.
    fmt : {"csv", "parquet"} or None
        Overrides the suffix.
    accel_columns : sequence of 3 str or int, or None
        The file's x, y, z columns, by name or 1-based index (default ``ax, ay, az``).
    time_column : str or int or None
        The file's time column (s), by name or 1-based index; default the first of
        ``TIME_COLUMNS`` (``t, time, timestamp, time_s``) present.
    header : bool
        False: the CSV file has no header line; its columns are ``1, 2, ...`` (a file of
        three columns is read as x, y, z).
    keep_extra : bool
        Also read the file's other columns into ``Recording.extra`` (as they are: CSV
        text as str), e.g. to write them back (``compensate``).
    row_groups : (start, stop) or None
        Parquet only: read the row groups start .. stop - 1 alone (rows keep their numbers
        in the whole file), so that one file can be read in parts by separate tasks.

    Yields
    ------
    Recording
        Consecutive chunks; each ``skipped`` reports that chunk's skipped rows only. A file
        without data rows yields one empty chunk.

    Raises
    ------
    InputError
        Missing file or column, a unit that cannot be right, bad metadata.
    """
    p = Path(path)
    if chunk_rows < 1:
        raise ValueError(f"chunk_rows must be >= 1, got {chunk_rows}")
    if not p.exists():
        raise InputError(f"{p}: no such file")
    if p.is_dir():
        raise InputError(f"{p}: is a directory, not a recording")
    required = list(ACCEL_COLUMNS) + [c for c in (columns or ()) if c not in ACCEL_COLUMNS]
    kwargs: dict[str, Any] = dict(
        unit=unit,
        counts_per_g=counts_per_g,
        zero_g_counts=zero_g_counts,
        gravity_mps2=gravity_mps2,
        full_scale_g=full_scale_g,
        check_unit=check_unit,
    )
    columns_kwargs: dict[str, Any] = dict(
        accel_columns=None if accel_columns is None else tuple(accel_columns),
        time_column=time_column,
        header=header,
        keep_extra=keep_extra,
    )
    if _format_of(p, fmt) == "parquet":
        yield from _iter_parquet(
            p,
            chunk_rows=chunk_rows,
            required=required,
            rename=dict(rename or {}),
            option_kwargs=kwargs,
            columns_kwargs=columns_kwargs,
            row_groups=row_groups,
        )
        return
    if row_groups is not None:
        raise ValueError("row_groups applies to Parquet recordings only")
    yield from _iter_csv(
        p,
        chunk_rows=chunk_rows,
        required=required,
        rename=dict(rename or {}),
        option_kwargs=kwargs,
        columns_kwargs=columns_kwargs,
    )


def read_recording(
    path: str | Path,
    *,
    unit: Unit | str | None = None,
    counts_per_g: float | None = None,
    zero_g_counts: ArrayLike | None = None,
    gravity_mps2: float | None = None,
    full_scale_g: float | None = None,
    columns: Sequence[str] | None = (),
    rename: Mapping[str, str] | None = None,
    check_unit: bool = True,
    fmt: str | None = None,
    accel_columns: Sequence[str | int] | None = None,
    time_column: str | int | None = None,
    header: bool = True,
    keep_extra: bool = False,
    max_rows: int | None = None,
) -> Recording:
    """Read a whole recording (see :func:`iter_recording` for the parameters).

    ``max_rows``: refuse (InputError) a file with more usable rows than this, before they
    are all in memory (None: no limit; commands pass :func:`max_rows_in_memory`).

    Raises
    ------
    InputError
        As :func:`iter_recording`, when no row is usable (the message says why), and
        beyond ``max_rows``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "r.csv").write_text("# unit: g\\nt,ax,ay,az\\n0,0,0,1\\n0.01,0,0,x\\n")
    >>> rec = read_recording(d / "r.csv")
    >>> rec.n, rec.unit, rec.skipped.describe()
    (1, 'g', "1 row skipped: 1 with a non-numeric value (first: line 4, column az: 'x')")
    """
    chunks: list[Recording] = []
    held = 0
    for chunk in iter_recording(
        path,
        chunk_rows=DEFAULT_CHUNK_ROWS,
        unit=unit,
        counts_per_g=counts_per_g,
        zero_g_counts=zero_g_counts,
        gravity_mps2=gravity_mps2,
        full_scale_g=full_scale_g,
        columns=columns,
        rename=rename,
        check_unit=check_unit,
        fmt=fmt,
        accel_columns=accel_columns,
        time_column=time_column,
        header=header,
        keep_extra=keep_extra,
    ):
        held += chunk.n
        if max_rows is not None and held > max_rows:
            raise InputError(
                f"{Path(path).name}: more than {max_rows:,} rows: this command holds the "
                "whole recording; cut it to the part you need (or raise INCLINO_MAX_ROWS)"
            )
        chunks.append(chunk)
    rec = Recording.concatenate(chunks)
    if rec.n == 0:
        why = rec.skipped.describe() if rec.skipped else "the file has a header but no rows"
        raise InputError(f"{rec.source}: no usable samples ({why})")
    return rec


def recording_metadata(path: str | Path, *, fmt: str | None = None) -> dict[str, str]:
    """The metadata of a recording without reading its rows."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: no such file")
    if _format_of(p, fmt) == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        try:
            return _parquet_meta(pq.read_schema(p))
        except (pa.ArrowInvalid, OSError) as exc:
            raise InputError(f"{p.name}: not a readable Parquet file ({exc})") from None
    with open(p, encoding="utf-8", errors="replace") as fh:
        return _csv_header(fh, p.name)[0]


def sample_rate_hz(recording: Recording, override: float | None = None) -> float:
    """The sampling rate of a recording (Hz): the one way every command finds it.

    In this order: ``override`` (the caller's ``--rate``); the metadata's
    ``sample_rate_hz``, ``rate_hz`` or ``odr_hz`` (``RATE_METADATA_KEYS``); 1 / the median
    step of the ``t`` column (a median: gaps and skipped rows do not move it).

    Parameters
    ----------
    recording : Recording
        The whole recording or its first chunk (at least 3 samples for ``t``).
    override : float or None, Hz

    Raises
    ------
    InputError
        An override or metadata rate that is not a finite number > 0 (and <= 1 MHz); a
        ``t`` column that does not increase; no rate at all (the message says
        ``--rate HZ``).

    Examples
    --------
    >>> import numpy as np
    >>> rec = Recording(accel=np.zeros((4, 3)), unit="g", row=np.arange(4),
    ...                 t=np.array([0.0, 0.01, 0.02, 0.03]))
    >>> round(sample_rate_hz(rec), 6), sample_rate_hz(rec, 50.0)
    (100.0, 50.0)
    """
    source = recording.source or "recording"

    def check(value: float, what: str) -> float:
        if not (math.isfinite(value) and 0.0 < value <= 1e6):
            raise InputError(f"{source}: {what} must be a rate in (0, 1e6] Hz, got {value!r}")
        return float(value)

    if override is not None:
        return check(float(override), "--rate")
    for key in RATE_METADATA_KEYS:
        if key in recording.metadata:
            return check(_parse_float(recording.metadata[key], key, source), f"metadata {key}")
    t = recording.t
    if t is not None and t.size >= 3:
        step = float(np.median(np.diff(t)))
        if not step > 0:
            raise InputError(
                f"{source}: the time column does not increase (median step {step:g} s): "
                "give the rate with --rate HZ"
            )
        return check(1.0 / step, "1 / the median time step")
    raise InputError(
        f"{source}: no sampling rate: give --rate HZ (the file has no time column and no "
        "sample_rate_hz metadata)"
    )


# --------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------


def _format_meta_value(value: Any) -> str:
    if isinstance(value, (list, tuple, np.ndarray)):
        return " ".join(repr(float(v)) for v in np.asarray(value).reshape(-1))
    if isinstance(value, float):
        return repr(value)
    return str(value)


class RecordingWriter:
    """Write a recording in chunks (CSV or Parquet), in the documented format.

    Parameters
    ----------
    path : str or Path
    columns : sequence of str
        Columns to write, in order; must include ``ax, ay, az``.
    unit : {"g", "mps2", "counts"}
        Unit of ``ax, ay, az``, written to the metadata.
    metadata : mapping or None
        Further ``key: value`` metadata (values are written as text; arrays as
        space-separated numbers). Keys must not contain ``:`` or a newline.
    fmt : {"csv", "parquet"} or None
        Default: from the suffix.
    extra_columns : mapping of str to {"float64", "int64", "string"}
        Columns beyond the format's (written after ``columns``), with their type: a
        recording's other columns kept as they were read.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "r.parquet"
    >>> with RecordingWriter(p, columns=("t", "ax", "ay", "az")) as w:
    ...     w.write({"t": [0.0], "ax": [0.0], "ay": [0.0], "az": [1.0]})
    >>> read_recording(p).accel.tolist()
    [[0.0, 0.0, 1.0]]
    """

    def __init__(
        self,
        path: str | Path,
        *,
        columns: Sequence[str],
        unit: Unit | str = "g",
        metadata: Mapping[str, Any] | None = None,
        fmt: str | None = None,
        force: bool = True,
        inputs: Sequence[str | Path] = (),
        extra_columns: Mapping[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        self.extra_columns = dict(extra_columns or {})
        for name, kind in self.extra_columns.items():
            if name in _KNOWN_COLUMNS or name in columns or kind not in _EXTRA_TYPES:
                raise ValueError(f"extra column {name!r} ({kind!r}) cannot be written")
        self.force = force
        self.inputs = tuple(inputs)
        self._atomic: Any = None
        self.columns = tuple(columns)
        missing = [c for c in ACCEL_COLUMNS if c not in self.columns]
        if missing:
            raise ValueError(f"columns must include {', '.join(missing)}")
        unknown = [c for c in self.columns if c not in _KNOWN_COLUMNS]
        if unknown:
            raise ValueError(
                f"unknown column(s) {', '.join(unknown)}; the format has "
                f"{', '.join(_KNOWN_COLUMNS)}"
            )
        if unit not in UNITS:
            raise ValueError(f"unknown unit {unit!r}; use one of {', '.join(UNITS)}")
        meta = {"format_version": FORMAT_VERSION, "unit": str(unit)}
        for k, v in (metadata or {}).items():
            if ":" in k or "\n" in k or "\n" in _format_meta_value(v):
                raise ValueError(f"metadata key {k!r} or its value cannot be written")
            meta[str(k)] = _format_meta_value(v)
        self.metadata = meta
        self.fmt = _format_of(self.path, fmt)
        self._fh: Any = None
        self._pq: Any = None
        self.rows_written = 0

    def __enter__(self) -> RecordingWriter:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.discard()

    def open(self) -> None:
        """Create the file and write the header (called by ``with``)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        import pyarrow as pa

        from .atomic import atomic_path

        # Written to a temporary file beside the destination, renamed over it by close():
        # an interrupted run never leaves a half-written recording (inclino.io.atomic).
        self._atomic = atomic_path(self.path, force=self.force, inputs=self.inputs)
        target = self._atomic.__enter__()

        fields = [
            pa.field(c, pa.int64() if c == "position" else pa.float64()) for c in self.columns
        ] + [pa.field(c, getattr(pa, _EXTRA_TYPES[k])()) for c, k in self.extra_columns.items()]
        schema = pa.schema(fields, metadata={k: v for k, v in self.metadata.items()})
        self._schema = schema
        if self.fmt == "csv":
            self._fh = open(target, "wb")
            head = "".join(f"# {k}: {v}\n" for k, v in self.metadata.items())
            names = list(self.columns) + list(self.extra_columns)
            self._fh.write((head + ",".join(names) + "\n").encode("utf-8"))
        else:
            import pyarrow.parquet as pq

            self._pq = pq.ParquetWriter(target, schema)

    def write(self, chunk: Mapping[str, ArrayLike]) -> None:
        """Append rows: every column of ``columns``, each a 1-D array of the same length."""
        if self._fh is None and self._pq is None:
            raise RuntimeError("the writer is not open; use it in a with block")
        missing = [c for c in (*self.columns, *self.extra_columns) if c not in chunk]
        if missing:
            raise ValueError(f"chunk lacks column(s) {', '.join(missing)}")
        arrays = {c: np.asarray(chunk[c]).reshape(-1) for c in (*self.columns, *self.extra_columns)}
        sizes = {a.size for a in arrays.values()}
        if len(sizes) != 1:
            raise ValueError(f"columns differ in length: {sorted(sizes)}")
        n = sizes.pop()
        if n == 0:
            return
        import pyarrow as pa

        columns = {
            c: pa.array(arrays[c].astype(np.int64 if c == "position" else np.float64))
            for c in self.columns
        }
        for c, kind in self.extra_columns.items():
            columns[c] = pa.array(
                arrays[c].astype(str) if kind == "string" else arrays[c].astype(kind),
                getattr(pa, _EXTRA_TYPES[kind])(),
            )
        table = pa.table(columns, schema=self._schema)
        if self._fh is not None:
            import pyarrow.csv as pcsv

            # Arrow writes each float64 in the shortest form that reads back to the same value;
            # text is quoted where it needs to be.
            quoting = "needed" if "string" in self.extra_columns.values() else "none"
            pcsv.write_csv(
                table, self._fh, pcsv.WriteOptions(include_header=False, quoting_style=quoting)
            )
        else:
            self._pq.write_table(table, row_group_size=DEFAULT_CHUNK_ROWS)
        self.rows_written += n

    def _close_files(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        if self._pq is not None:
            self._pq.close()
            self._pq = None

    def close(self) -> None:
        """Flush and close the file, and move it into place."""
        self._close_files()
        if self._atomic is not None:
            atomic, self._atomic = self._atomic, None
            atomic.__exit__(None, None, None)

    def discard(self) -> None:
        """Close and delete what was written (the destination is left as it was)."""
        self._close_files()
        if self._atomic is not None:
            atomic, self._atomic = self._atomic, None
            try:
                atomic.__exit__(RuntimeError, RuntimeError("discarded"), None)
            except RuntimeError:
                pass


def write_recording(
    path: str | Path,
    recording: Recording,
    *,
    metadata: Mapping[str, Any] | None = None,
    fmt: str | None = None,
) -> Path:
    """Write a whole :class:`Recording` (its present columns, its extra columns, its unit
    and metadata).

    ``metadata`` adds to (and overrides) the recording's own. Counts scale and zero are
    written to the metadata, so the file reads back to the same values in g.
    """
    meta: dict[str, Any] = {
        k: v for k, v in recording.metadata.items() if k not in ("unit", "format_version")
    }
    if recording.unit == "counts":
        meta["counts_per_g"] = recording.counts_per_g
        if recording.zero_g_counts is not None:
            meta["zero_g_counts"] = recording.zero_g_counts
    if recording.unit == "mps2" and recording.gravity_mps2 != G_N_MPS2:
        meta["gravity_mps2"] = recording.gravity_mps2
    meta.update(metadata or {})
    cols = recording.columns()
    extra = {
        name: "float64" if v.dtype.kind == "f" else "int64" if v.dtype.kind in "iub" else "string"
        for name, v in recording.extra.items()
        if name not in cols
    }
    with RecordingWriter(
        path,
        columns=tuple(cols),
        unit=recording.unit,
        metadata=meta,
        fmt=fmt,
        extra_columns=extra,
    ) as w:
        w.write({**cols, **{k: recording.extra[k] for k in extra}})
    return Path(path)
