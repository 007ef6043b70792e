"""``inclino select``: rank the catalog's parts by predicted tilt error over an envelope."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import click

from ..assumptions import Assumptions
from ..calibration import CalibrationResult
from ..design.budget import Envelope
from ..design.selection import (
    CALIBRATION_METHODS,
    DEFAULT_DWELL_S,
    DEFAULT_REFERENCE_ACCURACY_RAD,
    DEFAULT_TEMPERATURE_RESIDUAL,
    CalibrationPlan,
    CalibrationResiduals,
    select_parts,
)
from ..errors import InputError
from ..sensor.catalog import BUDGET_FIGURES, PartSpec, load_catalog
from ..sensor.io import load_sensor
from ..sensor.model import SensorModel
from ._options import emit_json, format_table
from ._sensor_options import TemperatureRange, envelope_options

__all__ = ["command"]

_RESIDUALS = CalibrationResiduals()

_COLUMNS = (
    ("rank", "#", "d"),
    ("part", "part", ""),
    ("verdict", "verdict", ""),
    ("pitch_text", "pitch err", ""),
    ("roll_text", "roll err", ""),
    ("dominant_term", "dominant", ""),
    ("missing_text", "missing (counted as 0)", ""),
)
_RAW_COLUMN = ("raw_text", "raw err", "")
_NOTE_COLUMN = ("note", "note", "")


def _deg(x: float) -> str:
    """An angle error for the table: above 90 deg it is no small angle, shown as "> 90"."""
    return "> 90" if x > 90.0 else f"{x:.4f}"


@click.command("select")
@envelope_options
@click.option(
    "--accuracy",
    "accuracy_deg",
    type=click.FloatRange(0, min_open=True),
    required=True,
    help="Target: pitch and roll error both within DEG.",
)
@click.option(
    "--bandwidth",
    "bandwidth_hz",
    type=click.FloatRange(0, min_open=True),
    default=None,
    help="Output bandwidth (Hz; default 50, clipped to each part's).",
)
@click.option(
    "--averaging",
    "averaging_s",
    type=click.FloatRange(0, min_open=True),
    default=None,
    help="The MCU averages its samples over S seconds.",
)
@click.option(
    "--calibrated",
    is_flag=True,
    help="Assume bias, scale and misalignment calibrated: what is left is the "
    "calibration's own uncertainty (--calibration, --calibration-method; "
    "default a six-position calibration with each part's noise).",
)
@click.option(
    "--calibration",
    "calibration_file",
    type=click.Path(dir_okay=False),
    default=None,
    metavar="CAL.json",
    help="The parameter covariance of this calibration (inclino calibrate --out) "
    "is what is left, for every part. Implies --calibrated.",
)
@click.option(
    "--calibration-method",
    type=click.Choice(list(CALIBRATION_METHODS)),
    default=None,
    help="Predict the calibration's uncertainty from each part's own noise for this "
    "procedure (default six-position). Implies --calibrated.",
)
@click.option(
    "--calibration-temperature",
    "calibration_temperature_c",
    type=TemperatureRange(),
    default=None,
    help="The calibration is repeated over MIN:MAX (degC) and a linear temperature model "
    "fitted (inclino calibrate --temperature-degree 1): inside it only "
    "--temperature-residual of the datasheet's drift is left. Implies --calibrated.",
)
@click.option(
    "--temperature-residual",
    type=click.FloatRange(0, 1),
    default=None,
    help="With --calibration-temperature: fraction of the datasheet's bias and scale drift "
    f"the temperature model leaves [default: {DEFAULT_TEMPERATURE_RESIDUAL:g}, assumed].",
)
@click.option(
    "--dwell",
    "dwell_s",
    type=click.FloatRange(0, min_open=True),
    default=None,
    help=f"With --calibration-method: seconds at rest per position [default: {DEFAULT_DWELL_S:g}].",
)
@click.option(
    "--reference-accuracy",
    "reference_accuracy_deg",
    type=click.FloatRange(0),
    default=None,
    help="With --calibration-method: 1 sd of each reference orientation (deg) "
    f"[default: {math.degrees(DEFAULT_REFERENCE_ACCURACY_RAD):g}].",
)
@click.option(
    "--residual-bias",
    "residual_bias_g",
    type=click.FloatRange(0),
    default=None,
    help="Override: fixed residual bias (g, each axis, worst sign) instead of the "
    f"calibration's uncertainty [{_RESIDUALS.bias_g:g} when another residual "
    "is given]. Implies --calibrated.",
)
@click.option(
    "--residual-scale",
    type=click.FloatRange(0),
    default=None,
    help=f"Override: fixed residual scale error (fraction) [{_RESIDUALS.scale_error:g}].",
)
@click.option(
    "--residual-misalignment",
    "residual_misalignment_deg",
    type=click.FloatRange(0),
    default=None,
    help="Override: fixed residual misalignment (deg, each off-diagonal entry) "
    f"[{math.degrees(_RESIDUALS.misalignment_rad):.4g}].",
)
@click.option(
    "--missing",
    type=click.Choice(["unknown", "zero"]),
    default="unknown",
    show_default=True,
    help="A figure the datasheet lacks is a 0 term; 'unknown' then withholds a "
    "'meets' verdict, 'zero' trusts it.",
)
@click.option(
    "--adc-bits",
    type=click.IntRange(2, 32),
    default=12,
    show_default=True,
    help="A/D converter reading an analog part.",
)
@click.option(
    "--part",
    "part_names",
    multiple=True,
    metavar="NAME|FILE.toml",
    help="Only these catalog parts or sensor-model files (repeatable); default the whole catalog.",
)
@click.option(
    "--json",
    "as_json",
    is_flag=True,
    help="Print JSON: a list of {part, meets, pitch_error_deg, roll_error_deg, "
    "dominant_term, ...}.",
)
def command(
    pitch_range_deg: float,
    roll_range_deg: float,
    temperature_c: tuple[float, float],
    confidence: float,
    combine: str,
    pitch_formula: str,
    accuracy_deg: float,
    bandwidth_hz: float | None,
    averaging_s: float | None,
    calibrated: bool,
    calibration_file: str | None,
    calibration_method: str | None,
    calibration_temperature_c: tuple[float, float] | None,
    temperature_residual: float | None,
    dwell_s: float | None,
    reference_accuracy_deg: float | None,
    residual_bias_g: float | None,
    residual_scale: float | None,
    residual_misalignment_deg: float | None,
    missing: str,
    adc_bits: int,
    part_names: tuple[str, ...],
    as_json: bool,
) -> None:
    """Rank the catalog's parts by predicted worst-case pitch and roll error over the
    envelope; say which meet the target and which term dominates each.

    Each part's datasheet figures become a sensor model (docs/sensor-model.md); its error
    budget takes every sign of every term over the envelope (docs/selection.md). A figure a
    datasheet lacks is counted as 0 and listed: such a part gets "cannot tell" rather than
    "meets" unless --missing zero.
    """
    catalog = load_catalog()
    parts: list[PartSpec | SensorModel] = []
    for name in part_names:
        if name.lower().endswith(".toml") or Path(name).is_file():
            parts.append(load_sensor(name))
        else:
            parts.append(catalog.get(name))
    if not part_names:
        parts = list(catalog.values())
    envelope = Envelope(
        pitch_max_rad=math.radians(pitch_range_deg),
        roll_max_rad=math.radians(roll_range_deg),
        temperature_min_c=temperature_c[0],
        temperature_max_c=temperature_c[1],
    )
    residuals, calibration, cal_text = _calibration_choice(
        calibration_file,
        calibration_method,
        calibration_temperature_c,
        temperature_residual,
        dwell_s,
        reference_accuracy_deg,
        residual_bias_g,
        residual_scale,
        residual_misalignment_deg,
    )
    calibrated = calibrated or residuals is not None or calibration is not None
    if calibrated and residuals is None and calibration is None:
        calibration = CalibrationPlan()
        cal_text = calibration.describe()
    ranked = select_parts(
        parts,
        envelope,
        math.radians(accuracy_deg),
        confidence=confidence,
        combine=combine,  # type: ignore[arg-type]
        bandwidth_hz=bandwidth_hz,
        averaging_s=averaging_s,
        calibrated=calibrated,
        residuals=residuals,
        calibration=calibration,
        pitch_formula=pitch_formula,  # type: ignore[arg-type]
        missing=missing,  # type: ignore[arg-type]
        part_options={"adc_bits": adc_bits},
    )
    rows: list[dict[str, Any]] = []
    for i, c in enumerate(ranked, start=1):
        row = c.to_dict()
        row["rank"] = i
        row["calibration"] = cal_text if calibrated else None
        rows.append(row)
    assumed = Assumptions(
        method=f"error budget, {combine} case, noise at {confidence:g} "
        f"(k = {ranked[0].budget.k:.2f})",
        pitch_formula=pitch_formula,
        error_sign="magnitude (every term at its worst sign; measured - true)",
        sensor="each catalog part's datasheet figures (inclino catalog show NAME)",
        bandwidth_hz=bandwidth_hz or 50.0,
        averaging_s=averaging_s,
        bits=adc_bits,
        temperature_c=temperature_c,
        calibration=cal_text if calibrated else "none",
        assumed=(
            f"bandwidth {bandwidth_hz or 50:g} Hz clipped to each part's; an analog part "
            f"read by a {adc_bits}-bit A/D converter (bits: of that converter)",
        ),
        extra=(
            (
                "envelope",
                f"|pitch| <= {pitch_range_deg:g} deg, |roll| <= {roll_range_deg:g} deg",
            ),
            ("target", f"{accuracy_deg:g} deg, pitch and roll"),
            ("missing figures", "each part's row names them (a term of 0)"),
        ),
    )
    if as_json:
        emit_json(
            {
                "assumptions": assumed.to_dict(),
                "parts": [{k: v for k, v in r.items() if k != "rank"} for r in rows],
            }
        )
        return
    short = {keys[0]: term for term, keys in BUDGET_FIGURES.items()}
    for r in rows:
        r["missing_text"] = ", ".join(short.get(m, m) for m in r["missing"]) or "-"
        r["pitch_text"] = _deg(r["pitch_error_deg"])
        r["roll_text"] = _deg(r["roll_error_deg"])
        if r["raw_error_deg"] is not None:
            r["raw_text"] = _deg(r["raw_error_deg"])
        if not r["small_angle"]:
            r["verdict"] = "fails (> 90)"
            r["note"] = (
                "error beyond 90 deg: the reading is far from 1 g (bias or scale larger "
                "than the signal); no angle error can be read" + ("; " if r["note"] else "")
            ) + r["note"]
    n_meet = sum(1 for c in ranked if c.meets is True)
    n_unknown = sum(1 for c in ranked if c.meets is None)
    for line in assumed.lines():
        click.echo(line)
    columns = list(_COLUMNS)
    if calibrated:
        columns.insert(5, _RAW_COLUMN)
    if any(r["note"] for r in rows):
        columns.append(_NOTE_COLUMN)
    click.echo(format_table(rows, tuple(columns)))
    click.echo(
        f"{n_meet} part(s) meet the target; {n_unknown} would on the figures known "
        "but lack some (cannot tell), ranked last."
    )
    if any(r["missing"] for r in rows):
        click.echo(
            "A figure the datasheet lacks is counted as 0 (never guessed): such a part "
            "is 'cannot tell' rather than 'meets'"
            + (
                "; the predicted calibration uncertainty rests on the part's noise, "
                "which a part lacking it cannot tell"
                if isinstance(calibration, CalibrationPlan)
                else ""
            )
            + "."
        )


def _calibration_choice(
    calibration_file: str | None,
    calibration_method: str | None,
    calibration_temperature_c: tuple[float, float] | None,
    temperature_residual: float | None,
    dwell_s: float | None,
    reference_accuracy_deg: float | None,
    residual_bias_g: float | None,
    residual_scale: float | None,
    residual_misalignment_deg: float | None,
) -> tuple[CalibrationResiduals | None, CalibrationResult | CalibrationPlan | None, str]:
    """The calibration the options state: fixed residuals, a file, a plan, or none."""
    fixed = (residual_bias_g, residual_scale, residual_misalignment_deg)
    if temperature_residual is not None and calibration_temperature_c is None:
        raise InputError("--temperature-residual needs --calibration-temperature MIN:MAX")
    plan_opts = (
        calibration_method,
        dwell_s,
        reference_accuracy_deg,
        calibration_temperature_c,
        temperature_residual,
    )
    chosen = [
        name
        for name, given in (
            ("--calibration", calibration_file is not None),
            (
                "--calibration-method/--calibration-temperature/--dwell/--reference-accuracy",
                any(v is not None for v in plan_opts),
            ),
            ("--residual-*", any(v is not None for v in fixed)),
        )
        if given
    ]
    if len(chosen) > 1:
        raise InputError(f"give one way of stating the calibration, not {' and '.join(chosen)}")
    if any(v is not None for v in fixed):
        res = CalibrationResiduals(
            bias_g=_RESIDUALS.bias_g if residual_bias_g is None else residual_bias_g,
            scale_error=_RESIDUALS.scale_error if residual_scale is None else residual_scale,
            misalignment_rad=(
                _RESIDUALS.misalignment_rad
                if residual_misalignment_deg is None
                else math.radians(residual_misalignment_deg)
            ),
        )
        text = (
            f"fixed residuals (worst sign): bias {res.bias_g:g} g, scale {res.scale_error:g},"
            f" misalignment {math.degrees(res.misalignment_rad):.4g} deg"
        )
        return res, None, text
    if calibration_file is not None:
        cal = CalibrationResult.load(calibration_file)
        return (
            None,
            cal,
            (f"the parameter covariance of {calibration_file} ({cal.method}, k sigma)"),
        )
    if any(v is not None for v in plan_opts):
        plan = CalibrationPlan(
            method=calibration_method or "six-position",
            dwell_s=DEFAULT_DWELL_S if dwell_s is None else dwell_s,
            reference_accuracy_rad=(
                DEFAULT_REFERENCE_ACCURACY_RAD
                if reference_accuracy_deg is None
                else math.radians(reference_accuracy_deg)
            ),
            temperature_c=calibration_temperature_c,
            temperature_residual=(
                DEFAULT_TEMPERATURE_RESIDUAL
                if temperature_residual is None
                else temperature_residual
            ),
        )
        return None, plan, plan.describe()
    return None, None, ""
