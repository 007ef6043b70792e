"""inclino.design.candidates: the parts a selection ranks and the calibration it assumes."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from inclino.calibration import CalibrationResult
from inclino.design.candidates import AssumedCalibration, assumed_calibration, candidate_parts
from inclino.design.selection import CalibrationPlan, CalibrationResiduals
from inclino.errors import InputError
from inclino.sensor.catalog import PartSpec, load_catalog
from inclino.sensor.io import save_sensor
from inclino.sensor.model import SensorModel

TESTDATA = Path(__file__).resolve().parents[1] / "testdata"


def test_no_names_is_the_whole_catalog_in_order() -> None:
    parts = candidate_parts()
    assert [p.name for p in parts] == [p.name for p in load_catalog().values()]


def test_names_and_model_files(tmp_path: Path) -> None:
    first = next(iter(load_catalog().values()))
    path = save_sensor(SensorModel(name="mine", noise_rms_g=0.001), tmp_path / "mine.toml")
    parts = candidate_parts([first.name, str(path)])
    assert isinstance(parts[0], PartSpec) and parts[0].name == first.name
    assert isinstance(parts[1], SensorModel) and parts[1].name == "mine"


def test_unknown_part_is_refused() -> None:
    with pytest.raises(InputError):
        candidate_parts(["no-such-part-xyz"])


def test_nothing_stated_is_uncalibrated() -> None:
    assumed = assumed_calibration()
    assert assumed == AssumedCalibration()
    assert not assumed.calibrated and assumed.description == ""


def test_calibrated_alone_is_the_default_plan() -> None:
    assumed = assumed_calibration(calibrated=True)
    assert assumed.calibration == CalibrationPlan()
    assert assumed.residuals is None and assumed.calibrated
    assert assumed.description == CalibrationPlan().describe()


def test_one_residual_keeps_the_other_defaults() -> None:
    d = CalibrationResiduals()
    assumed = assumed_calibration(residual_misalignment_rad=math.radians(0.1))
    assert assumed.residuals == CalibrationResiduals(
        bias_g=d.bias_g, scale_error=d.scale_error, misalignment_rad=math.radians(0.1)
    )
    assert assumed.calibration is None
    assert "misalignment 0.1 deg" in assumed.description


def test_plan_fields_and_defaults() -> None:
    assumed = assumed_calibration(method="multi-position", dwell_s=3.0, temperature_c=(-20, 60))
    plan = assumed.calibration
    assert isinstance(plan, CalibrationPlan)
    default = CalibrationPlan()
    assert (plan.method, plan.dwell_s, plan.temperature_c) == ("multi-position", 3.0, (-20, 60))
    assert plan.reference_accuracy_rad == default.reference_accuracy_rad
    assert plan.temperature_residual == default.temperature_residual


def test_calibration_file_is_loaded() -> None:
    path = TESTDATA / "cal_example.json"
    assumed = assumed_calibration(calibration_file=path)
    assert isinstance(assumed.calibration, CalibrationResult)
    assert assumed.calibration.method == CalibrationResult.load(path).method
    assert str(path) in assumed.description


def test_residuals_win_over_a_plan() -> None:
    assumed = assumed_calibration(method="six-position", residual_bias_g=1e-3)
    assert assumed.residuals is not None and assumed.calibration is None
