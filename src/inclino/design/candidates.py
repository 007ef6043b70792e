"""The inputs of a part selection: which parts, and what their calibration leaves.

:func:`candidate_parts` turns names (catalog parts or sensor-model files) into what
:func:`inclino.design.selection.select_parts` ranks; :func:`assumed_calibration` states the
calibration every part is assumed to have had, as one of the three forms
:func:`~inclino.design.selection.select_parts` takes (fixed residuals, a calibration file's
covariance, a planned procedure), with the sentence that describes it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..calibration import CalibrationResult
from ..sensor.catalog import PartSpec, load_catalog
from ..sensor.io import load_sensor
from ..sensor.model import SensorModel
from .selection import (
    DEFAULT_DWELL_S,
    DEFAULT_REFERENCE_ACCURACY_RAD,
    DEFAULT_TEMPERATURE_RESIDUAL,
    CalibrationPlan,
    CalibrationResiduals,
)

__all__ = ["AssumedCalibration", "assumed_calibration", "candidate_parts"]


def candidate_parts(names: Sequence[str] = ()) -> list[PartSpec | SensorModel]:
    """The parts named: a name ending in ``.toml`` or naming a file is a sensor-model file
    (:func:`inclino.sensor.io.load_sensor`), any other a catalog part; no names: the whole
    catalog, in its order. An unknown part raises :class:`~inclino.errors.InputError`.
    """
    catalog = load_catalog()
    if not names:
        return list(catalog.values())
    parts: list[PartSpec | SensorModel] = []
    for name in names:
        if name.lower().endswith(".toml") or Path(name).is_file():
            parts.append(load_sensor(name))
        else:
            parts.append(catalog.get(name))
    return parts


@dataclass(frozen=True)
class AssumedCalibration:
    """The calibration a selection assumes: at most one of ``residuals`` (fixed, worst
    sign) and ``calibration`` (a result's covariance or a plan's prediction), and the
    sentence that says which (empty when uncalibrated)."""

    residuals: CalibrationResiduals | None = None
    calibration: CalibrationResult | CalibrationPlan | None = None
    description: str = ""

    @property
    def calibrated(self) -> bool:
        """Whether any calibration is assumed."""
        return self.residuals is not None or self.calibration is not None


def assumed_calibration(
    *,
    calibrated: bool = False,
    calibration_file: str | Path | None = None,
    method: str | None = None,
    temperature_c: tuple[float, float] | None = None,
    temperature_residual: float | None = None,
    dwell_s: float | None = None,
    reference_accuracy_rad: float | None = None,
    residual_bias_g: float | None = None,
    residual_scale: float | None = None,
    residual_misalignment_rad: float | None = None,
) -> AssumedCalibration:
    """The calibration stated by one of three ways, tried in this order:

    - any ``residual_*`` (bias in g, scale error as a fraction, misalignment in rad, each
      axis or entry at its worst sign): fixed residuals, the others at
      :class:`~inclino.design.selection.CalibrationResiduals`' defaults;
    - ``calibration_file``: the parameter covariance of a saved
      :class:`~inclino.calibration.CalibrationResult`;
    - any of ``method``, ``dwell_s`` (s per position), ``reference_accuracy_rad`` (1 sd of
      each reference orientation), ``temperature_c`` (MIN, MAX degC of a temperature
      calibration) and ``temperature_residual`` (the fraction of drift it leaves): a
      :class:`~inclino.design.selection.CalibrationPlan`, the rest at its defaults;

    else, when ``calibrated``, the default plan (six positions with each part's noise),
    else none. Give one way only: the first that applies wins.
    """
    fixed = (residual_bias_g, residual_scale, residual_misalignment_rad)
    plan_given = (method, dwell_s, reference_accuracy_rad, temperature_c, temperature_residual)
    if any(v is not None for v in fixed):
        d = CalibrationResiduals()
        res = CalibrationResiduals(
            bias_g=d.bias_g if residual_bias_g is None else residual_bias_g,
            scale_error=d.scale_error if residual_scale is None else residual_scale,
            misalignment_rad=(
                d.misalignment_rad
                if residual_misalignment_rad is None
                else residual_misalignment_rad
            ),
        )
        text = (
            f"fixed residuals (worst sign): bias {res.bias_g:g} g, scale {res.scale_error:g},"
            f" misalignment {math.degrees(res.misalignment_rad):.4g} deg"
        )
        return AssumedCalibration(residuals=res, description=text)
    if calibration_file is not None:
        cal = CalibrationResult.load(calibration_file)
        text = f"the parameter covariance of {calibration_file} ({cal.method}, k sigma)"
        return AssumedCalibration(calibration=cal, description=text)
    if any(v is not None for v in plan_given) or calibrated:
        plan = CalibrationPlan(
            method=method or "six-position",
            dwell_s=DEFAULT_DWELL_S if dwell_s is None else dwell_s,
            reference_accuracy_rad=(
                DEFAULT_REFERENCE_ACCURACY_RAD
                if reference_accuracy_rad is None
                else reference_accuracy_rad
            ),
            temperature_c=temperature_c,
            temperature_residual=(
                DEFAULT_TEMPERATURE_RESIDUAL
                if temperature_residual is None
                else temperature_residual
            ),
        )
        return AssumedCalibration(calibration=plan, description=plan.describe())
    return AssumedCalibration()
