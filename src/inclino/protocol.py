"""Turntable protocols: the table's reference attitudes, in order, and the dwell at each.

The paper's experiment (Bai, Zhang, Liu 2013, Section 4):

``paper-pitch``
    Pitch -80 deg to 80 deg in 10 deg steps at roll 0 (Section 4.1): 17 positions.
``paper-roll``
    Roll 0 deg to 360 deg in 10 deg steps at pitch 0, 10, 20, 40 and 60 deg (Section
    4.2): 5 x 37 = 185 positions (360 deg repeats 0 deg, as the paper's figures do).

A user protocol is a CSV file (:func:`load_protocol`)::

    # sample_rate_hz: 100
    # dwell_samples: 500          (or  # dwell_s: 5)
    pitch_deg,roll_deg[,dwell_samples]
    0,0
    30,0,1000

The dwell is per position, in samples (or seconds at ``sample_rate_hz``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError
from .io.text import read_utf8_text

__all__ = [
    "DEFAULT_SAMPLE_RATE_HZ",
    "DEFAULT_SAMPLES_PER_POSITION",
    "PAPER_PROTOCOLS",
    "PAPER_ROLL_SWEEP_PITCHES_DEG",
    "Protocol",
    "get_protocol",
    "load_protocol",
    "paper_pitch",
    "paper_roll",
    "protocol_from_degrees",
]

#: Samples per position when nothing else is said.
DEFAULT_SAMPLES_PER_POSITION: int = 1000
#: Output rate of the virtual inclinometer (Hz) when nothing else is said.
DEFAULT_SAMPLE_RATE_HZ: float = 100.0
#: Pitches of the paper's roll sweeps (Section 4.2), deg.
PAPER_ROLL_SWEEP_PITCHES_DEG: tuple[float, ...] = (0.0, 10.0, 20.0, 40.0, 60.0)
PAPER_PROTOCOLS: tuple[str, ...] = ("paper-pitch", "paper-roll")

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Protocol:
    """Reference attitudes of a turntable run and the dwell at each.

    Attributes
    ----------
    name : str
    pitch_rad, roll_rad : ndarray, shape (k,), rad
        Reference attitude of each position (pitch in [-pi/2, pi/2]).
    dwell_samples : ndarray of int64, shape (k,)
        Samples recorded at each position (>= 1).
    sample_rate_hz : float
        Output rate; sets the time column ``t``.
    """

    name: str
    pitch_rad: Array
    roll_rad: Array
    dwell_samples: NDArray[np.int64]
    sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ

    def __post_init__(self) -> None:
        p = np.asarray(self.pitch_rad, dtype=np.float64).reshape(-1)
        r = np.asarray(self.roll_rad, dtype=np.float64).reshape(-1)
        d = np.broadcast_to(np.asarray(self.dwell_samples), p.shape).astype(np.int64)
        if p.shape != r.shape or p.size == 0:
            raise ValueError("a protocol needs as many pitches as rolls, at least one")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(r))):
            raise ValueError("protocol angles must be finite")
        if np.any(np.abs(p) > np.pi / 2 + 1e-12):
            raise ValueError("protocol pitch must lie within [-90, 90] deg")
        if np.any(d < 1):
            raise ValueError("dwell must be at least one sample per position")
        if not (self.sample_rate_hz > 0 and math.isfinite(self.sample_rate_hz)):
            raise ValueError(f"sample rate must be > 0, got {self.sample_rate_hz}")
        object.__setattr__(self, "pitch_rad", p)
        object.__setattr__(self, "roll_rad", r)
        object.__setattr__(self, "dwell_samples", d.copy())

    def __len__(self) -> int:
        return int(self.pitch_rad.size)

    @property
    def pitch_deg(self) -> Array:
        return np.rad2deg(self.pitch_rad)

    @property
    def roll_deg(self) -> Array:
        return np.rad2deg(self.roll_rad)

    @property
    def total_samples(self) -> int:
        return int(self.dwell_samples.sum())

    def with_dwell(
        self,
        *,
        samples: int | None = None,
        seconds: float | None = None,
        sample_rate_hz: float | None = None,
    ) -> Protocol:
        """The same positions with one dwell for all: ``samples``, or ``seconds`` at the
        (new) sample rate."""
        rate = self.sample_rate_hz if sample_rate_hz is None else sample_rate_hz
        return Protocol(
            name=self.name,
            pitch_rad=self.pitch_rad,
            roll_rad=self.roll_rad,
            dwell_samples=np.full(len(self), _dwell(samples, seconds, rate)),
            sample_rate_hz=rate,
        )


#: Most samples a protocol may ask for: 10^9 rows are about 60 GB of CSV.
MAX_TOTAL_SAMPLES: int = 10**9


def _dwell(samples: int | None, seconds: float | None, rate_hz: float) -> int:
    if samples is not None and seconds is not None:
        raise InputError("give the dwell in samples or in seconds, not both")
    if seconds is not None:
        if not (seconds > 0 and math.isfinite(seconds) and seconds * rate_hz <= MAX_TOTAL_SAMPLES):
            raise InputError(
                f"dwell must be > 0 s and at most {MAX_TOTAL_SAMPLES:.0e} "
                f"samples, got {seconds} s at {rate_hz:g} Hz"
            )
        n = int(round(seconds * rate_hz))
        if n < 1:
            raise InputError(f"a dwell of {seconds} s at {rate_hz} Hz is less than one sample")
        return n
    if samples is None:
        return DEFAULT_SAMPLES_PER_POSITION
    if samples < 1:
        raise InputError(f"dwell must be at least one sample, got {samples}")
    return int(samples)


def paper_pitch(
    *,
    samples: int | None = None,
    seconds: float | None = None,
    sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
) -> Protocol:
    """The paper's pitch sweep: -80 deg to 80 deg in 10 deg steps at roll 0 (Section 4.1)."""
    pitch = np.deg2rad(np.arange(-80.0, 80.0 + 1e-9, 10.0))
    n = _dwell(samples, seconds, sample_rate_hz)
    return Protocol(
        "paper-pitch", pitch, np.zeros_like(pitch), np.full(pitch.size, n), sample_rate_hz
    )


