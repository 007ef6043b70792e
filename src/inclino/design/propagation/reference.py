"""The per-attitude formulas of the three deterministic methods, in plain numpy: the paper's
Eqs (7)-(10), first order (linear) and second order (exact). They are the reference the
blocked and compiled paths are tested against."""

from __future__ import annotations

import numpy as np

from ...sensor.error_source import AccelErrorSource
from ...tilt import (
    PitchFormula,
    RollFormula,
    gravity_body,
    pitch_derivatives,
    roll_derivatives,
    wrap_angle,
)
from .stats import Array, TiltErrorStats, _covariance, _first_order_singularity, _quad

__all__ = ["paper_method", "linear_reference", "exact_reference"]


def paper_method(th: Array, ga: Array, error: AccelErrorSource, gravity_g: float) -> TiltErrorStats:
    """The paper's Eqs (7)-(10), in its sign (true - measured): E(d theta) = mu_x / (g cos
    theta), sigma(d theta) = sigma_x / (g cos theta), and the roll's, without covariance."""
    a = gravity_body(th, ga, gravity_g=gravity_g)
    mu = error.mean_reading(a) - a
    sigma = np.sqrt(np.diagonal(_covariance(error, a), axis1=-2, axis2=-1))
    gc = gravity_g * np.cos(th)
    with np.errstate(divide="ignore", invalid="ignore"):
        pitch_mean = mu[..., 0] / gc  # Eq. (7)
        roll_mean = (-np.cos(ga) * mu[..., 1] + np.sin(ga) * mu[..., 2]) / gc  # Eq. (8)
        pitch_std = sigma[..., 0] / gc  # Eq. (9)
        roll_std = sigma[..., 1] / gc  # Eq. (10)
    return _first_order_singularity(
        TiltErrorStats(
            pitch_mean_rad=pitch_mean,
            pitch_std_rad=pitch_std,
            roll_mean_rad=roll_mean,
            roll_std_rad=roll_std,
            pitch_roll_cov_rad2=np.full(th.shape, np.nan),
            method="paper",
            paper_sign=True,
        ),
        th,
        paper=True,
    )


def linear_reference(
    th: Array,
    ga: Array,
    error: AccelErrorSource,
    gravity_g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
) -> TiltErrorStats:
    """First order at the true attitude a: mean J mu, covariance J Sigma J^T, with
    mu = mean_reading(a) - a and J the gradients of the formulas (measured - true)."""
    a = gravity_body(th, ga, gravity_g=gravity_g)
    mu = error.mean_reading(a) - a
    cov = _covariance(error, a)
    _, jp, _ = pitch_derivatives(a, formula=pitch_formula, gravity_g=gravity_g)
    _, jr, _ = roll_derivatives(a, formula=roll_formula)
    return _first_order_singularity(
        TiltErrorStats(
            pitch_mean_rad=np.sum(jp * mu, axis=-1),
            pitch_std_rad=np.sqrt(_quad(jp, cov, jp)),
            roll_mean_rad=np.sum(jr * mu, axis=-1),
            roll_std_rad=np.sqrt(_quad(jr, cov, jr)),
            pitch_roll_cov_rad2=_quad(jp, cov, jr),
            method="linear",
        ),
        th,
    )


def exact_reference(
    th: Array,
    ga: Array,
    error: AccelErrorSource,
    gravity_g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
) -> TiltErrorStats:
    """The mean reading m through the formulas exactly, the noise to second order about m:
    mean f(m) - f(a) + 1/2 tr(H Sigma), covariance J Sigma J^T + 1/2 tr(H_i Sigma H_j Sigma)."""
    a = gravity_body(th, ga, gravity_g=gravity_g)
    m = np.asarray(error.mean_reading(a), dtype=np.float64)
    cov = _covariance(error, a)
    p_m, jp, hp = pitch_derivatives(m, formula=pitch_formula, gravity_g=gravity_g)
    r_m, jr, hr = roll_derivatives(m, formula=roll_formula)
    hps = hp @ cov
    hrs = hr @ cov

    def half_trace(x: Array) -> Array:
        out: Array = 0.5 * np.trace(x, axis1=-2, axis2=-1)
        return out

    var_p = _quad(jp, cov, jp) + half_trace(hps @ hps)
    var_r = _quad(jr, cov, jr) + half_trace(hrs @ hrs)
    cov_pr = _quad(jp, cov, jr) + half_trace(hps @ hrs)
    return TiltErrorStats(
        pitch_mean_rad=p_m - th + half_trace(hps),
        pitch_std_rad=np.sqrt(var_p),
        roll_mean_rad=wrap_angle(r_m - ga) + half_trace(hrs),
        roll_std_rad=np.sqrt(var_r),
        pitch_roll_cov_rad2=cov_pr,
        method="exact",
    )
