"""``inclino report``: a study report from a user's own inputs."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import click
import numpy as np

from ..demo import DemoResult
from ..errors import InputError
from ..io.atomic import atomic_folder, check_output_folder
from ..report import StudyInputs, build_study_report, write_report
from ..report.write import ReportFiles
from ..sensor.error_source import PAPER_BIAS_G, PAPER_NOISE_G, AccelErrorSource, GaussianAccelError
from ._options import FloatTriple, force_option, relocated
from ._sensor_options import TemperatureRange
from .demo import print_summary

__all__ = ["command"]


def _fmt(v: Any) -> str:
    vals = [float(x) for x in np.asarray(v).ravel()]
    return f"{vals[0]:g}" if len(set(vals)) == 1 else ",".join(f"{x:g}" for x in vals)


def _part_sensor(part: str, bias_g: Any, noise_g: Any) -> tuple[AccelErrorSource, str]:
    """The catalog part as a sensor model (bias/noise replaced when given)."""
    from ..sensor import load_sensor

    model: Any = load_sensor(part)
    label = f"{part} from the catalog (sensor model)"
    changes: dict[str, Any] = {}
    if bias_g is not None:
        changes["bias_g"] = np.asarray(bias_g, dtype=np.float64)
        label += f", bias {_fmt(bias_g)} g"
    if noise_g is not None:
        changes.update(
            noise_rms_g=np.asarray(noise_g, dtype=np.float64), noise_density_g_per_rthz=None
        )
        label += f", noise {_fmt(noise_g)} g"
    return (replace(model, **changes) if changes else model), label


@click.command("report")
@click.option(
    "--part",
    default=None,
    metavar="NAME",
    help="Catalog part (see `inclino catalog`): its datasheet figures and sources.",
)
@click.option(
    "--bias",
    "bias_g",
    type=FloatTriple(),
    default=None,
    help="Accelerometer bias mu (g), one value or x,y,z.",
)
@click.option(
    "--noise",
    "noise_g",
    type=FloatTriple(nonnegative=True),
    default=None,
    help="Accelerometer noise sigma (g), one value or x,y,z.",
)
@click.option(
    "--recording",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="A recording (CSV or Parquet, docs/data-format.md) to analyse.",
)
@click.option(
    "--unit",
    type=click.Choice(["g", "mps2", "counts"]),
    default=None,
    help="Unit of the recording's ax, ay, az (default: its metadata, else g).",
)
@click.option(
    "--columns",
    default=None,
    metavar="AX,AY,AZ",
    help="The recording's x, y, z columns: names or 1-based indices (acc_x,acc_y,acc_z).",
)
@click.option(
    "--rate",
    "rate_hz",
    type=click.FloatRange(min=0, min_open=True),
    default=None,
    help="The recording's sampling rate (Hz) when it has no t column or metadata.",
)
@click.option(
    "--calibration",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="A calibration JSON (from `inclino calibrate`) to include.",
)
@click.option(
    "--accuracy",
    "accuracy_deg",
    type=click.FloatRange(min=0, min_open=True),
    default=0.1,
    show_default=True,
    help="Selection target: pitch and roll error (deg).",
)
@click.option(
    "--pitch-range",
    "pitch_range_deg",
    type=click.FloatRange(0, 90, max_open=True),
    default=60.0,
    show_default=True,
    help="Selection envelope: |pitch| up to this (deg), every roll.",
)
@click.option(
    "--temperature",
    "temperature_c",
    type=TemperatureRange(),
    default="-20:60",
    show_default=True,
    help="Selection: the operating range MIN:MAX (degC) it is also answered for.",
)
@click.option(
    "--averaging",
    "averaging_s",
    type=click.FloatRange(min=0, min_open=True, max=1e6),
    default=1.0,
    show_default=True,
    help="Selection: averaging time of the calibrated settings (s).",
)
@click.option(
    "--title",
    default="inclino study report",
    show_default=True,
    help="Title of the report (plain text).",
)
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("build/report"),
    show_default=True,
    help="Output directory.",
)
@click.option(
    "--samples",
    type=click.IntRange(min=100),
    default=20_000,
    show_default=True,
    help="Monte Carlo draws per attitude.",
)
@click.option(
    "--seed",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Seed of every random step.",
)
@force_option
def command(
    part: str | None,
    bias_g: np.ndarray | None,
    noise_g: np.ndarray | None,
    recording: Path | None,
    unit: str | None,
    columns: str | None,
    rate_hz: float | None,
    calibration: Path | None,
    accuracy_deg: float,
    pitch_range_deg: float,
    temperature_c: tuple[float, float],
    averaging_s: float,
    title: str,
    out_dir: Path,
    samples: int,
    seed: int,
    force: bool,
) -> None:
    """Build a study report (HTML + CSV/JSON) from a part or sensor parameters.

    Give a catalog part (--part: its sensor model drives every section) or the
    accelerometer's error (--bias and --noise, in g: they drive the paper's Figs 3-6 and,
    with --part, replace the part's bias and noise); optionally a recording to analyse and
    a calibration to include. With --bias or --noise alone the other defaults to the
    paper's (0.012 g, 0.001 g). The virtual experiment's recordings go to OUT/recordings/.
    """
    if part is None and bias_g is None and noise_g is None:
        raise InputError(
            "give a catalog part (--part NAME) or sensor parameters (--bias G --noise G)"
        )
    for path, opt in ((recording, "--recording"), (calibration, "--calibration")):
        if path is not None and not path.is_file():
            raise InputError(f"{opt} {path}: no such file")
    check_output_folder(out_dir, force=force, inputs=(recording, calibration))  # before work
    from ._recording_options import parse_columns

    cols = parse_columns(columns)
    if part is not None:
        from ..sensor.catalog import load_catalog

        part = load_catalog().get(part).name  # InputError naming close matches if unknown
    t0 = time.perf_counter()
    bias = bias_g if bias_g is not None else PAPER_BIAS_G
    noise = noise_g if noise_g is not None else PAPER_NOISE_G
    gaussian = GaussianAccelError.from_std(bias, noise)
    g_label = (
        f"Gaussian: bias {_fmt(gaussian.bias_g)} g, noise {_fmt(gaussian.noise_std_g)} "
        "g on each axis"
    )
    sensor: AccelErrorSource | None = None
    sensor_label = ""
    error: AccelErrorSource = gaussian
    error_label = g_label
    if part is not None:
        sensor, sensor_label = _part_sensor(part, bias_g, noise_g)
        error, error_label = sensor, sensor_label
    with atomic_folder(out_dir, force=force, inputs=(recording, calibration)) as tmp:
        inputs = StudyInputs(
            error=error,
            error_label=error_label,
            sensor=sensor,
            sensor_label=sensor_label,
            part=part,
            recording=recording,
            recording_unit=unit,
            recording_columns=cols,
            recording_rate_hz=rate_hz,
            calibration=calibration,
            samples=samples,
            rng=seed,
            target_deg=accuracy_deg,
            pitch_range_deg=pitch_range_deg,
            temperature_c=temperature_c,
            averaging_s=averaging_s,
            progress=lambda msg: click.echo(f"  {msg} ...", err=True),
            work_dir=tmp / "recordings",
        )
        report = build_study_report(
            inputs, title=title, extra_inputs=(("made by", "inclino report"),)
        )
        click.echo("  writing the report ...", err=True)
        built = f"{time.perf_counter() - t0:.1f} s to compute and draw"
        report = replace(report, inputs=(*report.inputs, ("run time", built)))
        files = write_report(report, tmp, force=True)
    files = _relocated_files(files, tmp, out_dir)
    print_summary(
        DemoResult(
            files=files,
            sections=tuple(s.title for s in report.sections),
            summary=report.summary,
            elapsed_s=time.perf_counter() - t0,
        ),
        what="report",
    )


def _relocated_files(files: ReportFiles, tmp: Path, out_dir: Path) -> ReportFiles:
    """The report's paths once its temporary folder has become ``out_dir``."""
    html, outline, *data = relocated([files.html, files.outline, *files.data], tmp, out_dir)
    return ReportFiles(html=html, outline=outline, data=tuple(data))