def paper_roll(
    *,
    samples: int | None = None,
    seconds: float | None = None,
    sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
) -> Protocol:
    """The paper's roll sweeps: roll 0 to 360 deg in 10 deg steps at pitch 0, 10, 20, 40
    and 60 deg (Section 4.2)."""
    roll = np.arange(0.0, 360.0 + 1e-9, 10.0)
    pp, rr = np.meshgrid(np.asarray(PAPER_ROLL_SWEEP_PITCHES_DEG), roll, indexing="ij")
    n = _dwell(samples, seconds, sample_rate_hz)
    return Protocol(
        "paper-roll",
        np.deg2rad(pp.ravel()),
        np.deg2rad(rr.ravel()),
        np.full(pp.size, n),
        sample_rate_hz,
    )


def protocol_from_degrees(
    name: str,
    pitch_deg: ArrayLike,
    roll_deg: ArrayLike,
    dwell_samples: ArrayLike,
    sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
) -> Protocol:
    """A protocol from reference angles in degrees."""
    return Protocol(
        name,
        np.deg2rad(np.asarray(pitch_deg, dtype=np.float64)),
        np.deg2rad(np.asarray(roll_deg, dtype=np.float64)),
        np.asarray(dwell_samples, dtype=np.int64),
        sample_rate_hz,
    )


