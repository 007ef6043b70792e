"""The calibration's own uncertainty carried into the tilt accuracy after compensation."""

from __future__ import annotations

import numpy as np

from inclino.calibration import CalibrationResult, calibrate_multi_position, residual_error_model
from inclino.calibration.simulate import random_orientations
from inclino.calibration.static import StaticIntervals
from inclino.calibration.turntable import reference_accel
from inclino.design.propagation import propagate
from inclino.sensor.error_source import AccelErrorSource
from inclino.tilt import tilt, wrap_angle

U_TRUE = np.array([[1.02, 0.004, -0.006], [0.0, 0.985, 0.003], [0.0, 0.0, 1.01]])
B_TRUE = np.array([0.02, -0.015, 0.03])


def test_residual_error_model_is_an_accel_error_source():
    cal = CalibrationResult(
        bias=B_TRUE,
        matrix=U_TRUE,
        unit_in="g",
        unit_out="g",
        method="x",
        gravity=1.0,
        residual_rms=0.0,
        parameter_covariance=np.eye(12) * 1e-8,
    )
    model = residual_error_model(cal, noise_std_g=1e-3)
    assert isinstance(model, AccelErrorSource)
    a = reference_accel(np.radians([0.0, 30.0]), np.radians([0.0, 45.0]), 1.0)
    cov = model.noise_covariance(a)
    assert cov.shape == (2, 3, 3)
    np.testing.assert_allclose(cov, np.swapaxes(cov, -1, -2))
    assert np.all(np.linalg.eigvalsh(cov) > 0)
    # Sampling reproduces the covariance within 4 standard errors of each element,
    # se(S_ij) = sqrt((S_ii S_jj + S_ij^2) / N).
    n = 4000
    draws = model.sample(np.broadcast_to(a[1], (n, 3)), rng=1) - a[1]
    c = cov[1]
    se = np.sqrt((np.outer(np.diag(c), np.diag(c)) + c**2) / n)
    assert np.all(np.abs(np.cov(draws.T) - c) < 4 * se)


def test_predicted_tilt_accuracy_matches_the_scatter_of_real_calibrations():
    """300 multi-position calibrations (24 orientations, 100 samples, sigma = 2 mg), each
    applied to noise-free readings at nine attitudes: the std of the pitch and roll error
    over the calibrations equals propagate(linear) of residual_error_model of one of them
    within 15 % (relative standard error of a std from 300 draws: 4 %)."""
    k, n, sigma, seeds = 24, 100, 2e-3, 300
    pitch, roll = random_orientations(k, rng=2)
    raw_true = reference_accel(pitch, roll, 1.0) @ np.linalg.inv(U_TRUE).T + B_TRUE
    pp, rr = np.meshgrid(np.radians([0.0, 30.0, 60.0]), np.radians([0.0, 45.0, 120.0]))
    pp, rr = pp.ravel(), rr.ravel()
    a_eval = reference_accel(pp, rr, 1.0)
    raw_eval = a_eval @ np.linalg.inv(U_TRUE).T + B_TRUE
    err_p, err_r = [], []
    last = None
    for s in range(seeds):
        rng = np.random.default_rng(700 + s)
        means = raw_true + rng.normal(size=(k, 3)) * sigma / np.sqrt(n)
        iv = StaticIntervals(
            np.arange(k) * n, np.arange(k) * n + n, means, np.full((k, 3), sigma**2), 0.0, 0.0
        )
        cal = calibrate_multi_position(iv, unit="g", loss="linear", noise_std=sigma)
        res = tilt(cal.apply(raw_eval, unit="g"))
        err_p.append(res.pitch - pp)
        err_r.append(wrap_angle(res.roll - rr))
        last = cal
    assert last is not None
    pred = propagate(pp, rr, residual_error_model(last), method="linear")
    ratio_p = np.std(err_p, axis=0, ddof=1) / pred.pitch_std
    ratio_r = np.std(err_r, axis=0, ddof=1) / pred.roll_std
    assert np.all(np.abs(ratio_p - 1) < 0.15), ratio_p
    assert np.all(np.abs(ratio_r - 1) < 0.15), ratio_r
    # And the calibrations are unbiased in tilt: mean error within 4 standard errors.
    assert np.all(np.abs(np.mean(err_p, axis=0)) < 4 * pred.pitch_std / np.sqrt(seeds))
