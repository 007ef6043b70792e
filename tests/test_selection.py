"""Selection and requirements: sanity, the missing-figure policy, the inverse, the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from inclino.cli.main import main
from inclino.design.budget import Envelope, error_budget
from inclino.design.selection import CalibrationResiduals, requirements, select_parts
from inclino.sensor import SensorModel, sensor_from_part
from inclino.sensor.catalog import FIGURE_KEYS, Datasheet, Figure, PartSpec, load_catalog

ENV = Envelope(math.radians(60.0), pitch_points=25, roll_points=36)


def _fig(key: str, value: float | tuple[float, ...], kind: str = "max") -> Figure:
    return Figure(value=value, unit=FIGURE_KEYS[key].unit, kind=kind, source="test fixture")


def _part(name: str, **figures: float | tuple[float, ...]) -> PartSpec:
    base: dict[str, float | tuple[float, ...]] = {
        "range_g": (2.0, 4.0),
        "sensitivity_lsb_per_g": (16384.0, 8192.0),
        "resolution_bits": 16,
        "noise_density_ug_per_rthz": 100.0,
        "zero_g_offset_mg": 5.0,
        "zero_g_offset_tc_mg_per_c": 0.05,
        "sensitivity_tolerance_pct": 0.5,
        "sensitivity_tc_pct_per_c": 0.01,
        "cross_axis_pct": 0.5,
        "nonlinearity_pct_fs": 0.1,
        "bandwidth_hz": (1.0, 400.0),
    }
    base.update(figures)
    return PartSpec(
        name=name,
        maker="test",
        kind="digital",
        interface="SPI",
        axes=3,
        datasheet=Datasheet(title="fixture", revision="0"),
        figures={k: _fig(k, v) for k, v in base.items()},
    )


def test_fixture_part_is_complete() -> None:
    assert _part("a").missing() == ()
    m = sensor_from_part(_part("a"))
    assert m.range_g == 2.0 and m.lsb_per_g == 16384.0 and m.output_bits == 16
    np.testing.assert_allclose(m.bias_g, 5e-3)
    np.testing.assert_allclose(m.nonlinearity_g_per_g2, 2 * 1e-3 / 2.0)
    np.testing.assert_allclose(m.misalignment, 5e-3 * (1 - np.eye(3)))


def test_the_quieter_of_two_parts_ranks_higher() -> None:
    loud = _part("loud", noise_density_ug_per_rthz=400.0)
    quiet = _part("quiet", noise_density_ug_per_rthz=50.0)
    ranked = select_parts([loud, quiet], ENV, math.radians(5.0), calibrated=True)
    assert [c.part for c in ranked] == ["quiet", "loud"]
    assert ranked[0].error_rad < ranked[1].error_rad


def test_a_tighter_target_never_admits_more_parts() -> None:
    parts = list(load_catalog().values())
    previous: set[str] | None = None
    previous_open: set[str] | None = None
    for target_deg in (5.0, 2.0, 1.0, 0.5, 0.2, 0.1, 0.05, 0.01):
        ranked = select_parts(parts, ENV, math.radians(target_deg))
        meet = {c.part for c in ranked if c.meets is True}
        open_ = {c.part for c in ranked if c.meets is not False}
        if previous is not None and previous_open is not None:
            assert meet <= previous and open_ <= previous_open
        previous, previous_open = meet, open_
    assert len(
        {c.part for c in select_parts(parts, ENV, math.radians(1e-4)) if c.meets is not False}
    ) <= len(open_)


def test_missing_figure_policy() -> None:
    gappy = _part("gappy")
    gappy = PartSpec(
        **{
            **gappy.__dict__,
            "figures": {k: v for k, v in gappy.figures.items() if k != "zero_g_offset_mg"},
        }
    )
    assert gappy.missing() == ("zero_g_offset_mg",)
    unknown = select_parts([gappy], ENV, math.radians(5.0))[0]
    assert unknown.meets is None and unknown.verdict == "cannot tell"
    assert not unknown.complete and unknown.missing == ("zero_g_offset_mg",)
    trusted = select_parts([gappy], ENV, math.radians(5.0), missing="zero")[0]
    assert trusted.meets is True
    failing = select_parts([gappy], ENV, math.radians(1e-3))[0]
    assert failing.meets is False  # the known terms alone exceed the target


def test_calibration_only_helps() -> None:
    part = _part("a", zero_g_offset_mg=60.0, sensitivity_tolerance_pct=3.0, cross_axis_pct=2.0)
    raw = select_parts([part], ENV, math.radians(1.0))[0]
    cal = select_parts(
        [part], ENV, math.radians(1.0), calibrated=True, residuals=CalibrationResiduals(bias_g=1e-3)
    )[0]
    assert cal.error_rad < raw.error_rad
    assert raw.dominant_term == "bias"
    np.testing.assert_allclose(cal.model.bias_g, 1e-3)


def test_requirements_inverse() -> None:
    env = Envelope(math.radians(60.0))
    target = math.radians(0.1)
    req = requirements(env, target)
    # first order, all roll at 60 deg: roll error of a bias b is sqrt(2) b / cos 60
    assert req.bias_g == pytest.approx(target / (2 * math.sqrt(2)), rel=5e-3)
    # noise: k sigma / cos 60 on roll (isotropic noise)
    assert req.noise_g == pytest.approx(target * 0.5 / 3.0, rel=1e-4)
    # each limit is where the budget reaches the target: just above it, it fails
    for model, limit in (
        (lambda x: SensorModel(bias_g=x), req.bias_g),
        (lambda x: SensorModel(scale_error=x), req.scale_error),
        (lambda x: SensorModel(misalignment=x * (1 - np.eye(3))), req.misalignment_rad),
    ):
        at = max(error_budget(model(limit), env).total())
        over = max(error_budget(model(1.01 * limit), env).total())
        assert at == pytest.approx(target, rel=1e-6) and over > target
    assert req.shared["combined_error_deg"] <= 0.1 * (1 + 1e-6)


def test_select_cli_json(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(
        [
            "select",
            "--pitch-range",
            "60",
            "--accuracy",
            "0.1",
            "--part",
            "ADXL325",
            "--part",
            "adxl355",
            "--json",
        ]
    )
    assert rc == 0
    rows = json.loads(capsys.readouterr().out)["parts"]
    assert {r["part"] for r in rows} == {"ADXL325", "ADXL355"}
    for r in rows:
        assert {"part", "meets", "pitch_error_deg", "roll_error_deg", "dominant_term"} <= set(r)
    adxl325 = next(r for r in rows if r["part"] == "ADXL325")
    # its +/-10 % sensitivity tolerance alone puts it far outside 0.1 deg uncalibrated
    assert adxl325["meets"] is False and adxl325["dominant_term"] == "scale"


def test_requirements_cli_json(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(
        ["requirements", "--pitch-range", "60", "--accuracy", "0.1", "--bandwidth", "10", "--json"]
    )
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert {"bias_g", "noise_g", "scale_error", "misalignment_rad"} <= set(data)
    assert data["noise_density_ug_per_rthz"] == pytest.approx(
        data["noise_g"] / math.sqrt(math.pi / 2 * 10) * 1e6
    )


def test_budget_cli(capsys: pytest.CaptureFixture[str], tmp_path) -> None:  # type: ignore[no-untyped-def]
    fig = tmp_path / "b.png"
    rc = main(
        [
            "budget",
            "--sensor",
            "ADXL355",
            "--pitch-range",
            "60",
            "--temperature",
            "-40:85",
            "--figure",
            str(fig),
        ]
    )
    out = capsys.readouterr().out
    assert rc == 0 and "worst case" in out and fig.exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["select", "--pitch-range", "60", "--accuracy", "0.1", "--temperature", "85:-40"],
        ["select", "--pitch-range", "60", "--accuracy", "0.1", "--part", "NOPE-123"],
        ["select", "--pitch-range", "95", "--accuracy", "0.1"],
        ["requirements", "--pitch-range", "60", "--accuracy", "0"],
        ["budget", "--sensor", "missing.toml", "--pitch-range", "60"],
    ],
)
def test_bad_input_exits_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("inclino: error:") and err.count("\n") == 1


def test_select_takes_a_sensor_model_file(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    from inclino.sensor import save_sensor

    quiet = SensorModel(
        name="characterised",
        bias_g=2e-4,
        noise_density_g_per_rthz=20e-6,
        bandwidth_hz=10.0,
        lsb_per_g=2.0**18,
        range_g=2.0,
    )
    path = save_sensor(quiet, tmp_path / "mine.toml")
    rc = main(
        [
            "select",
            "--pitch-range",
            "60",
            "--accuracy",
            "0.1",
            "--part",
            str(path),
            "--part",
            "ADXL325",
            "--json",
        ]
    )
    assert rc == 0
    rows = json.loads(capsys.readouterr().out)["parts"]
    assert rows[0]["part"] == "characterised" and rows[0]["meets"] is True
    assert rows[0]["complete"] is True and rows[0]["dominant_term"] == "bias"


def test_calibration_replaces_absent_figures_by_residuals() -> None:
    part = _part("gappy")
    part = PartSpec(
        **{
            **part.__dict__,
            "figures": {
                k: v
                for k, v in part.figures.items()
                if k not in ("zero_g_offset_mg", "nonlinearity_pct_fs")
            },
        }
    )
    c = select_parts(
        [part], ENV, math.radians(5.0), calibrated=True, residuals=CalibrationResiduals(bias_g=2e-3)
    )[0]
    np.testing.assert_allclose(c.model.bias_g, 2e-3)  # what calibration leaves, not 0
    assert c.missing == ("nonlinearity_pct_fs",)  # calibration does not remove this one


def test_model_gaps_follow_the_notes() -> None:
    from inclino.design.selection import model_gaps

    m = SensorModel(notes=("absent: noise_density_ug_per_rthz (x)", "absent: zero_g_offset_mg (x)"))
    assert model_gaps(m) == ("noise_density_ug_per_rthz", "zero_g_offset_mg")
    assert model_gaps(m.at(noise_rms_g=1e-3)) == ("zero_g_offset_mg",)
