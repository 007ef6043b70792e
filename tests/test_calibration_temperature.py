"""Temperature: simulated chamber data with bias and scale drifting, calibrated and
compensated; tilt error over temperature before and after."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from inclino.calibration import CalibrationResult, TemperatureModel, calibrate_turntable
from inclino.calibration.turntable import reference_accel
from inclino.errors import InputError
from inclino.tilt import tilt, wrap_angle

M_TRUE = np.array([[1.02, 0.004, -0.006], [0.003, 0.985, 0.003], [-0.002, 0.001, 1.01]])
B_TRUE = np.array([0.012, -0.008, 0.015])
# Drift (per degC and per degC^2 about 25 degC): bias 0.2 mg/K class, scale 150 ppm/K class.
DRIFT = TemperatureModel(
    reference_c=25.0,
    bias_coeffs=[[2e-4, -1.5e-4, 1e-4], [1e-6, 0.0, -2e-6]],
    scale_coeffs=[[1.5e-4, -1e-4, 2e-4], [0.0, 1e-6, 0.0]],
)
TRUTH = CalibrationResult(
    bias=B_TRUE,
    matrix=M_TRUE,
    unit_in="g",
    unit_out="g",
    method="truth",
    gravity_out=1.0,
    residual_rms=0.0,
    parameter_covariance=np.zeros((12, 12)),
    temperature=DRIFT,
)
CHAMBER_C = np.array([-40.0, -20.0, 0.0, 25.0, 45.0, 65.0, 85.0])
NOISE = 1e-3


def chamber_run(rng):
    """The 14 orientations (six faces and eight diagonals) at each chamber temperature,
    50 samples each."""
    faces_p = np.radians([0, 0, 90, -90, 0, 0])
    faces_r = np.radians([0, 180, 0, 0, 90, -90])
    diag_p = np.radians([35.26] * 4 + [-35.26] * 4)
    diag_r = np.radians([45, 135, 225, 315] * 2)
    p0 = np.concatenate([faces_p, diag_p])
    r0 = np.concatenate([faces_r, diag_r])
    n = 50
    pitch = np.tile(np.repeat(p0, n), CHAMBER_C.size)
    roll = np.tile(np.repeat(r0, n), CHAMBER_C.size)
    temp = np.repeat(CHAMBER_C, p0.size * n)
    a_true = reference_accel(pitch, roll, 1.0)
    raw = TRUTH.raw_from_true(a_true, temp) + NOISE * rng.standard_normal(a_true.shape)
    return raw, pitch, roll, temp


def tilt_error_over_temperature(cal, *, use_temperature):
    """Largest |pitch error| and |roll error| (deg) over pitch -60..60, roll 0..330 at each
    chamber temperature, noise-free readings; shape (T,), (T,)."""
    pp, rr = np.meshgrid(np.radians(np.arange(-60, 61, 10)), np.radians(np.arange(0, 331, 30)))
    pp, rr = pp.ravel(), rr.ravel()
    a_true = reference_accel(pp, rr, 1.0)
    out_p, out_r = [], []
    for t in CHAMBER_C:  # seven temperatures
        raw = TRUTH.raw_from_true(a_true, np.full(pp.size, t))
        if use_temperature:
            a = cal.apply(raw, unit="g", temperature_c=np.full(pp.size, t))
        else:
            a = replace(cal, temperature=None).apply(raw, unit="g")
        res = tilt(a)
        out_p.append(np.degrees(np.max(np.abs(res.pitch - pp))))
        out_r.append(np.degrees(np.max(np.abs(wrap_angle(res.roll - rr)))))
    return np.array(out_p), np.array(out_r)


def test_chamber_calibration_recovers_the_drift_and_flattens_the_tilt_error():
    raw, pitch, roll, temp = chamber_run(np.random.default_rng(21))
    at25 = temp == 25.0
    room = calibrate_turntable(raw[at25], pitch[at25], roll[at25], unit="g")
    full = calibrate_turntable(raw, pitch, roll, unit="g", temperature_c=temp, temperature_degree=2)
    assert full.temperature is not None and full.temperature.reference_c == 25.0
    # The drift coefficients come back (their size over the +-60 degC span: 12 mg at most).
    span = np.array([[60.0], [3600.0]])
    np.testing.assert_allclose(
        full.temperature.bias_coeffs * span, DRIFT.bias_coeffs * span, atol=2e-4
    )
    np.testing.assert_allclose(
        full.temperature.scale_coeffs * span, DRIFT.scale_coeffs * span, atol=3e-4
    )
    assert full.residual_rms == pytest.approx(NOISE, rel=0.05)
    before_p, before_r = tilt_error_over_temperature(room, use_temperature=False)
    after_p, after_r = tilt_error_over_temperature(full, use_temperature=True)
    # Calibrated at room temperature only, the error grows to about a degree at the ends
    # of the range; with b(T) and scale(T) it stays at the calibration's own uncertainty.
    assert before_p.max() > 0.5 and before_r.max() > 0.5
    assert after_p.max() < 0.02 and after_r.max() < 0.03
    i25 = int(np.flatnonzero(CHAMBER_C == 25.0)[0])
    assert before_p[i25] < 0.02  # at its own temperature the room calibration is fine


def test_a_single_temperature_cannot_fit_a_drift():
    raw, pitch, roll, temp = chamber_run(np.random.default_rng(22))
    sel = temp == 25.0
    with pytest.raises(InputError, match="single temperature"):
        calibrate_turntable(
            raw[sel], pitch[sel], roll[sel], unit="g", temperature_c=temp[sel], temperature_degree=1
        )


def test_degree_needs_enough_temperatures():
    raw, pitch, roll, temp = chamber_run(np.random.default_rng(23))
    sel = np.isin(temp, [0.0, 25.0])
    with pytest.raises(InputError, match="needs at least 3 temperatures, the recording has 2"):
        calibrate_turntable(
            raw[sel], pitch[sel], roll[sel], unit="g", temperature_c=temp[sel], temperature_degree=2
        )
