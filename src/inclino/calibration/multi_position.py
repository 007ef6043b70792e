"""Multi-position calibration without reference orientations (Tedaldi, Pretto, Menegatti,
ICRA 2014; Frosio, Pedersini, Borghese, IEEE TIM 2009).

At rest the calibrated reading has the magnitude of gravity whatever the orientation:
|M (a_k - b)| = g for the mean a_k of every static interval k. Since |Q M v| = |M v| for
any rotation Q, only the upper-triangular factor of M is observable (M = Q U, QR); Tedaldi's
model T K (upper-triangular misalignment times diagonal scale) is exactly that U. The
9 parameters theta = [b (3), U_xx, U_xy, U_xz, U_yy, U_yz, U_zz] minimise

    sum_k rho( r_k^2 ),   r_k = sqrt(n_k) (|U (a_k - b)| - g) / sigma,

with n_k the interval's sample count, sigma the pooled within-interval noise and rho a robust
loss (``soft_l1`` by default: intervals that were not really static weigh less). Analytic
Jacobian, with w = U v, v = a_k - b:

    d|w| / db = -(U^T w)^T / |w|,     d|w| / dU_ij = w_i v_j / |w|   (i <= j).

The covariance is (J^T J)^-1 (the Cramer-Rao bound for Gaussian interval noise), scaled by
chi^2 / dof when chi^2 exceeds its 99th percentile (the residual is above the noise). With
reference orientations for the intervals, the full
12-parameter M is fitted instead by linear least squares on the interval means
(:mod:`inclino.calibration._linear`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ._estimator import EstimatorUnits, estimator_units
from ._linear import UNEXCITED_VARIANCE_RATIO, fit_linear
from .result import CalibrationResult
from .static import StaticIntervals, detect_static

__all__ = [
    "UPPER_INDEX",
    "calibrate_multi_position",
    "calibrate_multi_position_search",
    "magnitude_jacobian",
    "magnitude_residual",
    "multi_position_covariance",
    "MIN_INTERVALS",
]

Array = NDArray[np.float64]

#: (row, column) of the six free entries of U, in parameter order.
UPPER_INDEX: tuple[tuple[int, int], ...] = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
_NAMES = ("b_x", "b_y", "b_z", "M_xx", "M_xy", "M_xz", "M_yy", "M_yz", "M_zz")
#: Fewest static intervals accepted, per number of parameters (3 spare for the residual).
MIN_INTERVALS: dict[int, int] = {9: 12, 12: 15}
#: Threshold factors tried by :func:`calibrate_multi_position_search` (Tedaldi: 1 to 10).
TEDALDI_FACTORS: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0)


def _unpack(theta: Array) -> tuple[Array, Array]:
    u = np.zeros((3, 3))
    for k, (i, j) in enumerate(UPPER_INDEX):
        u[i, j] = theta[3 + k]
    return theta[:3], u


def magnitude_residual(theta: ArrayLike, means: ArrayLike, gravity_out: float) -> Array:
    """|U (a_k - b)| - g for every interval, shape (K,), unit_out."""
    b, u = _unpack(np.asarray(theta, dtype=np.float64))
    w = (np.asarray(means, dtype=np.float64) - b) @ u.T
    out: Array = np.linalg.norm(w, axis=1) - gravity_out
    return out


def magnitude_jacobian(theta: ArrayLike, means: ArrayLike) -> Array:
    """d(|U (a_k - b)|) / d theta, shape (K, 9) (module docstring)."""
    b, u = _unpack(np.asarray(theta, dtype=np.float64))
    v = np.asarray(means, dtype=np.float64) - b
    w = v @ u.T
    nw = np.linalg.norm(w, axis=1)[:, None]
    jac = np.empty((v.shape[0], 9))
    jac[:, :3] = -(w @ u) / nw
    for k, (i, j) in enumerate(UPPER_INDEX):  # six columns, not a loop over samples
        jac[:, 3 + k] = w[:, i] * v[:, j] / nw[:, 0]
    return jac


def _embed_covariance(cov9: Array) -> Array:
    """9 x 9 over [b, U upper] -> 12 x 12 over [b, M row-major] (zeros for the fixed 0s)."""
    idx = [0, 1, 2] + [3 + 3 * i + j for i, j in UPPER_INDEX]
    cov = np.zeros((12, 12))
    cov[np.ix_(idx, idx)] = cov9
    return cov


def multi_position_covariance(means: ArrayLike, variance: ArrayLike) -> Array:
    """Covariance of [b, M row by row] (12, 12) the 9-parameter fit reports for a sensor
    at its nominal calibration (b = 0, U = I), static interval means ``means`` (K, 3)
    and per-axis variance of each mean ``variance`` (3,), both in unit_in (squared).

    (J^T W J)^-1, J = :func:`magnitude_jacobian` at the nominal theta, W = 1 / var(|a_k|)
    with var(|a_k|) = u_k^T diag(variance) u_k (first order, u_k = a_k); the Cramer-Rao
    bound of the fit (module docstring), embedded in 12 x 12 with zeros for the fixed
    lower triangle of M.
    """
    accel = np.asarray(means, dtype=np.float64)
    var = np.asarray(variance, dtype=np.float64)
    theta0 = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0])
    jac = magnitude_jacobian(theta0, accel)  # (K, 9)
    var_r = np.maximum((accel**2) @ var, 1e-30)  # |a| noise: u^T diag(var) u
    cov9 = np.asarray(np.linalg.inv(jac.T @ (jac / var_r[:, None])), dtype=np.float64)
    return _embed_covariance(cov9)


def calibrate_multi_position(
    intervals: StaticIntervals,
    *,
    unit: str,
    unit_out: str | None = None,
    gravity_out: float | None = None,
    parameters: int = 9,
    reference: Array | None = None,
    loss: str = "soft_l1",
    noise_std: float | None = None,
) -> CalibrationResult:
    """Calibrate from static intervals in unknown orientations.

    Parameters
    ----------
    intervals : StaticIntervals
        From :func:`~inclino.calibration.static.detect_static` (or built by hand: means,
        variances and sample ranges).
    unit, unit_out, gravity_out
        As in :func:`~inclino.calibration.turntable.calibrate_turntable`.
    parameters : {9, 12}
        9: bias, scale and upper-triangular misalignment (the frame is the sensor's own,
        x_b fixed and y_b in the sensor's xy plane). 12: the full M; needs ``reference``.
    reference : ndarray, shape (K, 3), unit_out, optional
        True specific force of each interval (12 parameters only).
    loss : str
        A :func:`scipy.optimize.least_squares` loss: ``"linear"`` (plain least squares),
        ``"soft_l1"``, ``"huber"``, ``"cauchy"``.
    noise_std : float, unit_in, optional
        Noise of one reading; default the pooled within-interval std.

    Returns
    -------
    CalibrationResult
        ``residual_rms``: RMS of |a_cal| - g over the intervals (unit_out);
        ``n_intervals``: K.
    """
    units = estimator_units(unit, unit_out, gravity_out)
    if parameters not in MIN_INTERVALS:
        raise InputError(f"parameters must be 9 or 12, got {parameters}")
    g = units.gravity_out
    k = len(intervals)
    need = MIN_INTERVALS[parameters]
    if k < need:
        raise InputError(
            f"found {k} static intervals, the {parameters}-parameter fit needs at least {need} "
            "(Tedaldi et al. recommend 36 to 50): hold the sensor still in more orientations "
            "(each longer than --min-static), or raise the threshold / lengthen --init-static "
            "if the still periods were missed"
        )
    means = np.asarray(intervals.means, dtype=np.float64)
    counts = np.asarray(intervals.counts, dtype=np.float64)
    n_samples = int(counts.sum())
    if parameters == 12:
        if reference is None:
            raise InputError(
                "12 parameters need the true orientation of each interval (ref_pitch_deg, "
                "ref_roll_deg): |M (a - b)| = g alone cannot see a rotation of M; use 9"
            )
        return _full_matrix(intervals, np.asarray(reference, dtype=np.float64), units)
    if noise_std is None:
        pooled = np.sum(intervals.variances * (counts[:, None] - 1)) / max(
            3 * np.sum(counts - 1), 1
        )
        sigma = float(np.sqrt(pooled))
    else:
        sigma = float(noise_std)
    theta, cov9, resid, wt, prior_std = _fit_upper(means, counts, sigma, g, loss)
    b, u = _unpack(theta)
    return units.result(
        "multi-position",
        bias=b,
        matrix=u,
        residual_rms=float(np.sqrt(np.mean(resid**2))),
        parameter_covariance=_embed_covariance(cov9),
        n_samples=n_samples,
        n_intervals=k,
        warnings=_fit_warnings(cov9, prior_std, resid * wt),
    )


def _full_matrix(
    intervals: StaticIntervals, reference: Array, units: EstimatorUnits
) -> CalibrationResult:
    """12 parameters: the linear least squares of the interval means on their reference
    specific force (:mod:`inclino.calibration._linear`); residual RMS of |a_cal| - g."""
    g = units.gravity_out
    means = np.asarray(intervals.means, dtype=np.float64)
    counts = np.asarray(intervals.counts, dtype=np.float64)
    floor = np.mean(intervals.variances / counts[:, None], axis=0)
    fit = fit_linear(means, reference, gravity_out=g, noise_var_floor=floor)
    cal = (means - fit.bias) @ fit.matrix.T
    return units.result(
        "multi-position",
        bias=fit.bias,
        matrix=fit.matrix,
        residual_rms=float(np.sqrt(np.mean((np.linalg.norm(cal, axis=1) - g) ** 2))),
        parameter_covariance=fit.covariance,
        n_samples=int(counts.sum()),
        n_intervals=len(intervals),
        warnings=fit.warnings,
    )


def _fit_upper(
    means: Array, counts: Array, sigma: float, gravity_out: float, loss: str
) -> tuple[Array, Array, Array, Array, Array]:
    """9 parameters: the robust nonlinear least squares of the module docstring, with a
    weak prior. Returns theta, its covariance (9, 9), the residuals |U (a_k - b)| - g (K,),
    the weights sqrt(n_k) / sigma (K,) and the prior's std (9,)."""
    k = means.shape[0]
    g = gravity_out
    # Initial guess: centre of the readings, isotropic scale.
    b0 = 0.5 * (means.max(axis=0) + means.min(axis=0))
    s0 = float(np.median(np.linalg.norm(means - b0, axis=1))) / g
    if not s0 > 0:
        raise InputError("the static intervals all read the same: rotate the sensor")
    sigma_out = max(sigma / s0, 1e-12 * g)  # noise in unit_out
    theta0 = np.concatenate([b0, [1 / s0, 0, 0, 1 / s0, 0, 1 / s0]])
    # Weak prior (std 0.1 g for b, 10 % for U: far wider than any data-driven std) keeps
    # parameters that the orientations do not excite near the start instead of wandering.
    prior_std = np.array([0.1 * s0 * g] * 3 + [0.1 / s0] * 6)
    wt = np.sqrt(counts) / sigma_out

    def fun(theta: Array) -> Array:
        r = magnitude_residual(theta, means, g) * wt
        return np.concatenate([r, (theta - theta0) / prior_std])

    def jac(theta: Array) -> Array:
        return np.vstack([magnitude_jacobian(theta, means) * wt[:, None], np.diag(1 / prior_std)])

    from scipy.optimize import least_squares  # here: scipy is slow to import
    from scipy.stats import chi2 as chi2_dist

    x_scale = np.concatenate([[s0 * g * 1e-3] * 3, [1e-3 / s0] * 6])
    sol = least_squares(
        fun,
        theta0,
        jac=jac,
        loss=loss,
        f_scale=3.0,
        x_scale=x_scale,
        method="trf",
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=2000,
    )
    if not sol.success:  # pragma: no cover - scipy reports non-convergence rarely here
        raise InputError(f"multi-position fit did not converge: {sol.message}")
    theta = sol.x
    j_rob = sol.jac  # robust-weighted Jacobian (prior rows included)
    info = j_rob.T @ j_rob
    cov9 = np.linalg.inv(info)
    resid = magnitude_residual(theta, means, g)
    chi2 = float(np.sum((resid * wt) ** 2))
    dof = k - 9
    if chi2 > chi2_dist.ppf(0.99, dof):  # the model does not fit to the noise: say how much
        cov9 *= chi2 / dof
    return theta, cov9, resid, wt, prior_std


def _fit_warnings(cov9: Array, prior_std: Array, z: Array) -> tuple[str, ...]:
    """The parameters the orientations do not excite (posterior variance near the prior's)
    and the intervals beyond 5 sigma of |a| = g (``z``: weighted residuals, (K,))."""
    k = z.shape[0]
    warnings: list[str] = []
    ratio = np.diag(cov9) / prior_std**2
    weak = [_NAMES[i] for i in np.flatnonzero(ratio > UNEXCITED_VARIANCE_RATIO)]
    if weak:
        warnings.append(
            f"the {k} orientations do not excite {', '.join(weak)}: they stay near their "
            "starting value and their std is the prior's; add orientations that point each "
            "axis up and down and in between"
        )
    outliers = int(np.sum(np.abs(z) > 5.0))
    if outliers:
        warnings.append(
            f"{outliers} of {k} intervals deviate from |a| = g by more than 5 sigma (not static, "
            "or a nonlinearity): the robust loss gave them less weight"
        )
    return tuple(warnings)


def _unbiased_residual(res: CalibrationResult) -> float:
    k = int(res.n_intervals or 0)
    return float(res.residual_rms * np.sqrt(k / max(k - 9, 1)))


def calibrate_multi_position_search(
    accel: ArrayLike,
    *,
    rate_hz: float,
    init_static_s: float,
    unit: str,
    factors: tuple[float, ...] = TEDALDI_FACTORS,
    window_s: float = 1.0,
    min_duration_s: float = 0.5,
    **fit_options: Any,
) -> tuple[CalibrationResult, StaticIntervals, float]:
    """Tedaldi et al. (2014), Algorithm 1: try each threshold factor k, keep the calibration
    with the smallest residual.

    The residual compared is corrected for the degrees of freedom,
    rms * sqrt(K / (K - 9)): the plain RMS falls with the number of intervals K (an
    estimate of the noise, it is biased by (K - 9) / K) and would favour the thresholds
    that find the fewest intervals.

    Parameters
    ----------
    accel : array_like, shape (N, 3), ``unit``
    rate_hz, init_static_s, window_s, min_duration_s
        As in :func:`~inclino.calibration.static.detect_static`.
    unit : str
    factors : tuple of float
        Threshold factors tried (Tedaldi: 1 to 10).
    **fit_options
        Passed to :func:`calibrate_multi_position`.

    Returns
    -------
    (CalibrationResult, StaticIntervals, float)
        The best calibration, its intervals and its factor. Raises the error of the last
        factor tried when none gives enough intervals.
    """
    best: tuple[CalibrationResult, StaticIntervals, float] | None = None
    last_error: InputError | None = None
    for k in factors:  # ten detections and fits, not a loop over samples
        st = detect_static(
            accel,
            rate_hz=rate_hz,
            init_static_s=init_static_s,
            window_s=window_s,
            threshold_factor=k,
            min_duration_s=min_duration_s,
        )
        try:
            res = calibrate_multi_position(st, unit=unit, **fit_options)
        except InputError as exc:
            last_error = exc
            continue
        score = _unbiased_residual(res)
        if best is None or score < _unbiased_residual(best[0]):
            best = (res, st, k)
    if best is None:
        assert last_error is not None
        raise last_error
    return best
