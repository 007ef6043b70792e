"""inclino.recording_calibration: a calibration from a recording file, a file compensated."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from inclino.calibration import CalibrationResult, calibrate_six_position, calibrate_turntable
from inclino.errors import InputError
from inclino.io.recording import read_recording
from inclino.recording_calibration import (
    StreamedMedian,
    calibrate_recording,
    compensate_recording,
)

RATE_HZ = 100.0
BIAS_G = np.array([0.02, -0.01, 0.015])
SCALE = np.array([1.01, 0.99, 1.005])
UP = {
    "x_p": [1, 0, 0],
    "x_a": [-1, 0, 0],
    "y_p": [0, 1, 0],
    "y_a": [0, -1, 0],
    "z_p": [0, 0, 1],
    "z_a": [0, 0, -1],
}


def _six_position(tmp_path: Path, fill_rows: int = 0) -> tuple[Path, Path, np.ndarray]:
    """Six orientations of 300 samples each (g), then ``fill_rows`` rows of 0, 0, 0."""
    rng = np.random.default_rng(5)
    blocks, sections, start = [], {}, 0
    for name, up in UP.items():
        raw = BIAS_G + SCALE * np.asarray(up, float) + rng.normal(0, 1e-4, (300, 3))
        raw = np.round(raw, 8)  # as written
        blocks.append(raw)
        sections[name] = {"start": start, "end": start + 300}
        start += 300
    accel = np.concatenate(blocks + [np.zeros((fill_rows, 3))])
    t = np.arange(accel.shape[0]) / RATE_HZ
    body = "\n".join(f"{ti:.4f},{a[0]:.8f},{a[1]:.8f},{a[2]:.8f}" for ti, a in zip(t, accel))
    path = tmp_path / "six.csv"
    path.write_text("# unit: g\nt,ax,ay,az\n" + body + "\n")
    spath = tmp_path / "sections.json"
    spath.write_text(json.dumps(sections))
    return path, spath, accel[: 6 * 300]


def test_six_position_from_file_equals_the_method_on_its_arrays(tmp_path: Path) -> None:
    path, spath, accel = _six_position(tmp_path, fill_rows=4)
    heard: list[str] = []
    result = calibrate_recording(
        str(path), method="six-position", sections_path=str(spath), notify=heard.append
    )
    sections = {k: (v["start"], v["end"]) for k, v in json.loads(spath.read_text()).items()}
    direct = calibrate_six_position(accel, sections, unit="g")
    np.testing.assert_allclose(result.calibration.bias, direct.bias, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(result.calibration.matrix, direct.matrix, rtol=1e-12)
    np.testing.assert_allclose(result.calibration.bias, BIAS_G, atol=1e-4)
    assert result.sections == sections and result.recording is not None
    assert result.recording.n == 6 * 300  # the fill rows dropped
    assert len(heard) == 1 and "4 rows skipped: ax, ay, az all exactly 0" in heard[0]
    assert result.notes == tuple(heard)
    norms = result.section_norms()
    assert [r["name"] for r in norms] == list(UP)
    for r in norms:
        seg = accel[r["start"] : r["end"]]
        assert r["norm_before"] == pytest.approx(np.mean(np.linalg.norm(seg, axis=1)))
        assert abs(r["norm_after"] - 1.0) < 1e-4


def test_sections_beyond_the_recording_are_refused_naming_both_files(tmp_path: Path) -> None:
    path, spath, _ = _six_position(tmp_path)
    spec = json.loads(spath.read_text())
    spec["z_a"]["end"] = 5000
    spath.write_text(json.dumps(spec))
    with pytest.raises(InputError, match="z_a ends at sample 5000"):
        calibrate_recording(str(path), method="six-position", sections_path=str(spath))


def _turntable(tmp_path: Path) -> tuple[Path, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(6)
    pitch = np.repeat(np.radians([0.0, 30.0, -30.0, 60.0, -60.0, 0.0, 0.0, 80.0]), 200)
    roll = np.repeat(np.radians([0.0, 0.0, 90.0, 45.0, -135.0, 180.0, -90.0, 10.0]), 200)
    g = np.stack(
        [-np.sin(pitch), np.cos(pitch) * np.sin(roll), np.cos(pitch) * np.cos(roll)], axis=-1
    )
    accel = BIAS_G + SCALE * g + rng.normal(0, 1e-4, g.shape)
    position = np.repeat(np.arange(8), 200)
    rows = "\n".join(
        f"{p},{np.degrees(a):.10f},{np.degrees(b):.10f},{x[0]:.8f},{x[1]:.8f},{x[2]:.8f}"
        for p, a, b, x in zip(position, pitch, roll, accel)
    )
    path = tmp_path / "turntable.csv"
    path.write_text("# unit: g\nposition,ref_pitch_deg,ref_roll_deg,ax,ay,az\n" + rows + "\n")
    return path, accel, pitch, roll


def test_streamed_turntable_equals_the_whole_fit(tmp_path: Path) -> None:
    path, _, _, _ = _turntable(tmp_path)
    streamed = calibrate_recording(str(path), method="turntable")
    assert streamed.recording is None and streamed.sections == {}
    assert streamed.section_norms() == []
    rec = read_recording(path)
    assert rec.ref_pitch_deg is not None and rec.ref_roll_deg is not None
    whole = calibrate_turntable(
        rec.accel, np.radians(rec.ref_pitch_deg), np.radians(rec.ref_roll_deg), unit="g"
    )
    np.testing.assert_allclose(streamed.calibration.bias, whole.bias, atol=1e-9)
    np.testing.assert_allclose(streamed.calibration.matrix, whole.matrix, rtol=1e-9)
    np.testing.assert_allclose(streamed.calibration.bias, BIAS_G, atol=2e-4)


def test_gravity_in_the_wrong_unit_is_refused(tmp_path: Path) -> None:
    path, _, _, _ = _turntable(tmp_path)
    with pytest.raises(InputError, match="--gravity is local gravity"):
        calibrate_recording(str(path), method="turntable", gravity_out=9.81)


def test_compensate_writes_the_calibrated_recording(tmp_path: Path) -> None:
    path, spath, accel = _six_position(tmp_path, fill_rows=2)
    cal = calibrate_recording(str(path), method="six-position", sections_path=str(spath))
    cal_path = tmp_path / "cal.json"
    cal_path.write_text(cal.calibration.to_json())
    out = tmp_path / "comp.csv"
    heard: list[str] = []
    summary = compensate_recording(str(path), str(cal_path), str(out), notify=heard.append)
    assert summary.n_samples == 6 * 300 and summary.unit_out == "g"
    assert abs(summary.median_norm_after - 1.0) < 1e-3
    assert summary.median_norm_before == pytest.approx(np.median(np.linalg.norm(accel, axis=1)))
    assert summary.notes == tuple(heard) and "2 rows skipped" in heard[0]
    written = read_recording(out)
    loaded = CalibrationResult.load(cal_path)
    np.testing.assert_allclose(written.accel, loaded.apply(accel, unit="g"), atol=1e-6)
    assert summary.to_dict()["out"] == str(out)
    with pytest.raises(InputError, match="exists"):  # never over an output without force
        compensate_recording(str(path), str(cal_path), str(out))


def test_streamed_median_exact_in_one_chunk_and_close_across_chunks() -> None:
    rng = np.random.default_rng(7)
    values = rng.uniform(0.5, 1.5, 10_001)
    m = StreamedMedian()
    m.add(values)
    assert m.value() == np.median(values)
    m = StreamedMedian()
    for chunk in np.array_split(values, 7):
        m.add(chunk)
    m0 = float(np.median(np.array_split(values, 7)[0]))
    assert abs(m.value() - np.median(values)) <= 2e-6 * m0 * 4  # half a bin of 4 m0 / 2^20
    assert np.isnan(StreamedMedian().value())
