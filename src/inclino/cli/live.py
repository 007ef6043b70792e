"""``inclino live``: the instrument's frames (or text samples) read, shown and recorded live."""

from __future__ import annotations

import contextlib
import math
import os
import select
import shlex
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from types import FrameType
from typing import Any, TextIO

import click

from ..errors import InputError
from ..firmware.chain import FirmwareConfig
from ..firmware.header import FirmwareCalibration, load_firmware_calibration
from ..firmware.live import (
    HostTilt,
    LiveDecoder,
    LiveRecord,
    LiveStats,
    RateMeter,
    Recorder,
    flag_names,
)
from ._options import FloatTriple, force_option

__all__ = ["command"]

_READ_CHUNK = 4096
_POLL_S = 0.1
_RETRY_S = 0.5
_VIEW_PERIOD_S = 0.1


class Disconnected(Exception):
    """The source went away (a port unplugged); it may come back."""


class EndOfStream(Exception):
    """The source has no more data (a file's end, a process that exited)."""


class _Port:
    """A serial port (pyserial), reopened after a disconnect."""

    def __init__(self, device: str, baud: int) -> None:
        self.device, self.baud = device, baud
        self.label = f"port {device} at {baud} baud"
        self._dev: Any = None

    def open(self) -> None:
        import serial  # pyserial

        try:
            self._dev = serial.Serial(self.device, baudrate=self.baud, timeout=_POLL_S)
        except (serial.SerialException, ValueError, OSError) as exc:
            raise Disconnected(f"cannot open {self.device}: {exc}") from None

    def read(self) -> bytes:
        import serial

        try:
            data: bytes = self._dev.read(_READ_CHUNK)
        except (serial.SerialException, OSError) as exc:
            self.close()
            raise Disconnected(f"{self.device}: {exc}") from None
        return data

    def close(self) -> None:
        if self._dev is not None:
            with contextlib.suppress(Exception):
                self._dev.close()
            self._dev = None


class _File:
    """A file, read to its end."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.label = f"file {path}"
        self._fh: Any = None

    def open(self) -> None:
        try:
            self._fh = self.path.open("rb")
        except OSError as exc:
            raise InputError(f"cannot read {self.path}: {exc.strerror or exc}") from None

    def read(self) -> bytes:
        data: bytes = self._fh.read(_READ_CHUNK)
        if not data:
            raise EndOfStream(f"end of {self.path}")
        return data

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


class _Command:
    """A process's standard output (e.g. QEMU running the firmware image)."""

    def __init__(self, cmd: str) -> None:
        try:
            self.argv = shlex.split(cmd)
        except ValueError as exc:
            raise InputError(f"--command {cmd!r}: {exc}") from None
        if not self.argv:
            raise InputError("--command is empty")
        self.label = f"command {Path(self.argv[0]).name}"
        self._proc: subprocess.Popen[bytes] | None = None

    def open(self) -> None:
        try:
            self._proc = subprocess.Popen(
                self.argv,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
            )
        except OSError as exc:
            raise InputError(f"cannot run {self.argv[0]}: {exc.strerror or exc}") from None

    def read(self) -> bytes:
        assert self._proc is not None and self._proc.stdout is not None
        out = self._proc.stdout.fileno()
        ready, _, _ = select.select([out], [], [], _POLL_S)
        if not ready:
            return b""
        data = os.read(out, _READ_CHUNK)
        if data:
            return data
        status = self._proc.wait()
        err = self._proc.stderr.read().decode(errors="replace").strip() if self._proc.stderr else ""
        tail = f": {err.splitlines()[-1]}" if err and status != 0 else ""
        raise EndOfStream(f"{self.argv[0]} exited with status {status}{tail}")

    def close(self) -> None:
        p = self._proc
        if p is None:
            return
        if p.poll() is None:
            p.terminate()
            try:
                p.wait(timeout=2.0)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for fh in (p.stdout, p.stderr):
            if fh is not None:
                fh.close()
        self._proc = None


def _fmt(x: float, width: int, decimals: int) -> str:
    return f"{x:{width}.{decimals}f}" if math.isfinite(x) else f"{'-':>{width}}"