def load_protocol(
    path: str | Path,
    *,
    samples: int | None = None,
    seconds: float | None = None,
    sample_rate_hz: float | None = None,
) -> Protocol:
    """A user protocol from a CSV file (format in the module docstring).

    ``samples`` / ``seconds`` / ``sample_rate_hz`` given here override the file's.

    Raises
    ------
    InputError
        Naming the file, line and column of what is wrong.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: no such protocol file (or use paper-pitch, paper-roll)")
    meta, header, rows = _read_protocol_csv(p)
    rate, default_dwell, per_row = _rate_and_dwell(
        p.name, meta, header, samples, seconds, sample_rate_hz
    )
    pitch, roll, dwell = _positions(p.name, header, rows, default_dwell, per_row)
    total = sum(dwell)
    if total > MAX_TOTAL_SAMPLES:
        raise InputError(
            f"{p.name}: the protocol asks for {total:.3g} samples (about "
            f"{total * 60 / 1e9:.3g} GB of CSV); more than {MAX_TOTAL_SAMPLES:.0e} is a typo in "
            "dwell_samples or dwell_s, or split the run"
        )
    return protocol_from_degrees(p.stem, pitch, roll, dwell, rate)


def _read_protocol_csv(p: Path) -> tuple[dict[str, str], list[str], list[tuple[int, list[str]]]]:
    """The ``# key: value`` metadata, the header's column names and the numbered rows of
    fields; a file without a header, the two angle columns or a position is refused."""
    meta: dict[str, str] = {}
    header: list[str] | None = None
    rows: list[tuple[int, list[str]]] = []
    # a byte-order mark is not a header: read_utf8_text drops it
    text = read_utf8_text(
        p, what="the protocol", hint="save the protocol as UTF-8 CSV", label=p.name
    )
    for line_no, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            key, sep, value = s[1:].partition(":")
            if sep:
                meta[key.strip()] = value.strip()
            continue
        fields = [f.strip() for f in s.split(",")]
        if header is None:
            header = fields
            continue
        rows.append((line_no, fields))
    if header is None:
        raise InputError(f"{p.name}: no header line; expected 'pitch_deg,roll_deg'")
    for col in ("pitch_deg", "roll_deg"):
        if col not in header:
            raise InputError(f"{p.name}: missing column {col}; the file has: {', '.join(header)}")
    if not rows:
        raise InputError(f"{p.name}: no positions")
    return meta, header, rows


def _number(name: str, value: str, line_no: int, col: str) -> float:
    """One finite number of a row, else an InputError naming its line and column."""
    try:
        x = float(value)
    except ValueError:
        raise InputError(
            f"{name}: line {line_no}, column {col}: {value!r} is not a number"
        ) from None
    if not math.isfinite(x):
        raise InputError(f"{name}: line {line_no}, column {col}: {value!r} is not finite")
    return x


def _meta_number(name: str, meta: dict[str, str], key: str) -> float | None:
    """A number of the metadata, None when the key is absent."""
    if key not in meta:
        return None
    try:
        return float(meta[key])
    except ValueError:
        raise InputError(f"{name}: metadata {key}: {meta[key]!r} is not a number") from None


def _rate_and_dwell(
    name: str,
    meta: dict[str, str],
    header: list[str],
    samples: int | None,
    seconds: float | None,
    sample_rate_hz: float | None,
) -> tuple[float, int, bool]:
    """The sampling rate (Hz; the caller's, else the file's, else the default), the default
    dwell (samples) and whether rows may give their own dwell (not when the caller set one)."""
    meta_rate = _meta_number(name, meta, "sample_rate_hz")
    rate = (
        sample_rate_hz
        if sample_rate_hz is not None
        else meta_rate
        if meta_rate is not None
        else DEFAULT_SAMPLE_RATE_HZ
    )
    if not (math.isfinite(rate) and 0 < rate <= 1e6):
        raise InputError(f"{name}: sample_rate_hz must be a number in (0, 1e6] Hz, got {rate:g}")
    if samples is not None or seconds is not None:
        return rate, _named_dwell(name, samples, seconds, rate), False
    ms, mt = _meta_number(name, meta, "dwell_samples"), _meta_number(name, meta, "dwell_s")
    if ms is not None and not (math.isfinite(ms) and ms == int(ms)):
        raise InputError(f"{name}: metadata dwell_samples: {ms:g} is not a whole number")
    default = _named_dwell(name, None if ms is None else int(ms), mt, rate)
    return rate, default, "dwell_samples" in header


def _positions(
    name: str,
    header: list[str],
    rows: list[tuple[int, list[str]]],
    default_dwell: int,
    per_row: bool,
) -> tuple[list[float], list[float], list[int]]:
    """Pitch and roll (deg) and dwell (samples) of each row, each field checked."""
    ip, ir = header.index("pitch_deg"), header.index("roll_deg")
    idw = header.index("dwell_samples") if per_row else -1
    pitch, roll, dwell = [], [], []
    for line_no, fields in rows:
        if len(fields) < len(header) and max(ip, ir) < len(fields):
            fields = fields + [""] * (len(header) - len(fields))  # optional trailing fields
        if len(fields) != len(header):
            raise InputError(
                f"{name}: line {line_no} has {len(fields)} fields, the header {len(header)}"
            )
        th = _number(name, fields[ip], line_no, "pitch_deg")
        if abs(th) > 90:
            raise InputError(
                f"{name}: line {line_no}, column pitch_deg: {th:g} is outside [-90, 90]"
            )
        pitch.append(th)
        roll.append(_number(name, fields[ir], line_no, "roll_deg"))
        if idw >= 0 and fields[idw]:
            d = _number(name, fields[idw], line_no, "dwell_samples")
            if d < 1 or d != int(d):
                raise InputError(
                    f"{name}: line {line_no}, column dwell_samples: {d:g} is "
                    "not a whole number >= 1"
                )
            dwell.append(int(d))
        else:
            dwell.append(default_dwell)
    return pitch, roll, dwell


def _named_dwell(name: str, samples: int | None, seconds: float | None, rate: float) -> int:
    try:
        return _dwell(samples, seconds, rate)
    except InputError as exc:
        raise InputError(f"{name}: {exc}") from None


def get_protocol(
    name_or_path: str | Path,
    *,
    samples: int | None = None,
    seconds: float | None = None,
    sample_rate_hz: float | None = None,
) -> Protocol:
    """``"paper-pitch"``, ``"paper-roll"`` or a protocol file."""
    name = str(name_or_path)
    rate = DEFAULT_SAMPLE_RATE_HZ if sample_rate_hz is None else sample_rate_hz
    if name == "paper-pitch":
        return paper_pitch(samples=samples, seconds=seconds, sample_rate_hz=rate)
    if name == "paper-roll":
        return paper_roll(samples=samples, seconds=seconds, sample_rate_hz=rate)
    return load_protocol(
        name_or_path, samples=samples, seconds=seconds, sample_rate_hz=sample_rate_hz
    )
