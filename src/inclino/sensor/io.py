"""Sensor-model files: ``load_sensor(name_or_path)`` and ``save_sensor(model, path)``.

A sensor-model file is TOML (read with the standard library's :mod:`tomllib`, data only)::

    format = "inclino-sensor-model"
    format_version = 1

    [sensor]
    name = "my-part"
    bias_g = [0.001, -0.002, 0.0005]          # g_n
    noise_density_g_per_rthz = [2.5e-4, 2.5e-4, 3.5e-4]
    bandwidth_hz = 50.0
    misalignment = [[0, 1e-3, 0], [0, 0, 0], [0, 0, 0]]
    notes = ["bias from a six-position calibration, 2026-12-14"]

    [sensor.adc]                                # analog parts only
    bits = 12
    vref_v = 3.0
    sensitivity_mv_per_g = 174.0
    zero_g_voltage_v = 1.5

The keys under ``[sensor]`` are the fields of :class:`~inclino.sensor.model.SensorModel`,
units in their names; absent keys take the field's default (no error term).
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..io.atomic import write_text_atomic
from ..io.jsonio import whole_count
from .model import SensorModel

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "load_sensor",
    "save_sensor",
    "sensor_from_toml",
    "sensor_to_toml",
]

FORMAT = "inclino-sensor-model"
FORMAT_VERSION = 1


def _toml_value(v: Any, where: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"{where}: cannot write a non-finite number {v!r}")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x, where) for x in v) + "]"
    raise TypeError(f"{where}: cannot write {type(v).__name__} to TOML")


def sensor_to_toml(model: SensorModel) -> str:
    """The TOML text of a sensor model (see the module docstring)."""
    data = model.to_dict()
    adc = data.pop("adc", None)
    lines = [
        "# inclino sensor model: units are in the key names (g = g_n = 9.80665 m/s^2)",
        f"format = {_toml_value(FORMAT, 'format')}",
        f"format_version = {FORMAT_VERSION}",
        "",
        "[sensor]",
    ]
    lines += [f"{k} = {_toml_value(v, k)}" for k, v in data.items()]
    if adc is not None:
        lines += ["", "[sensor.adc]"]
        lines += [f"{k} = {_toml_value(v, 'adc.' + k)}" for k, v in adc.items()]
    return "\n".join(lines) + "\n"


def sensor_from_toml(text: str, *, source: str = "sensor file") -> SensorModel:
    """Parse the TOML text of a sensor model; InputError names the file and the problem."""
    try:
        doc = tomllib.loads(text.removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not valid TOML ({exc})") from None
    except RecursionError:
        raise InputError(f"{source}: nested too deeply to be a sensor-model file") from None
    if doc.get("format") != FORMAT:
        raise InputError(f"{source}: not a sensor-model file (expected format = {FORMAT!r})")
    version = doc.get("format_version")
    if version != FORMAT_VERSION:
        raise InputError(
            f"{source}: format_version {repr(version)[:30]} is not supported (this inclino reads "
            f"{FORMAT_VERSION})"
        )
    sensor = doc.get("sensor")
    if not isinstance(sensor, dict):
        raise InputError(f"{source}: the [sensor] table is missing")
    for key, value in sensor.items():
        problem = _field_problem(key, value)
        if problem:
            raise InputError(f"{source}: [sensor] {key} {problem}")
    try:
        return SensorModel.from_dict(sensor)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{source}: [sensor]: {exc}") from None


#: Largest magnitude of a sensor-model number: beyond it a value is a typo, and the error
#: budget's products of such values overflow float64.
MAX_ABS_VALUE: float = 1e12
_TEXT_FIELDS = ("name",)
#: Counts: whole numbers (``output_bits = 12.5`` was once read as 12, NaN as a traceback).
_COUNT_FIELDS = ("output_bits", "bits")


def _field_problem(key: str, value: Any) -> str | None:
    """Why a [sensor] value is unusable, or None: numbers (not booleans, not text) nested
    at most two deep, each within :data:`MAX_ABS_VALUE`; ``name`` text; ``notes`` text."""
    if key in _TEXT_FIELDS:
        return None if isinstance(value, str) else f"must be text, got {value!r}"[:200]
    if key == "notes":
        ok = isinstance(value, list) and all(isinstance(v, str) for v in value)
        return None if ok else "must be a list of text"
    if key == "adc":
        if not isinstance(value, dict):
            return "must be a table"
        for k, v in value.items():
            problem = _field_problem(k, v)
            if problem:
                return f"{k} {problem}"
        return None

    def numbers(x: Any, depth: int) -> bool:
        if isinstance(x, bool):
            return False
        if isinstance(x, int | float):
            return True
        return isinstance(x, list) and depth < 2 and all(numbers(v, depth + 1) for v in x)

    if not numbers(value, 0):
        return f"must be a number or a list of numbers, got {value!r}"[:200]

    def flat(x: Any) -> list[float]:  # never float(): a 400-digit integer would overflow
        return [x] if not isinstance(x, list) else [v for y in x for v in flat(y)]

    if key in _COUNT_FIELDS:
        try:
            whole_count(value, "")
        except InputError:
            return f"must be a whole number, got {value!r}"[:200]
    if any(abs(v) > MAX_ABS_VALUE for v in flat(value)):
        return f"has a value beyond {MAX_ABS_VALUE:g}: is it a typo?"
    return None


def save_sensor(model: SensorModel, path: str | Path) -> Path:
    """Write ``model`` to a TOML sensor-model file; returns the path."""
    p = Path(path)
    write_text_atomic(p, sensor_to_toml(model), force=True)  # atomic; replaces
    return p


def load_sensor(name_or_path: str | Path, **part_options: Any) -> SensorModel:
    """A sensor model from a ``.toml`` sensor-model file or a catalog part's name.

    Parameters
    ----------
    name_or_path : str or Path
        A path to an existing file (or any name ending in ``.toml``), else a part name
        looked up in the catalog (case and punctuation ignored).
    **part_options
        For a catalog part: keyword options of
        :func:`~inclino.sensor.from_part.sensor_from_part` (``bandwidth_hz``,
        ``temperature_c``, ``adc_bits`` ...).

    Raises
    ------
    InputError
        Unreadable or invalid file, or no such part (the message lists close names).
    """
    p = Path(name_or_path)
    if str(name_or_path).lower().endswith(".toml") or p.is_file():
        try:
            text = p.read_bytes().decode("utf-8")
        except OSError as exc:
            raise InputError(f"{p}: cannot read the sensor-model file ({exc.strerror})") from None
        except UnicodeDecodeError as exc:
            raise InputError(
                f"{p}: not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset "
                f"{exc.start}): save the sensor-model file as UTF-8"
            ) from None
        model = sensor_from_toml(text, source=str(p))
        if part_options:
            try:
                model = model.at(**{k: v for k, v in part_options.items() if v is not None})
            except TypeError as exc:
                raise InputError(f"{p}: {exc}") from None
        return model
    from .catalog import load_catalog
    from .from_part import sensor_from_part

    part = load_catalog().get(str(name_or_path))
    return sensor_from_part(part, **part_options)
