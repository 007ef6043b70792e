"""The devices of a fleet: from a root folder (one folder per device) or a manifest.

ROOT layout: ``ROOT/<device id>/`` holds the device's recordings (``*.csv``, ``*.parquet``,
taken in name order, which must be time order), and optionally ``calibration.json`` (a
:class:`~inclino.calibration.CalibrationResult`) and ``sensor.toml`` (a sensor-model file,
e.g. from ``inclino characterize``; a catalog part is named in a manifest or by
``--sensor``). Files at the top of ROOT (such as a
simulation's ``truth.json``) and folders whose name starts with ``.`` are ignored.

Manifest (``fleet.toml``), paths relative to the manifest's folder::

    [devices.bridge-pier-3]
    files = ["pier3/2026-01.parquet", "pier3/2026-02.parquet"]
    calibration = "pier3/calibration.json"      # optional
    sensor = "ADXL355"                          # a catalog part or a .toml model; optional
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..calibration import CalibrationResult
from ..errors import InputError
from ..io.text import read_utf8_text
from ..sensor import load_sensor

__all__ = ["DeviceSpec", "find_devices", "load_device_models", "read_manifest"]

_RECORDING_SUFFIXES = (".csv", ".parquet", ".pq")
_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


@dataclass(frozen=True)
class DeviceSpec:
    """One device: its id, recordings in time order, calibration and sensor-model sources."""

    device: str
    files: tuple[Path, ...]
    calibration: Path | None = None
    sensor: str | None = None


def _check_id(device: str, where: str) -> str:
    if not _ID_RE.match(device):
        raise InputError(
            f"{where}: device id {device!r} must be letters, digits, '.', '_' or '-' "
            "(it names a Parquet partition)"
        )
    return device


def find_devices(root: str | Path) -> list[DeviceSpec]:
    """The devices of a root folder (module docstring), sorted by id."""
    r = Path(root)
    if not r.is_dir():
        raise InputError(f"{r}: no such folder (give the fleet's root: one folder per device)")
    out: list[DeviceSpec] = []
    for folder in sorted(p for p in r.iterdir() if p.is_dir() and not p.name.startswith(".")):
        files = tuple(
            sorted(
                p
                for p in folder.iterdir()
                if p.is_file() and p.suffix.lower() in _RECORDING_SUFFIXES
            )
        )
        cal = folder / "calibration.json"
        sensor = folder / "sensor.toml"
        out.append(
            DeviceSpec(
                device=_check_id(folder.name, str(r)),
                files=files,
                calibration=cal if cal.is_file() else None,
                sensor=str(sensor) if sensor.is_file() else None,
            )
        )
    if not out:
        raise InputError(f"{r}: holds no device folder (one folder per device, named by its id)")
    return out


def read_manifest(path: str | Path) -> list[DeviceSpec]:
    """The devices named by a ``fleet.toml`` manifest (module docstring)."""
    p = Path(path)
    text = read_utf8_text(p, what="the manifest", hint="save the manifest as UTF-8")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{p}: not a valid TOML manifest ({exc})") from None
    devices = data.get("devices")
    if not isinstance(devices, dict) or not devices:
        raise InputError(f"{p}: needs a [devices.ID] table per device")
    base = p.parent
    out: list[DeviceSpec] = []
    for dev, entry in sorted(devices.items()):
        where = f"{p}: [devices.{dev}]"
        _check_id(dev, str(p))
        if not isinstance(entry, dict):
            raise InputError(f"{where} must be a table")
        unknown = sorted(set(entry) - {"files", "calibration", "sensor"})
        if unknown:
            raise InputError(
                f"{where}: unknown key(s) {unknown}; known: files, calibration, sensor"
            )
        files = entry.get("files")
        if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
            raise InputError(f"{where}: files must be a list of paths")
        cal = entry.get("calibration")
        sensor = entry.get("sensor")
        for key, value in (("calibration", cal), ("sensor", sensor)):
            if value is not None and not isinstance(value, str):
                raise InputError(f"{where}: {key} must be text")
        sensor_ref = None
        if sensor is not None:
            sensor_ref = str(base / sensor) if sensor.lower().endswith(".toml") else sensor
        out.append(
            DeviceSpec(
                device=dev,
                files=tuple(base / f for f in files),
                calibration=None if cal is None else base / cal,
                sensor=sensor_ref,
            )
        )
    return out


def load_device_models(
    spec: DeviceSpec, *, default_sensor: str | None
) -> tuple[str, CalibrationResult | None]:
    """The sensor-model reference (checked to load) and the calibration of one device
    (InputError naming the device when either is wrong or the sensor is missing)."""
    ref = spec.sensor if spec.sensor is not None else default_sensor
    if ref is None:
        raise InputError(
            f"device {spec.device}: no sensor model (add sensor.toml beside its recordings, "
            "name one in the manifest, or give --sensor)"
        )
    try:
        load_sensor(ref)
    except InputError as exc:
        raise InputError(f"device {spec.device}: {exc}") from None
    cal = None
    if spec.calibration is not None:
        try:
            cal = CalibrationResult.load(spec.calibration)
        except (InputError, OSError) as exc:
            raise InputError(f"device {spec.device}: {spec.calibration.name}: {exc}") from None
    return ref, cal