class _View:
    """One line per update (no terminal), or a block of lines rewritten in place."""

    def __init__(self, out: TextIO, *, in_place: bool, label: str) -> None:
        self.out, self.in_place, self.label = out, in_place, label
        self._shown = 0
        self._lines: list[str] = []
        self._last = 0.0

    def message(self, text: str) -> None:
        """A line above the view (the view is redrawn below it)."""
        if self.in_place and self._shown:
            self.out.write(f"\x1b[{self._shown}F\x1b[J")
        self.out.write(f"inclino live: {text}\n")
        if self.in_place and self._shown:
            self.out.write("".join(f"\x1b[2K{x}\n" for x in self._lines))
        self.out.flush()

    def update(
        self,
        last: LiveRecord | None,
        new: list[LiveRecord],
        stats: LiveStats,
        *,
        rate_hz: float,
        elapsed_s: float,
        disconnects: int,
        recorder: Recorder | None,
        force: bool = False,
    ) -> None:
        if not self.in_place:
            for r in new:
                self.out.write(self._line(r, stats, rate_hz) + "\n")
            if new:
                self.out.flush()
            return
        now = time.monotonic()
        if not force and now - self._last < _VIEW_PERIOD_S:
            return
        self._last = now
        d = stats.decoder
        lines = [f"inclino live  {self.label}  {elapsed_s:7.1f} s"]
        if last is None:
            lines += ["  waiting for frames ...", "", ""]
        else:
            lines += [
                f"  pitch {_fmt(last.pitch_deg, 10, 4)} deg  +/- {_fmt(last.sigma_pitch_deg, 8, 5)}",
                f"  roll  {_fmt(last.roll_deg, 10, 4)} deg  +/- {_fmt(last.sigma_roll_deg, 8, 5)}",
                f"  flags {flag_names(last.flags)}   seq {last.seq}   n {last.n_samples}"
                f"   {last.source}",
            ]
        lines += [
            f"  frames {stats.records} ({d.binary_frames} binary, {d.ascii_frames} ascii, "
            f"{stats.text_blocks} text)   {rate_hz:5.1f} frames/s",
            f"  dropped {d.dropped_frames}   CRC failures {d.crc_failures}   malformed "
            f"{d.malformed}   restarts {d.sequence_restarts}   disconnects {disconnects}",
            f"  recording {recorder.path} ({recorder.rows} rows)"
            if recorder is not None
            else "  not recording (--out FILE)",
        ]
        up = f"\x1b[{self._shown}F" if self._shown else "\x1b[?25l"
        self.out.write(up + "".join(f"\x1b[2K{x}\n" for x in lines))
        self.out.flush()
        self._shown = len(lines)
        self._lines = lines

    @staticmethod
    def _line(r: LiveRecord, stats: LiveStats, rate_hz: float) -> str:
        d = stats.decoder
        return (
            f"t={r.host_time_s:.3f}s {r.source} seq={r.seq} pitch={_fmt(r.pitch_deg, 0, 4)} "
            f"roll={_fmt(r.roll_deg, 0, 4)} sd_pitch={_fmt(r.sigma_pitch_deg, 0, 5)} "
            f"sd_roll={_fmt(r.sigma_roll_deg, 0, 5)} flags={flag_names(r.flags)} "
            f"n={r.n_samples} rate={rate_hz:.1f}/s dropped={d.dropped_frames} "
            f"crc={d.crc_failures}"
        )

    def close(self) -> None:
        if self.in_place and self._shown:
            self.out.write("\x1b[?25h")
            self.out.flush()


@contextlib.contextmanager
def _stop_on_signals(stop: list[bool]) -> Iterator[None]:
    """Ctrl-C (SIGINT) and SIGTERM set ``stop[0]``: the loop ends between two reads, so the
    recording is never cut inside a row."""

    def handler(signum: int, frame: FrameType | None) -> None:
        stop[0] = True

    sigs = (signal.SIGINT, signal.SIGTERM)
    try:
        old = [signal.signal(s, handler) for s in sigs]
    except ValueError:  # not the main thread: Ctrl-C stays a KeyboardInterrupt
        yield
        return
    try:
        yield
    finally:
        for s, h in zip(sigs, old, strict=True):
            signal.signal(s, h)


