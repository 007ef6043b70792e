"""inclino.noise.recording: a recording's static runs, its noise terms, the averaging answer."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from inclino.errors import InputError
from inclino.noise.allan import simulate_noise
from inclino.noise.averaging import averaging_curve
from inclino.noise.characterize import characterize
from inclino.noise.recording import (
    MIN_FIT_SAMPLES,
    characterize_readings,
    read_static_segments,
    split_at_gaps,
    time_backwards_note,
    write_characterization,
)
from inclino.sensor.io import load_sensor

RATE_HZ = 100.0


def _noise(n: int, seed: int) -> np.ndarray:
    y = np.stack(
        [
            simulate_noise(
                n, RATE_HZ, noise_density_per_rthz=150e-6, rng=np.random.default_rng([seed, i])
            )
            for i in range(3)
        ],
        -1,
    )
    return y + [0.0, 0.0, 1.0]


def _write(path: Path, accel_g: np.ndarray, t: np.ndarray | None = None) -> Path:
    t = np.arange(accel_g.shape[0]) / RATE_HZ if t is None else t
    rows = "\n".join(
        f"{ti:.6f},{a[0]:.9f},{a[1]:.9f},{a[2]:.9f}" for ti, a in zip(t, accel_g, strict=True)
    )
    path.write_text("# unit: g\nt,ax,ay,az\n" + rows + "\n")
    return path


def test_split_at_gaps_skipped_row_late_and_backward_time() -> None:
    row = np.array([2, 3, 4, 6, 7, 8, 9, 10])  # line 5 skipped
    t = np.array([0.0, 0.01, 0.02, 0.03, 0.04, 0.2, 0.21, 0.1])  # late at 5, back at 7
    runs = split_at_gaps(row, t, RATE_HZ)
    assert [(r.start, r.stop) for r in runs] == [(0, 3), (3, 5), (5, 7), (7, 8)]
    assert split_at_gaps(np.arange(5), None, RATE_HZ) == [slice(0, 5)]


def test_time_backwards_note_counts_and_names_the_first() -> None:
    class Rec:
        t = np.array([0.0, 1.0, 0.5, 2.0, 2.0])
        row = np.array([3, 4, 5, 6, 7])

    note = time_backwards_note(Rec(), "f.csv", "each starts a new segment")
    assert note is not None
    assert note.startswith("f.csv: time t does not increase 2 times (first: line 5")
    Rec.t = np.arange(5.0)
    assert time_backwards_note(Rec(), "f.csv", "x") is None


def test_found_segments_and_fill_rows_skipped(tmp_path: Path) -> None:
    accel = _noise(4000, 1)
    accel[100:103] = 0.0  # a logger's fill value
    readings = read_static_segments(_write(tmp_path / "r.csv", accel), min_static_s=1.0)
    assert readings.rate_hz == pytest.approx(RATE_HZ)
    assert readings.found is not None and readings.temperatures_c is None
    assert readings.fill_note is not None and "3 rows skipped" in readings.fill_note
    n = sum(s.shape[0] for s in readings.segments_g)
    assert 0 < n <= 4000 - 3
    for seg in readings.segments_g:
        assert not np.any(np.all(seg == 0.0, axis=1))


def test_given_sections_are_taken_and_checked(tmp_path: Path) -> None:
    path = _write(tmp_path / "r.csv", _noise(3000, 2))
    sections = tmp_path / "s.json"
    sections.write_text(
        json.dumps({"a": {"start": 0, "end": 1000}, "b": {"start": 1500, "end": 3000}})
    )
    readings = read_static_segments(path, sections=sections, use=["b"])
    assert readings.found is None and readings.description == "r.csv sections b"
    assert [s.shape[0] for s in readings.segments_g] == [1500]
    np.testing.assert_allclose(readings.segments_g[0][0], _noise(3000, 2)[1500], atol=1e-8)
    sections.write_text(json.dumps({"a": {"start": 0, "end": 5000}}))
    with pytest.raises(InputError, match="outside the 3000 samples"):
        read_static_segments(path, sections=sections)
    with pytest.raises(InputError, match="needs --sections"):
        read_static_segments(path, use=["a"])


def test_characterize_readings_equals_the_api_by_hand(tmp_path: Path) -> None:
    accel = _noise(2**13, 3)
    path = _write(tmp_path / "r.csv", accel)
    sections = tmp_path / "s.json"
    sections.write_text(json.dumps({"all": {"start": 0, "end": accel.shape[0]}}))
    readings = read_static_segments(path, sections=sections)
    study = characterize_readings(readings, target_deg=0.05, k_sigma=2.0, name="mine")
    by_hand = characterize(readings.segments_g, readings.rate_hz, source=readings.description)
    for a, b in zip(study.characterization.axes, by_hand.axes, strict=True):
        assert a.noise_density.value == b.noise_density.value
    assert study.sensor.name == "mine"
    assert abs(study.pitch_rad) < 0.01 and abs(study.roll_rad) < 0.01  # level recording
    assert study.observed_s == pytest.approx(accel.shape[0] / RATE_HZ / 2, rel=1e-3)
    d = study.averaging_dict()
    assert d["target"]["k_sigma"] == 2.0 and d["target"]["target_deg"] == pytest.approx(0.05)
    assert d["curve"]["tau_s"][0] == pytest.approx(1.0 / RATE_HZ)
    cur = study.decade_curve()
    assert cur.tau_s[0] == pytest.approx(1.0 / RATE_HZ) and np.all(np.diff(cur.tau_s) > 0)
    ref = averaging_curve(study.allan_model, cur.tau_s, pitch_rad=study.pitch_rad)
    np.testing.assert_allclose(cur.pitch_std_rad, ref.pitch_std_rad, rtol=1e-6)

    written = write_characterization(study, tmp_path / "out")
    names = sorted(p.name for p in written)
    assert "mine.toml" in names and "characterization.json" in names
    assert all(p.is_file() for p in written)
    assert load_sensor(str(tmp_path / "out" / "mine.toml")).name == "mine"


def test_steep_recording_answers_level_and_too_short_is_refused(tmp_path: Path) -> None:
    accel = _noise(2**12, 4)[:, [2, 1, 0]]  # x up: pitch 90 deg
    path = _write(tmp_path / "r.csv", accel)
    sections = tmp_path / "s.json"
    sections.write_text(json.dumps({"all": {"start": 0, "end": accel.shape[0]}}))
    study = characterize_readings(read_static_segments(path, sections=sections))
    assert study.pitch_rad == 0.0 and study.attitude_note is not None
    sections.write_text(json.dumps({"all": {"start": 0, "end": MIN_FIT_SAMPLES - 1}}))
    with pytest.raises(InputError):
        characterize_readings(read_static_segments(path, sections=sections))
