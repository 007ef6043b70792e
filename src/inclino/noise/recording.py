"""Noise of a recorded sensor, file to answer: what ``inclino characterize`` does, as an API.

:func:`read_static_segments` reads a recording and keeps its static runs (found, or given as
named sections); :func:`characterize_readings` fits the Allan model to them, builds the sensor
model and answers the averaging question at an attitude; :func:`write_characterization` saves
the sensor model, the Allan figure and the JSON into a folder.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..io.atomic import atomic_folder, write_text_atomic
from ..io.jsonio import json_safe
from ..io.recording import Recording, max_rows_in_memory, read_recording, sample_rate_hz
from ..io.rows import fill_rows, keep_rows
from ..sensor.model import SensorModel
from ..units import deg_to_rad, rad_to_deg
from .averaging import (
    AllanModel,
    AveragingCurve,
    AveragingTarget,
    averaging_curve,
    averaging_time_for,
)
from .characterize import Characterization, characterize
from .segments import MIN_STATIC_S, MIN_STATIC_SAMPLES, StaticSegments, find_static_segments

__all__ = [
    "MIN_FIT_SAMPLES",
    "NoiseStudy",
    "StaticReadings",
    "characterize_readings",
    "read_static_segments",
    "split_at_gaps",
    "time_backwards_note",
    "write_characterization",
]

#: Fewest samples the longest static run must hold for the Allan fit.
MIN_FIT_SAMPLES = 16
#: Beyond this |pitch| (rad) the recording's own attitude leaves roll undefined: the averaging
#: answer is then given level.
_STEEP_PITCH_RAD = math.radians(80.0)


def split_at_gaps(row: NDArray[Any], t: NDArray[Any] | None, rate_hz: float) -> list[slice]:
    """Contiguous runs of samples, given their file line numbers ``row`` (n,) and times
    ``t`` (n,) in s: a skipped row, a time step > 1.5 / ``rate_hz`` (Hz), or time that does
    not increase (a clock reset, a joined file) starts a new run."""
    n = row.size
    breaks = np.diff(row) != 1
    if t is not None and n > 1:
        dt = np.diff(t)
        breaks |= (dt > 1.5 / rate_hz) | ~(dt > 0)
    edges = np.concatenate(([0], np.flatnonzero(breaks) + 1, [n]))
    return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def time_backwards_note(rec: Any, name: str, consequence: str) -> str | None:
    """How many samples have a time ``t`` (s) that does not increase (a clock reset, files
    joined), with the first one, as one note; None if t always increases (or is absent)."""
    t = getattr(rec, "t", None)
    if t is None or t.size < 2:
        return None
    back = np.flatnonzero(~(np.diff(t) > 0))
    if not back.size:
        return None
    i = int(back[0]) + 1
    return (
        f"{name}: time t does not increase {back.size} times (first: line {int(rec.row[i])}, "
        f"t {t[i - 1]:.9g} -> {t[i]:.9g} s); {consequence}"
    )


@dataclass(frozen=True)
class StaticReadings:
    """The static runs of one recording.

    Attributes
    ----------
    path : Path
        The recording.
    segments_g : list of ndarray, each (n_i, 3), g
        The static runs (none split by a gap, none shorter than the floor).
    temperatures_c : list of ndarray (n_i,), degC, or None
        The temperature of each run, when the recording has one.
    rate_hz : float
        Sampling rate (:func:`inclino.io.recording.sample_rate_hz`).
    description : str
        The source, with what was skipped or not joined.
    found : StaticSegments or None
        What the static detection found (None: the sections were given).
    fill_note : str or None
        Rows that read exactly (0, 0, 0) (a logger's fill value) and were skipped.
    """

    path: Path
    segments_g: list[NDArray[np.float64]]
    temperatures_c: list[NDArray[np.float64]] | None
    rate_hz: float
    description: str
    found: StaticSegments | None
    fill_note: str | None = None


def _without_fill(rec: Recording, name: str) -> tuple[Recording, str | None]:
    """``rec`` without rows reading exactly (0, 0, 0) (a fill value, never a reading at
    rest), and the note that counts them."""
    zero = fill_rows(rec.accel)
    if not zero.any():
        return rec, None
    note = (
        f"{name}: {int(zero.sum())} rows skipped: ax, ay, az all "
        f"exactly 0 (a fill value; first: line {int(rec.row[int(np.argmax(zero))])})"
    )
    return keep_rows(rec, ~zero), note


def read_static_segments(
    path: str | Path,
    *,
    unit: str | None = None,
    counts_per_g: float | None = None,
    rate_hz: float | None = None,
    accel_columns: tuple[str, str, str] | None = None,
    time_column: str | None = None,
    header: bool = True,
    sections: str | Path | None = None,
    use: Sequence[str] | None = None,
    init_static_s: float = 2.0,
    min_static_s: float = MIN_STATIC_S,
) -> StaticReadings:
    """The static runs of a recording, in g.

    ``sections`` is a JSON file ``{"name": {"start": i, "end": j}, ...}`` of sample indices
    (end exclusive); ``use`` a subset of its names. Without it the static segments are found
    (:func:`inclino.noise.segments.find_static_segments`, the first ``init_static_s``
    seconds at rest setting the threshold), none shorter than ``min_static_s`` (s); given
    sections are taken as static, their runs of fewer than MIN_STATIC_SAMPLES samples left
    out. Every segment is split where the recording has a gap (:func:`split_at_gaps`).
    Rows reading exactly (0, 0, 0) are skipped and counted (``fill_note``). No segment left
    raises :class:`~inclino.errors.InputError`.
    """
    path = Path(path)
    rec = read_recording(  # the Allan deviation needs every sample: held, up to a limit
        path,
        max_rows=max_rows_in_memory(),
        unit=unit,
        counts_per_g=counts_per_g,
        accel_columns=accel_columns,
        time_column=time_column,
        header=header,
    )
    rate = sample_rate_hz(rec, rate_hz)
    rec, fill_note = _without_fill(rec, path.name)
    time_note = time_backwards_note(rec, path.name, "each starts a new segment")  # not joined
    accel = rec.accel_g()
    temp = rec.temperature_c
    chosen: list[tuple[str, slice]]
    found: StaticSegments | None
    if sections is not None:
        from ..calibration.six_position import read_section_file

        ranges = read_section_file(sections, list(use) if use else None)
        wanted = list(ranges)
        chosen = []
        for name, (a, b) in ranges.items():
            if b > rec.n:
                raise InputError(
                    f"{sections}: section {name!r} [{a}, {b}) is outside the {rec.n} samples"
                )
            chosen.append((name, slice(a, b)))
        described = f"{path.name} sections {','.join(wanted)}"
        found = None
    else:
        if use:
            raise InputError("--use needs --sections FILE.json")
        try:
            found = find_static_segments(
                accel, rate, init_static_s=init_static_s, min_static_s=min_static_s
            )
        except InputError as exc:
            raise InputError(f"{path.name}: {exc}") from None
        chosen = [
            (f"static {k}", slice(a, b)) for k, (a, b) in enumerate(zip(found.starts, found.ends))
        ]
        described = path.name
    # Found segments are already at least min_static_s long; given sections are taken as
    # static, and only the sample floor applies to their runs.
    min_n = MIN_STATIC_SAMPLES if found is None else max(int(round(min_static_s * rate)), 1)
    segs: list[NDArray[np.float64]] = []
    temps: list[NDArray[np.float64]] | None = [] if temp is not None else None
    longest = 0
    for _, sl in chosen:
        sub_t = None if rec.t is None else rec.t[sl]
        for run in split_at_gaps(rec.row[sl], sub_t, rate):
            seg = accel[sl][run]
            longest = max(longest, seg.shape[0])
            if seg.shape[0] < min_n:
                continue
            segs.append(seg)
            if temps is not None and temp is not None:
                temps.append(temp[sl][run])
    if not segs:
        if found is not None:
            need, what = f"{min_static_s:g} s", found.describe()
        else:
            need, what = f"{min_n} samples", f"the longest section run has {longest}"
        why = f"; {time_note.removeprefix(path.name + ': ')}" if time_note else ""
        raise InputError(
            f"{path.name}: not characterised: no static segment of at least {need} to read "
            f"noise from ({what}{why}); record the sensor at rest for longer"
        )
    if rec.skipped:
        described += f" ({rec.skipped.describe()})"
    if time_note:  # reported with the result, never joined silently
        described += f" ({time_note.removeprefix(path.name + ': ')})"
    return StaticReadings(path, segs, temps, rate, described, found, fill_note)


@dataclass(frozen=True)
class NoiseStudy:
    """A recording's noise terms, the sensor model they give, and the averaging answer.

    Attributes
    ----------
    readings : StaticReadings
    characterization : Characterization
    sensor : SensorModel
        The recording's terms, the base part's where the recording cannot tell them.
    allan_model : AllanModel
    pitch_rad, roll_rad : float
        The attitude of the averaging answer.
    curve : AveragingCurve
        Random tilt error against averaging time at that attitude (one sample to
        max(1e4 s, 10 x the longest segment)).
    target : AveragingTarget or None
        The averaging time for the target, when one was given.
    attitude_note : str or None
        Why the answer is given level instead of at the recording's attitude.
    """

    readings: StaticReadings
    characterization: Characterization
    sensor: SensorModel
    allan_model: AllanModel
    pitch_rad: float
    roll_rad: float
    curve: AveragingCurve
    target: AveragingTarget | None
    attitude_note: str | None

    @property
    def observed_s(self) -> float:
        """The longest averaging time the recording observes: half its longest segment (s)."""
        return float(self.characterization.longest_segment_s / 2.0)

    def decade_curve(self) -> AveragingCurve:
        """The averaging curve at one sample and at each decade 0.01 s to 1e4 s above
        1.5 samples (for a table)."""
        rate_hz = self.readings.rate_hz
        tau = np.concatenate(([1.0 / rate_hz], 10.0 ** np.arange(-2, 5)))
        tau = np.unique(np.concatenate((tau[:1], tau[1:][tau[1:] >= 1.5 / rate_hz])))
        return averaging_curve(
            self.allan_model, tau, pitch_rad=self.pitch_rad, roll_rad=self.roll_rad
        )

    def averaging_dict(self) -> dict[str, Any]:
        """The averaging answer as JSON-ready values (degrees, seconds)."""
        curve, target = self.curve, self.target
        out: dict[str, Any] = {
            "pitch_deg": float(rad_to_deg(curve.pitch_rad)),
            "roll_deg": float(rad_to_deg(curve.roll_rad)),
            "longest_observed_tau_s": self.observed_s,
            "optimal_tau_s": {
                "pitch": float(curve.optimal_tau_s[0]),
                "roll": float(curve.optimal_tau_s[1]),
            },
            "best_std_deg": {
                "pitch": float(rad_to_deg(curve.best_std_rad[0])),
                "roll": float(rad_to_deg(curve.best_std_rad[1])),
            },
            "floor_std_deg": {
                "pitch": float(rad_to_deg(curve.floor_std_rad[0])),
                "roll": float(rad_to_deg(curve.floor_std_rad[1])),
            },
            "curve": {
                "tau_s": curve.tau_s.tolist(),
                "pitch_std_deg": rad_to_deg(curve.pitch_std_rad).tolist(),
                "roll_std_deg": rad_to_deg(curve.roll_std_rad).tolist(),
            },
        }
        if target is not None:
            out["target"] = {
                "target_deg": float(rad_to_deg(target.target_rad)),
                "k_sigma": target.k_sigma,
                "tau_s": {
                    "pitch": float(target.tau_s[0]),
                    "roll": float(target.tau_s[1]),
                    "both": target.both_tau_s,
                },
                "reachable": {
                    "pitch": bool(target.reachable[0]),
                    "roll": bool(target.reachable[1]),
                },
                "limit": {"pitch": target.limit[0], "roll": target.limit[1]},
                "best_deg": {
                    "pitch": float(rad_to_deg(target.best_rad[0])),
                    "roll": float(rad_to_deg(target.best_rad[1])),
                },
            }
        return out

    def to_dict(self) -> dict[str, Any]:
        """The characterisation, the averaging answer and the sensor model (JSON-ready)."""
        return {
            "characterization": self.characterization.to_dict(),
            "averaging": self.averaging_dict(),
            "sensor_model": self.sensor.to_dict(),
        }


def characterize_readings(
    readings: StaticReadings,
    *,
    confidence: float = 0.95,
    tau_min_s: float | None = None,
    base: SensorModel | str | None = None,
    name: str | None = None,
    pitch_deg: float | None = None,
    roll_deg: float | None = None,
    target_deg: float | None = None,
    k_sigma: float = 1.0,
) -> NoiseStudy:
    """Fit the Allan model to the static readings and answer the averaging question.

    The terms (:func:`inclino.noise.characterize.characterize`, intervals at ``confidence``,
    the fit from ``tau_min_s`` s when given) become a sensor model named ``name`` (default:
    ``base``'s, else the file's stem), ``base``'s terms where the recording cannot tell
    (``base`` a sensor model, or a catalog part or model file to load). The
    averaging curve is taken at ``pitch_deg``/``roll_deg`` (deg; default the first segment's
    mean attitude, atan2; level when that pitch exceeds 80 deg, noted); with ``target_deg``
    (deg, at ``k_sigma`` standard deviations) the averaging time that reaches it.
    """
    segs, rate = readings.segments_g, readings.rate_hz
    file = readings.path
    if max(s.shape[0] for s in segs) < MIN_FIT_SAMPLES:
        raise InputError(
            f"{file}: the longest static run has fewer than {MIN_FIT_SAMPLES} samples: "
            "nothing to fit"
        )
    try:
        char = characterize(
            segs,
            rate,
            temperature_c=readings.temperatures_c,
            confidence=confidence,
            tau_range_s=None if tau_min_s is None else (tau_min_s, math.inf),
            source=readings.description,
        )
    except InputError as exc:
        raise InputError(f"{file}: {exc}") from None
    if isinstance(base, str):
        from ..sensor.io import load_sensor

        base = load_sensor(base)
    model_name = name or (base.name if base is not None else file.stem)
    sensor = char.to_sensor_model(base, name=model_name)
    allan_model = AllanModel.from_sensor(sensor)

    # Attitude: the one given, else the recording's mean (the first segment's).
    mean = np.mean(segs[0], axis=0)
    from ..tilt import pitch_atan2, roll_atan2

    pitch = float(deg_to_rad(pitch_deg)) if pitch_deg is not None else float(pitch_atan2(mean))
    roll = float(deg_to_rad(roll_deg)) if roll_deg is not None else float(roll_atan2(mean))
    attitude_note = None
    if pitch_deg is None and abs(pitch) > _STEEP_PITCH_RAD:
        attitude_note = (
            f"the recording's attitude (pitch {math.degrees(pitch):.1f} deg) leaves roll "
            "undefined: averaging shown level; give --pitch/--roll"
        )
        pitch = 0.0
        roll = roll if roll_deg is not None else 0.0
    if not abs(pitch) < math.radians(89.9):
        raise InputError(
            "roll is undefined at pitch +-90 deg: give --pitch below 90 for the averaging answer"
        )
    tau = np.geomspace(1.0 / rate, max(1e4, 10 * char.longest_segment_s), 120)
    curve = averaging_curve(allan_model, tau, pitch_rad=pitch, roll_rad=roll)
    target = None
    if target_deg is not None:
        target = averaging_time_for(
            allan_model,
            float(deg_to_rad(target_deg)),
            k_sigma=k_sigma,
            pitch_rad=pitch,
            roll_rad=roll,
        )
    return NoiseStudy(
        readings, char, sensor, allan_model, pitch, roll, curve, target, attitude_note
    )


def write_characterization(
    study: NoiseStudy,
    out_dir: str | Path,
    *,
    force: bool = False,
    inputs: Sequence[Any] = (),
) -> list[Path]:
    """Write ``NAME.toml`` (the sensor model, NAME made safe for a file name), the Allan
    figure and ``characterization.json`` into ``out_dir`` at once
    (:func:`inclino.io.atomic.atomic_folder`: never over ``inputs``, an existing folder only
    with ``force``); the paths written."""
    from ..sensor.io import save_sensor
    from .figure import save_adev_figure

    out_dir = Path(out_dir)
    model_name = study.sensor.name
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in model_name) or "sensor"
    safe = safe.lstrip(".") or "sensor"  # never a hidden file, never '..'
    with atomic_folder(out_dir, force=force, inputs=tuple(inputs)) as tmp:
        paths = [save_sensor(study.sensor, tmp / f"{safe}.toml")]
        paths += save_adev_figure(
            study.characterization, tmp, curve=study.curve, target=study.target
        )
        write_text_atomic(
            tmp / "characterization.json",
            json.dumps(json_safe(study.to_dict()), indent=2),
            force=True,
        )
        paths.append(tmp / "characterization.json")
        return [out_dir / Path(p).relative_to(tmp) for p in paths]