def _summary(stats: LiveStats, disconnects: int, recorder: Recorder | None) -> str:
    d = stats.decoder
    rec = f", {recorder.rows} recorded in {recorder.path}" if recorder is not None else ""
    return (
        f"{stats.records} frames ({d.binary_frames} binary, {d.ascii_frames} ascii, "
        f"{stats.text_blocks} text blocks of {stats.text_samples} samples){rec}; "
        f"{d.dropped_frames} dropped, {d.crc_failures} CRC failures, {d.malformed} malformed, "
        f"{d.sequence_restarts} restarts, {d.bytes_discarded} bytes discarded, "
        f"{disconnects} disconnects"
    )


@click.command("live")
@click.option("--port", metavar="DEV", help="Serial device to read (e.g. /dev/ttyUSB0).")
@click.option(
    "--baud", type=click.IntRange(min=1), default=115200, show_default=True, help="Baud rate."
)
@click.option(
    "--file",
    "file",
    type=click.Path(dir_okay=False, path_type=Path),
    help="A capture file to read to its end instead.",
)
@click.option(
    "--command",
    "cmd",
    metavar="CMD",
    help="Run CMD and read its standard output (e.g. the QEMU command of the README).",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Record every frame to this .csv or .parquet file (flushed every second).",
)
@force_option
@click.option(
    "--duration",
    "duration_s",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="Stop after this many seconds (default: until the source ends, or Ctrl-C).",
)
@click.option(
    "--text-unit",
    type=click.Choice(["g", "counts"]),
    default="g",
    show_default=True,
    help="Unit of plain text samples 'ax,ay,az' (counts need --sensor or --sensitivity).",
)
@click.option(
    "--sensor",
    metavar="PART|FILE.toml",
    help="Sensor model: its output word converts text counts, its noise gives a "
    "one-sample block's sigma.",
)
@click.option("--zero-g-counts", type=FloatTriple(), default=None, help="Text counts: zero-g code.")
@click.option(
    "--sensitivity", type=FloatTriple(), default=None, help="Text counts: counts per g_n."
)
@click.option(
    "--calibration",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Calibration JSON (inclino calibrate) applied to text samples on the host.",
)
@click.option(
    "--block",
    "block_size",
    type=click.IntRange(min=1, max=65535),
    default=1,
    show_default=True,
    help="Text samples averaged per update (sigma from their covariance when >= 2).",
)
@click.option(
    "--pitch-formula", type=click.Choice(["atan2", "asin"]), default="atan2", show_default=True
)
@click.option(
    "--view",
    type=click.Choice(["auto", "live", "lines"]),
    default="auto",
    show_default=True,
    help="In-place view on a terminal, one line per update otherwise (auto).",
)
def command(
    port: str | None,
    baud: int,
    file: Path | None,
    cmd: str | None,
    out: Path | None,
    force: bool,
    duration_s: float | None,
    text_unit: str,
    sensor: str | None,
    zero_g_counts: Any,
    sensitivity: Any,
    calibration: Path | None,
    block_size: int,
    pitch_formula: str,
    view: str,
) -> None:
    """Show pitch, roll, their sigma and flags live from the instrument, and record them.

    Reads the firmware's frames (binary and ASCII, docs/output-frame.md) and plain text
    lines 'ax,ay,az' (turned into angles on the host) from --port, --file or --command.
    Shows the frame rate and the dropped and CRC counts; a disconnected port is reported
    and reopened; Ctrl-C or SIGTERM stop the session and close the recording cleanly.
    """
    if sum(x is not None for x in (port, file, cmd)) != 1:
        raise InputError("give exactly one of --port DEV, --file FILE, --command CMD")
    if file is not None and not file.is_file():
        raise InputError(f"{file}: no such file")
    source: _Port | _File | _Command
    if port is not None:
        source = _Port(port, baud)
    elif file is not None:
        source = _File(file)
    else:
        assert cmd is not None
        source = _Command(cmd)
    host = _host_tilt(
        text_unit, sensor, zero_g_counts, sensitivity, calibration, block_size, pitch_formula
    )
    inputs = tuple(p for p in (file, calibration) if p is not None)
    recorder = Recorder(out, force=force, inputs=inputs) if out is not None else None
    in_place = view == "live" or (view == "auto" and sys.stdout.isatty())
    shown = _View(sys.stdout, in_place=in_place, label=source.label)
    try:
        stats, disconnects = _run(source, LiveDecoder(host), recorder, shown, duration_s)
    finally:
        if recorder is not None:
            recorder.close()
        shown.close()
    click.echo(f"inclino live: {_summary(stats, disconnects, recorder)}", err=True)


