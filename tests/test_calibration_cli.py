"""``inclino calibrate`` and ``inclino compensate`` on files, through the entry point."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from inclino.calibration import CalibrationResult, TemperatureModel
from inclino.calibration.simulate import random_orientations, simulate_recording
from inclino.cli.main import main
from inclino.experiment.fit import LinearAccelError
from inclino.experiment.turntable import simulate_recording as turntable_recording
from inclino.io.recording import read_recording
from inclino.protocol import paper_roll

M_TRUE = np.array([[1.02, 0.004, -0.006], [0.0, 0.985, 0.003], [0.0, 0.0, 1.01]])
B_TRUE = np.array([0.02, -0.015, 0.03])


def run(capsys, *args: str) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def truth(unit_in="g", matrix=M_TRUE, bias=B_TRUE, temperature=None) -> CalibrationResult:
    return CalibrationResult(
        bias=bias,
        matrix=matrix,
        unit_in=unit_in,
        unit_out="g",
        method="truth",
        gravity_out=1.0,
        residual_rms=0.0,
        parameter_covariance=np.zeros((12, 12)),
        temperature=temperature,
    )


def write_csv(path: Path, cols: dict[str, np.ndarray], unit: str) -> Path:
    names = list(cols)
    data = np.column_stack([cols[k] for k in names])
    header = f"unit: {unit}\n" + ",".join(names)
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.9g")
    # np.savetxt writes the header without '#': prefix the metadata line.
    text = path.read_text().splitlines()
    text[0] = "# " + text[0]
    path.write_text("\n".join(text) + "\n")
    return path


def multi_position_file(tmp_path, *, n_pos=36, unit="g", cal=None, seed=1) -> Path:
    pitch, roll = random_orientations(n_pos, rng=seed)
    sim = simulate_recording(
        cal or truth(),
        pitch,
        roll,
        noise_std=1e-3 if unit == "g" else 1.0,
        rate_hz=100.0,
        static_s=2.0,
        move_s=1.0,
        init_static_s=3.0,
        rng=seed + 1,
    )
    cols = {"t": sim.t, "ax": sim.accel[:, 0], "ay": sim.accel[:, 1], "az": sim.accel[:, 2]}
    return write_csv(tmp_path / "multi.csv", cols, unit)


def test_multi_position_from_a_t_ax_ay_az_csv(tmp_path, capsys):
    path = multi_position_file(tmp_path)
    out_json = tmp_path / "cal.json"
    code, out, err = run(
        capsys,
        "calibrate",
        path,
        "--method",
        "multi-position",
        "--init-static",
        "3",
        "--out",
        out_json,
        "--json",
    )
    assert code == 0, err
    d = json.loads(out)
    for key in (
        "bias",
        "matrix",
        "unit_in",
        "unit_out",
        "residual_rms",
        "n_intervals",
        "parameter_std",
        "format_version",
    ):
        assert key in d
    assert d["n_intervals"] == 36 and d["unit_in"] == "g" and d["unit_out"] == "g"
    std_b = np.array(d["parameter_std"]["bias"])
    assert np.all(np.abs(np.array(d["bias"]) - B_TRUE) < 4 * std_b)
    assert CalibrationResult.load(out_json).n_intervals == 36
    # The readable table names the parameters and the |a| spread before and after.
    code, out, _ = run(
        capsys, "calibrate", path, "--method", "multi-position", "--init-static", "3"
    )
    assert code == 0 and "b_x" in out and "spread" in out


def test_multi_position_in_counts_keeps_the_bias_in_counts(tmp_path, capsys):
    # A 12-bit part: 1000 counts/g about 2048 counts; the calibration maps counts to g.
    cal_counts = truth(unit_in="counts", matrix=M_TRUE / 1000.0, bias=2048 + 1000 * B_TRUE)
    path = multi_position_file(tmp_path, unit="counts", cal=cal_counts)
    text = path.read_text().replace("# unit: counts", "# unit: counts\n# counts_per_g: 1000")
    path.write_text(text)
    code, out, err = run(
        capsys, "calibrate", path, "--method", "multi-position", "--init-static", "3", "--json"
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["unit_in"] == "counts" and d["unit_out"] == "g"
    np.testing.assert_allclose(d["bias"], 2048 + 1000 * B_TRUE, atol=0.5)
    np.testing.assert_allclose(np.array(d["matrix"]) * 1000, M_TRUE, atol=2e-3)


def test_too_few_intervals_is_one_line_and_exit_2(tmp_path, capsys):
    path = multi_position_file(tmp_path, n_pos=6)
    code, out, err = run(
        capsys, "calibrate", path, "--method", "multi-position", "--init-static", "3"
    )
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("inclino: error: found 6 static intervals")


def test_turntable_calibrate_then_compensate(tmp_path, capsys):
    sensor = LinearAccelError(
        bias_g=[0.012, -0.008, 0.015],
        scale_error=[0.02, -0.015, 0.01],
        misalignment=[[0, 0.004, -0.006], [0.003, 0, 0.003], [-0.002, 0.001, 0]],
        covariance_g2=np.eye(3) * 1e-6,
    )
    run_ = turntable_recording(paper_roll(samples=20), sensor, tmp_path / "tt.csv", rng=3)
    cal_path = tmp_path / "tt.json"
    code, out, err = run(
        capsys, "calibrate", run_.path, "--method", "turntable", "--out", cal_path, "--json"
    )
    assert code == 0, err
    d = json.loads(out)
    np.testing.assert_allclose(d["bias"], [0.012, -0.008, 0.015], atol=5e-4)
    assert d["residual_rms"] == pytest.approx(1e-3, rel=0.05)
    comp = tmp_path / "tt_comp.csv"
    code, out, err = run(capsys, "compensate", run_.path, "--calibration", cal_path, "--out", comp)
    assert code == 0, err
    before = read_recording(run_.path)
    after = read_recording(comp)
    assert after.n == before.n and after.unit == "g"
    np.testing.assert_array_equal(after.ref_pitch_deg, before.ref_pitch_deg)

    # |a| per position: off by up to 2.5 % before; after, within the noise of a 20-sample
    # mean (1 mg / sqrt(20) = 0.22 mg, 5 sigma = 1.1 mg) plus the calibration's own error.
    def per_position(rec):
        norm = np.linalg.norm(rec.accel, axis=1)
        return np.bincount(rec.position, norm) / np.bincount(rec.position)

    assert np.max(np.abs(per_position(before) - 1.0)) > 1e-2
    assert np.max(np.abs(per_position(after) - 1.0)) < 1.5e-3


def test_turntable_with_temperature_from_the_cli(tmp_path, capsys):
    drift = TemperatureModel(
        reference_c=25.0, bias_coeffs=[[2e-4, -1.5e-4, 1e-4]], scale_coeffs=[[1.5e-4, -1e-4, 2e-4]]
    )
    sensor = truth(temperature=drift)
    faces = np.radians(
        [
            [0, 0],
            [0, 180],
            [90, 0],
            [-90, 0],
            [0, 90],
            [0, -90],
            [35.26, 45],
            [35.26, 225],
            [-35.26, 135],
            [-35.26, 315],
        ]
    )
    temps = np.repeat([-20.0, 25.0, 70.0], len(faces))
    pitch, roll = np.tile(faces[:, 0], 3), np.tile(faces[:, 1], 3)
    sim = simulate_recording(
        sensor, pitch, roll, noise_std=1e-3, temperature_c=temps, static_s=0.5, move_s=0.0, rng=4
    )
    path = write_csv(tmp_path / "chamber.csv", sim.columns(static_only=True), "g")
    cal_path = tmp_path / "chamber.json"
    code, out, err = run(
        capsys,
        "calibrate",
        path,
        "--method",
        "turntable",
        "--temperature-degree",
        "1",
        "--out",
        cal_path,
        "--json",
    )
    assert code == 0, err
    d = json.loads(out)
    np.testing.assert_allclose(d["temperature"]["bias_coeffs"], drift.bias_coeffs, atol=1e-5)
    assert d["residual_rms"] == pytest.approx(1e-3, rel=0.1)
    # Compensation uses each row's temperature: every sample back to the truth (noise only).
    comp = tmp_path / "chamber_comp.csv"
    code, _, err = run(capsys, "compensate", path, "--calibration", cal_path, "--out", comp)
    assert code == 0, err
    after = read_recording(comp)
    a_true = sim.accel_true[sim.static]
    assert np.sqrt(np.mean((after.accel - a_true) ** 2)) == pytest.approx(1e-3, rel=0.1)


def test_six_position_on_the_real_session(shared_data, tmp_path, capsys):
    folder = shared_data / "imucal-ferraris"
    csv = folder / "example_ferraris_session.csv"
    common = (
        "--method",
        "six-position",
        "--unit",
        "mps2",
        "--gravity",
        "9.81",
        "--accel-columns",
        "acc_x,acc_y,acc_z",
    )
    code, out, err = run(
        capsys,
        "calibrate",
        csv,
        *common,
        "--sections",
        folder / "example_ferraris_session_list.json",
        "--json",
    )
    assert code == 0, err
    d = json.loads(out)
    t = np.linalg.inv(np.array(d["matrix"]))
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), [0.9967, 1.0024, 1.0234], atol=5e-5)
    assert [s["name"] for s in d["sections"]] == ["x_p", "x_a", "y_p", "y_a", "z_p", "z_a"]
    assert all(abs(s["norm_after"] - 9.81) < 0.015 for s in d["sections"])
    # Automatic sections: the session has no t column, so the rate is given.
    code, out, err = run(capsys, "calibrate", csv, *common, "--rate", "102.4", "--init-static", "3")
    assert code == 0, err
    assert "x_p" in out and "z_a" in out
    code, _, err = run(capsys, "calibrate", csv, *common, "--init-static", "3")
    assert code == 2 and "--rate" in err


def test_compensate_refuses_a_unit_mismatch(tmp_path, capsys):
    path = multi_position_file(tmp_path)
    cal = truth(unit_in="mps2")
    cal.save(tmp_path / "c.json")
    code, _, err = run(
        capsys,
        "compensate",
        path,
        "--calibration",
        tmp_path / "c.json",
        "--out",
        tmp_path / "o.csv",
        "--unit",
        "g",
    )
    assert code == 2 and "'mps2'" in err and len(err.strip().splitlines()) == 1


def test_bad_calibration_file_is_one_line(tmp_path, capsys):
    path = multi_position_file(tmp_path)
    (tmp_path / "bad.json").write_text('{"bias": [0, 0, 0]}')
    code, _, err = run(
        capsys,
        "compensate",
        path,
        "--calibration",
        tmp_path / "bad.json",
        "--out",
        tmp_path / "o.csv",
    )
    assert code == 2 and "format_version" in err


def test_threshold_auto_searches_tedaldi_factors(tmp_path, capsys):
    path = multi_position_file(tmp_path)
    code, out, err = run(
        capsys,
        "calibrate",
        path,
        "--method",
        "multi-position",
        "--init-static",
        "3",
        "--threshold",
        "auto",
        "--json",
    )
    assert code == 0, err
    assert "threshold factor" in err
    d = json.loads(out)
    assert d["n_intervals"] == 36
    assert np.all(np.abs(np.array(d["bias"]) - B_TRUE) < 4 * np.array(d["parameter_std"]["bias"]))
    code, _, err = run(
        capsys, "calibrate", path, "--method", "multi-position", "--threshold", "lots"
    )
    assert code == 2 and "'auto'" in err


@pytest.mark.parametrize(
    ("key", "text", "said"),
    [
        ("n_intervals", "Infinity", "whole number"),  # an OverflowError once
        ("n_intervals", "NaN", "whole number"),
        ("n_samples", "2.5", "whole number"),
        ("n_samples", "-3", "negative"),
    ],
)
def test_compensate_refuses_a_calibration_with_a_bad_count(tmp_path, capsys, key, text, said):
    path = multi_position_file(tmp_path)
    cal_text = truth().to_json()
    d = json.loads(cal_text)
    d[key] = "@@"
    (tmp_path / "c.json").write_text(json.dumps(d).replace('"@@"', text))
    code, _, err = run(
        capsys,
        "compensate",
        path,
        "--calibration",
        tmp_path / "c.json",
        "--out",
        tmp_path / "o.csv",
    )
    assert code == 2 and key in err and said in err, err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o.csv").exists()
