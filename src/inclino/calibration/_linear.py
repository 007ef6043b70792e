"""Linear least squares of a_raw = T a_true + b (12 parameters), shared by the turntable and
six-position estimators, with a weak prior that keeps unexcited parameters at their nominal
value and reports them.

Per axis i the model is linear: a_raw_i = T_i . a_true + b_i, design X = [a_true, 1] (N x 4).
The normal equations with a Gaussian prior N(beta_0, P) are

    (X^T X / s_i^2 + P^-1) beta_i = X^T y_i / s_i^2 + P^-1 beta_0,

with s_i^2 the residual variance of axis i (from the unregularised minimum-norm fit). The
posterior covariance (X^T X / s_i^2 + P^-1)^-1 is the classical s_i^2 (X^T X)^-1 wherever the
data excite the parameters (and then the plain least-squares solution and covariance are
returned, exactly); where they do not, it falls back to the prior (its std is the prior's),
and a warning names the parameter. Then M = T^-1 and, by the delta method,
d vec(M) = -kron(M, M^T) d vec(T) (row-major vec).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

Array = NDArray[np.float64]

AXES = ("x", "y", "z")
PARAM_NAMES: tuple[str, ...] = tuple(f"b_{a}" for a in AXES) + tuple(
    f"M_{r}{c}" for r in AXES for c in AXES
)
#: A parameter is "unexcited" when the data shrink its prior variance by less than this.
UNEXCITED_VARIANCE_RATIO: float = 0.25


@dataclass(frozen=True)
class LinearFit:
    """Result of :func:`fit_linear` (internal)."""

    bias: Array  # (3,) unit_in
    matrix: Array  # (3, 3) M = T^-1
    raw_matrix: Array  # (3, 3) T
    covariance: Array  # (12, 12) over [b, M row-major]
    residual_rms: float  # unit_out, per component, after calibration
    warnings: tuple[str, ...]


def fit_linear(
    accel_raw: Array,
    accel_true: Array,
    *,
    gravity_out: float,
    noise_var_floor: Array | None = None,
) -> LinearFit:
    """Fit a_raw = T a_true + b by least squares, axis by axis.

    Parameters
    ----------
    accel_raw : ndarray, shape (N, 3), unit_in
    accel_true : ndarray, shape (N, 3), unit_out
        The specific force each reading should have seen.
    gravity_out : float, unit_out
        Scale of the prior (|a_true| at rest).
    noise_var_floor : ndarray, shape (3,), unit_in^2, optional
        Lower bound of the per-axis residual variance s_i^2 (few readings, small dof).
    """
    raw = np.asarray(accel_raw, dtype=np.float64)
    true = np.asarray(accel_true, dtype=np.float64)
    n = raw.shape[0]
    if n < 5:
        raise InputError(f"calibration needs at least 5 readings with known orientation, got {n}")
    x = np.column_stack([true, np.ones(n)])  # (N, 4)
    coef, *_ = np.linalg.lstsq(x, raw, rcond=None)  # (4, 3): rows T^T (3) then b
    resid = raw - x @ coef
    dof = max(n - 4, 1)
    s2 = np.sum(resid**2, axis=0) / dof  # (3,) per raw axis, unit_in^2
    if noise_var_floor is not None:
        s2 = np.maximum(s2, np.asarray(noise_var_floor, dtype=np.float64))
    # Weak prior: T ~ s_nom I with std s_nom, b ~ 0 with std s_nom * gravity (both loose).
    s_nom = float(np.median(np.linalg.norm(raw - coef[3], axis=1))) / gravity_out
    beta0: Array = np.asarray(coef, dtype=np.float64)
    t_mat, bias, m, cov, warnings = _solve(x.T @ x, x.T @ raw, beta0, s2, s_nom, gravity_out)
    cal = (raw - bias) @ m.T
    residual_rms = float(np.sqrt(np.mean((cal - true) ** 2)))
    return LinearFit(bias, m, t_mat, cov, residual_rms, warnings)


def fit_linear_moments(moments: Array, n: int, *, gravity_out: float) -> LinearFit:
    """:func:`fit_linear` from the sums of a stream: ``moments`` = sum of z z^T over the
    readings, z = [a_raw (3), a_true (3), 1] (7 x 7), ``n`` readings. Memory does not grow
    with n.

    The least-squares solution is the minimum-norm solution of the normal equations
    X^T X beta = X^T y (X = [a_true, 1]), the residual sums of squares
    y^T y - 2 beta^T X^T y + beta^T X^T X beta; the prior's scale s_nom is the RMS of
    |a_raw - b| / g (the median needs every reading). residual_rms is
    sqrt(trace(A S A^T) / 3n), A = [M, -I, -M b], the RMS of M (a_raw - b) - a_true.
    """
    if n < 5:
        raise InputError(f"calibration needs at least 5 readings with known orientation, got {n}")
    zz = np.asarray(moments, dtype=np.float64)
    ix = [3, 4, 5, 6]  # a_true, 1
    xtx = zz[np.ix_(ix, ix)]
    xty = zz[np.ix_(ix, [0, 1, 2])]
    yty = np.diag(zz)[:3]
    coef = np.linalg.pinv(xtx) @ xty  # (4, 3), the minimum-norm least-squares solution
    rss = yty - 2 * np.einsum("ki,ki->i", coef, xty) + np.einsum("ki,kl,li->i", coef, xtx, coef)
    s2 = np.maximum(rss, 0.0) / max(n - 4, 1)
    b0 = coef[3]
    # mean |a_raw - b0|^2 = (sum |a|^2 - 2 b0 . sum a + n |b0|^2) / n
    ms = (np.sum(yty) - 2 * b0 @ zz[:3, 6] + n * b0 @ b0) / n
    s_nom = float(np.sqrt(max(ms, 0.0))) / gravity_out
    t_mat, bias, m, cov, warnings = _solve(xtx, xty, coef, s2, s_nom, gravity_out)
    a = np.hstack([m, -np.eye(3), -(m @ bias)[:, None]])  # (3, 7): z -> M (a - b) - a_true
    sq = float(np.trace(a @ zz @ a.T))
    residual_rms = float(np.sqrt(max(sq, 0.0) / (3 * n)))
    return LinearFit(bias, m, t_mat, cov, residual_rms, warnings)


def _solve(
    xtx: Array, xty: Array, coef: Array, s2: Array, s_nom: float, gravity_out: float
) -> tuple[Array, Array, Array, Array, tuple[str, ...]]:
    """The prior-regularised solution of the normal equations (module docstring): T, b,
    M = T^-1, the covariance over [b, M] and the warnings naming unexcited parameters."""
    s_nom = s_nom if np.isfinite(s_nom) and s_nom > 0 else 1.0
    prior_var = np.array([s_nom**2] * 3 + [(s_nom * gravity_out) ** 2])
    t_mat = np.empty((3, 3))
    bias = np.empty(3)
    cov_tb = np.zeros((12, 12))  # over [b (3), T row-major (9)]
    unexcited: set[str] = set()
    for i in range(3):  # three small 4x4 systems, one per axis
        s2_i = max(s2[i], 1e-30 * s_nom**2)
        prior0 = np.zeros(4)
        prior0[i] = s_nom
        info = xtx / s2_i + np.diag(1.0 / prior_var)
        cov_i = np.linalg.inv(info)
        beta = cov_i @ (xty[:, i] / s2_i + prior0 / prior_var)
        ratio = np.diag(cov_i) / prior_var
        if np.all(ratio <= UNEXCITED_VARIANCE_RATIO):
            # Every parameter excited: the plain least-squares solution and covariance.
            beta = coef[:, i]
            cov_i = s2_i * np.linalg.inv(xtx)
        t_mat[i] = beta[:3]
        bias[i] = beta[3]
        idx = [3 + 3 * i, 4 + 3 * i, 5 + 3 * i, i]  # T_i0, T_i1, T_i2, b_i
        cov_tb[np.ix_(idx, idx)] = cov_i
        for k in np.flatnonzero(ratio > UNEXCITED_VARIANCE_RATIO):
            unexcited.add(f"b_{AXES[i]}" if k == 3 else f"T_{AXES[i]}{AXES[k]}")
    m: Array = np.asarray(np.linalg.inv(t_mat), dtype=np.float64)
    jac = np.zeros((12, 12))
    jac[:3, :3] = np.eye(3)
    jac[3:, 3:] = -np.kron(m, m.T)
    cov = jac @ cov_tb @ jac.T
    warnings: tuple[str, ...] = ()
    if unexcited:
        names = ", ".join(sorted(unexcited))
        warnings = (
            f"the orientations do not excite {names} (a_raw = T a_true + b): they stay at "
            "their nominal value and their std is the prior's; add orientations that move "
            "every axis through +g and -g",
        )
    return t_mat, bias, m, cov, warnings