def _host_tilt(
    unit: str,
    sensor_name: str | None,
    zero_g: Any,
    sens: Any,
    cal_path: Path | None,
    block_size: int,
    pitch_formula: Any,
) -> HostTilt:
    sensor = None
    if sensor_name is not None:
        from ..sensor import load_sensor

        sensor = load_sensor(sensor_name)
    if unit == "g":
        cal = load_firmware_calibration(cal_path) if cal_path is not None else None
        return HostTilt.for_g(
            calibration=cal, block_size=block_size, pitch_formula=pitch_formula, sensor=sensor
        )
    if sens is None:
        q = sensor.quantizer if sensor is not None else None
        if q is None:
            raise InputError(
                "--text-unit counts needs --sensitivity (and --zero-g-counts) or a --sensor "
                "with an output word or A/D converter"
            )
        base = FirmwareConfig.from_quantizer(q)
        zero: Any
        zero, sens_v = base.zero_g_counts, base.sensitivity_counts_per_g
        lo, hi = base.min_counts, base.max_counts
    else:
        zero = zero_g if zero_g is not None else [0.0, 0.0, 0.0]
        sens_v, lo, hi = sens, -(2**53), 2**53
    # the calibration JSON's counts unit needs the converter; g and m/s^2 do not
    cal = (
        load_firmware_calibration(cal_path, zero_g_counts=zero, sensitivity_counts_per_g=sens_v)
        if cal_path is not None
        else FirmwareCalibration.identity()
    )
    cfg = FirmwareConfig(
        zero_g_counts=zero,
        sensitivity_counts_per_g=sens_v,
        min_counts=lo,
        max_counts=hi,
        calibration=cal,
        block_size=block_size,
        pitch_formula=pitch_formula,
    )
    return HostTilt(cfg, sensor=sensor)


def _run(
    source: _Port | _File | _Command,
    decoder: LiveDecoder,
    recorder: Recorder | None,
    view: _View,
    duration_s: float | None,
) -> tuple[LiveStats, int]:
    t0 = time.monotonic()
    rate = RateMeter()
    last: LiveRecord | None = None
    disconnects = 0
    connected = False

    def elapsed() -> float:
        return time.monotonic() - t0

    def show(new: list[LiveRecord], *, force: bool = False) -> None:
        view.update(
            last,
            new,
            decoder.stats,
            rate_hz=rate.rate_hz(elapsed()),
            elapsed_s=elapsed(),
            disconnects=disconnects,
            recorder=recorder,
            force=force,
        )

    def take(new: list[LiveRecord]) -> None:
        nonlocal last
        for r in new:
            rate.add(r.host_time_s)
        if new:
            last = new[-1]
        if recorder is not None:
            recorder.add(new)
        show(new)

    stop = [False]
    with _stop_on_signals(stop):
        try:
            try:
                source.open()
                connected = True
            except Disconnected as exc:  # a port that is not there at the start
                raise InputError(str(exc)) from None
            view.message(f"reading {source.label}")
            show([], force=True)
            while not stop[0] and (duration_s is None or elapsed() < duration_s):
                if not connected:
                    try:
                        source.open()
                    except Disconnected:
                        time.sleep(_RETRY_S)
                        if recorder is not None:
                            recorder.flush_if_due()
                        show([])
                        continue
                    connected = True
                    view.message(f"reconnected to {source.label}")
                try:
                    data = source.read()
                except Disconnected as exc:
                    connected = False
                    disconnects += 1
                    view.message(f"disconnected ({exc}); retrying")
                    continue
                except EndOfStream as exc:
                    take(decoder.finish(elapsed()))
                    show([], force=True)
                    view.message(str(exc))
                    break
                take(decoder.feed(data, elapsed()) if data else [])
                if recorder is not None:
                    recorder.flush_if_due()
            else:
                show([], force=True)
                if stop[0]:
                    view.message("stopped")
        except KeyboardInterrupt:
            view.message("stopped")
        finally:
            source.close()
    return decoder.stats, disconnects
