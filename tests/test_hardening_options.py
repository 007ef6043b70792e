"""Option values a user can get wrong (NaN, inf, 0, negative, 1e308, text): one line and
exit code 2, or a result; never a traceback, never a warning (pytest makes them errors)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from inclino.cli.main import main

sys.path.insert(0, str(Path(__file__).resolve().parent))
from corpus.generate import SENSOR_TOML, baseline_turntable_csv, multi_position_csv  # noqa: E402

BAD = ["nan", "inf", "-inf", "1e308", "abc"]


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("options")
    out = {"turntable": d / "turntable.csv", "multi": d / "multi.csv", "sensor": d / "s.toml"}
    out["turntable"].write_text(baseline_turntable_csv())
    out["multi"].write_text(multi_position_csv())
    out["sensor"].write_text(SENSOR_TOML)
    return out


def _run(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str]:
    capsys.readouterr()
    code = main(argv)
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code in (0, 2), err
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("inclino: error: "), err
    return code, err


CALIBRATE_REFUSED = (
    [
        (opt, v)
        for opt in ("--init-static", "--window", "--rate", "--threshold")
        for v in BAD + ["0", "-1"]
    ]
    + [("--min-static", v) for v in BAD + ["-1"]]
    + [("--gravity", v) for v in BAD + ["0", "-1", "1e-300", "9.80665"]]
    + [("--temperature-degree", v) for v in ("-1", "100", "x")]
)


@pytest.mark.parametrize("opt,value", CALIBRATE_REFUSED)
def test_calibrate_refuses_option_values_no_recording_can_have(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str], opt: str, value: str
) -> None:
    method = "turntable" if opt in ("--gravity", "--temperature-degree") else "multi-position"
    file = files["turntable" if method == "turntable" else "multi"]
    code, err = _run(capsys, ["calibrate", str(file), "--method", method, opt, value])
    assert code == 2 and (opt in err or "--temperature-degree" in err), err


def test_calibrate_accepts_local_gravity(
    files: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    code, _ = _run(
        capsys,
        ["calibrate", str(files["turntable"]), "--method", "turntable", "--gravity", "0.9981"],
    )
    assert code == 0


SENSOR_OPTIONS = [
    ["budget", "--sensor", "ADXL355", "--pitch-range", "30", "--averaging", "1e308"],
    ["budget", "--sensor", "ADXL355", "--pitch-range", "30", "--bandwidth", "1e308"],
    ["budget", "--sensor", "ADXL355", "--pitch-range", "30", "--temperature", "1e308:1e308"],
    ["budget", "--sensor", "ADXL355", "--pitch-range", "30", "--temperature", "-300:25"],
    ["budget", "--sensor", "ADXL355", "--pitch-range", "30", "--temperature", "nan"],
    ["model", "--bias", "1e308"],
    ["model", "--noise", "1e308"],
    ["model", "--bias", "nan"],
    ["model", "--noise", "inf,0,0"],
    ["model", "--pitch", "nan"],
    ["model", "--pitch", "1e308"],
    ["model", "--sensor", "ADXL355", "--temperature", "1e308"],
    ["model", "--sensor", "ADXL355", "--temperature", "nan"],
    ["firmware-header", "{cal}", "--zero-g-counts", "1e308"],
    ["select", "--pitch-range", "30", "--accuracy", "nan"],
]


@pytest.mark.parametrize("argv", SENSOR_OPTIONS, ids=[" ".join(a[-2:]) for a in SENSOR_OPTIONS])
def test_absurd_model_options_are_refused_in_one_line(
    argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from inclino.calibration import CalibrationResult

    cal = tmp_path / "cal.json"
    cal.write_text(
        CalibrationResult(
            bias=[0.0, 0.0, 0.0],
            matrix=[[1, 0, 0], [0, 1, 0], [0, 0, 1]],
            unit_in="counts",
            unit_out="g",
            method="truth",
            gravity_out=1.0,
            residual_rms=0.0,
            parameter_covariance=[[0.0] * 12] * 12,
        ).to_json()
    )
    code, _ = _run(capsys, [a.replace("{cal}", str(cal)) for a in argv])
    assert code == 2
