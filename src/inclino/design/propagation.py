"""Propagation of accelerometer error into pitch and roll error (paper Section 2, and beyond).

One interface, four methods (:func:`propagate`):

``"paper"``
    Eqs (7)-(10) as printed, in the paper's sign (the negative of measured - true):
    E(d theta) = mu_x / (g cos theta), E(d gamma) = (-cos gamma mu_y + sin gamma mu_z) /
    (g cos theta), sigma(d theta) = sigma_x / (g cos theta), sigma(d gamma) = sigma_y /
    (g cos theta). No covariance. For reproducing the paper's figures only.
``"linear"``
    First order at the true attitude: mean J mu, covariance J Sigma J^T, with
    mu = mean_reading(a) - a and J the gradient of the chosen formulas (pitch-roll
    correlation included).
``"exact"``
    The deterministic error propagated through the nonlinear formulas exactly, the noise
    to second order about the biased point m = mean_reading(a): mean f(m) - f(a)
    + 1/2 tr(H Sigma), covariance J Sigma J^T + 1/2 tr(H_i Sigma H_j Sigma) (exact for a
    quadratic f of Gaussian noise).
``"monte-carlo"``
    Seeded sampling through ``error.sample``, in bounded-memory chunks on all cores, with
    the standard error of every estimate.

Error sign: measured - true (roll wrapped into [-pi, pi)), except ``"paper"``. All angles rad.
"""

from __future__ import annotations

import dataclasses
import os
import threading
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _kernels
from .._parallel import for_each_span, ordered_map, resolve_workers
from ..random import RngLike, spawn
from ..sensor.error_source import AccelErrorSource, GaussianAccelError
from ..tilt import (
    DEFAULT_MU,
    Grad3,
    Hess6,
    PitchFormula,
    RollFormula,
    gravity_body,
    pitch_derivative_components,
    pitch_derivatives,
    roll_atan2_derivative_components,
    roll_derivatives,
    tilt,
    wrap_angle,
)

__all__ = ["Method", "METHODS", "TiltErrorStats", "propagate"]

Method = Literal["paper", "linear", "exact", "monte-carlo"]
METHODS: tuple[Method, ...] = ("paper", "linear", "exact", "monte-carlo")

Array = NDArray[np.float64]

#: Samples processed per Monte Carlo task: about 70 bytes of scratch per sample, per
#: thread, so that a task stays in cache and memory is bounded whatever the sample count.
MC_CHUNK_SAMPLES: int = 1 << 15


@dataclass(frozen=True)
class TiltErrorStats:
    """Mean and standard deviation of pitch and roll error over a grid of attitudes.

    All arrays have the grid's shape; angles in rad.

    Attributes
    ----------
    pitch_mean, pitch_std, roll_mean, roll_std : ndarray, rad
    pitch_roll_cov : ndarray, rad^2
        Covariance of pitch and roll error; NaN where the method does not define it.
    method : str
    paper_sign : bool
        True for ``"paper"``: values are true - measured as printed in the paper.
    n_samples : ndarray of int or None
        Monte Carlo: valid draws per point (draws with a NaN angle are excluded).
    pitch_mean_se, pitch_std_se, roll_mean_se, roll_std_se : ndarray or None, rad
        Monte Carlo: standard error of each estimate, sigma / sqrt(n) for a mean and
        sqrt((m4 - s^4) / (4 s^2 n)) for a standard deviation s (m4: the sample's fourth
        central moment; s / sqrt(2 n) for normal errors).
    """

    pitch_mean: Array
    pitch_std: Array
    roll_mean: Array
    roll_std: Array
    pitch_roll_cov: Array
    method: str
    paper_sign: bool = False
    n_samples: NDArray[np.int64] | None = None
    pitch_mean_se: Array | None = None
    pitch_std_se: Array | None = None
    roll_mean_se: Array | None = None
    roll_std_se: Array | None = None

    @property
    def shape(self) -> tuple[int, ...]:
        return self.pitch_mean.shape

    @property
    def pitch_roll_corr(self) -> Array:
        """Correlation coefficient of pitch and roll error."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.pitch_roll_cov / (self.pitch_std * self.roll_std)


def _grid(pitch: ArrayLike, roll: ArrayLike) -> tuple[Array, Array]:
    """Pitch and roll broadcast to the grid's shape (read-only views, no copy), checked."""
    th, ga = np.broadcast_arrays(
        np.asarray(pitch, dtype=np.float64), np.asarray(roll, dtype=np.float64)
    )
    if th.size:
        # min/max propagate NaN, and catch +/-inf: two reductions instead of masks
        lo_t, hi_t, lo_g, hi_g = th.min(), th.max(), ga.min(), ga.max()
        if not np.all(np.isfinite([lo_t, hi_t, lo_g, hi_g])):
            raise ValueError("pitch and roll must be finite")
        if max(-lo_t, hi_t) > np.pi / 2 + 1e-12:
            raise ValueError("pitch must lie within [-90, 90] deg")
    return th, ga


def _covariance(error: AccelErrorSource, accel: Array) -> Array:
    cov = np.asarray(error.noise_covariance(accel), dtype=np.float64)
    return np.broadcast_to(cov, accel.shape[:-1] + (3, 3))


def _quad(u: Array, s: Array, v: Array) -> Array:
    """u^T S v over the leading axes."""
    out: Array = np.einsum("...i,...ij,...j->...", u, s, v)
    return out


def _paper(th: Array, ga: Array, error: AccelErrorSource, g: float) -> TiltErrorStats:
    a = gravity_body(th, ga, g=g)
    mu = error.mean_reading(a) - a
    sigma = np.sqrt(np.diagonal(_covariance(error, a), axis1=-2, axis2=-1))
    gc = g * np.cos(th)
    with np.errstate(divide="ignore", invalid="ignore"):
        pitch_mean = mu[..., 0] / gc  # Eq. (7)
        roll_mean = (-np.cos(ga) * mu[..., 1] + np.sin(ga) * mu[..., 2]) / gc  # Eq. (8)
        pitch_std = sigma[..., 0] / gc  # Eq. (9)
        roll_std = sigma[..., 1] / gc  # Eq. (10)
    return _first_order_singularity(
        TiltErrorStats(
            pitch_mean=pitch_mean,
            pitch_std=pitch_std,
            roll_mean=roll_mean,
            roll_std=roll_std,
            pitch_roll_cov=np.full(th.shape, np.nan),
            method="paper",
            paper_sign=True,
        ),
        th,
        paper=True,
    )


def _linear_reference(
    th: Array,
    ga: Array,
    error: AccelErrorSource,
    g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
) -> TiltErrorStats:
    a = gravity_body(th, ga, g=g)
    mu = error.mean_reading(a) - a
    cov = _covariance(error, a)
    _, jp, _ = pitch_derivatives(a, formula=pitch_formula, g=g)
    _, jr, _ = roll_derivatives(a, formula=roll_formula)
    return _first_order_singularity(
        TiltErrorStats(
            pitch_mean=np.sum(jp * mu, axis=-1),
            pitch_std=np.sqrt(_quad(jp, cov, jp)),
            roll_mean=np.sum(jr * mu, axis=-1),
            roll_std=np.sqrt(_quad(jr, cov, jr)),
            pitch_roll_cov=_quad(jp, cov, jr),
            method="linear",
        ),
        th,
    )


def _exact_reference(
    th: Array,
    ga: Array,
    error: AccelErrorSource,
    g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
) -> TiltErrorStats:
    a = gravity_body(th, ga, g=g)
    m = np.asarray(error.mean_reading(a), dtype=np.float64)
    cov = _covariance(error, a)
    p_m, jp, hp = pitch_derivatives(m, formula=pitch_formula, g=g)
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
        pitch_mean=p_m - th + half_trace(hps),
        pitch_std=np.sqrt(var_p),
        roll_mean=wrap_angle(r_m - ga) + half_trace(hrs),
        roll_std=np.sqrt(var_r),
        pitch_roll_cov=cov_pr,
        method="exact",
    )


#: Grid points per block of the blocked analytic methods ("linear", "exact").
MAP_BLOCK_POINTS: int = 1 << 13


def _factor(cov: Array) -> Array:
    """L with L L^T = cov (3, 3): diagonal when cov is, Cholesky when it is definite,
    else from the eigendecomposition (semi-definite)."""
    factor: Array
    if np.count_nonzero(cov - np.diag(np.diagonal(cov))) == 0:
        factor = np.diag(np.sqrt(np.clip(np.diagonal(cov), 0.0, None)))
        return factor
    try:
        factor = np.asarray(np.linalg.cholesky(cov), dtype=np.float64)
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(cov)
        factor = v * np.sqrt(np.clip(w, 0.0, None))
    return factor


def _lincomb(terms: list[tuple[float, Array | None]]) -> Array | None:
    """sum of c * x over the terms, skipping zero coefficients and absent (zero) arrays."""
    out: Array | None = None
    for c, x in terms:
        if x is None or c == 0.0:
            continue
        out = c * x if out is None else out + c * x
    return out


def _whiten(
    grad: Grad3, hess: Hess6, chol: Array
) -> tuple[list[Array | None], dict[tuple[int, int], Array]]:
    """L^T J and L^T H L, so that J Sigma J^T = |L^T J|^2 and tr(H Sigma H' Sigma) =
    <L^T H L, L^T H' L> (Sigma = L L^T); entries that are identically zero stay absent."""

    def h(k: int, m: int) -> Array | None:
        return hess.get((min(k, m), max(k, m)))

    jw = [_lincomb([(float(chol[k, i]), grad[k]) for k in range(3)]) for i in range(3)]
    hw: dict[tuple[int, int], Array] = {}
    for i in range(3):
        for j in range(i, 3):
            v = _lincomb(
                [(float(chol[k, i] * chol[m, j]), h(k, m)) for k in range(3) for m in range(3)]
            )
            if v is not None:
                hw[(i, j)] = v
    return jw, hw


def _dot(u: list[Array | None], v: list[Array | None], like: Array) -> Array:
    """sum_i u_i v_i over the components present in both (zeros elsewhere)."""
    out = np.zeros_like(like)
    for a, b in zip(u, v):
        if a is not None and b is not None:
            out += a * b
    return out


def _frobenius(
    p: dict[tuple[int, int], Array], r: dict[tuple[int, int], Array], like: Array
) -> Array:
    """<P, R> = sum_ij P_ij R_ij of two symmetric matrices given by their upper halves."""
    out = np.zeros_like(like)
    for key, a in p.items():
        b = r.get(key)
        if b is not None:
            out += a * b if key[0] == key[1] else 2.0 * (a * b)
    return out


def _trace(hw: dict[tuple[int, int], Array], like: Array) -> Array:
    out = np.zeros_like(like)
    for i in range(3):
        if (i, i) in hw:
            out += hw[(i, i)]
    return out


def _derivatives(
    m: Array, g: float, pitch_formula: PitchFormula
) -> tuple[Array, Grad3, Hess6, Array, Grad3, Hess6]:
    x, y, z = (np.ascontiguousarray(m[:, i]) for i in range(3))
    p, jp, hp = pitch_derivative_components(x, y, z, formula=pitch_formula, g=g)
    r, jr, hr = roll_atan2_derivative_components(y, z)
    return p, jp, hp, r, jr, hr


def _analytic_block(
    th: Array,
    ga: Array,
    error: AccelErrorSource,
    g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
    exact: bool,
    out: Array,
) -> None:
    """ "linear" or "exact" on one block of points (k,), written into ``out`` (5, k):
    pitch mean, pitch std, roll mean, roll std, pitch-roll covariance.

    Closed-form derivatives per component and the constant covariance's factor L replace
    the generic (..., 3, 3) products of the reference; points where any output is not
    finite (singular attitudes, asin out of its domain) are recomputed by the reference so
    that NaN and inf stay where it puts them."""
    a = gravity_body(th, ga, g=g)
    cov = np.asarray(error.noise_covariance(a), dtype=np.float64)
    reference = _exact_reference if exact else _linear_reference
    if cov.shape != (3, 3) or roll_formula != "atan2":
        _store(reference(th, ga, error, g, pitch_formula, roll_formula), out, slice(None))
        return
    chol = _factor(cov)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        if exact:
            m = np.asarray(error.mean_reading(a), dtype=np.float64)
            p_m, jp, hp, r_m, jr, hr = _derivatives(m, g, pitch_formula)
            jpw, hpw = _whiten(jp, hp, chol)
            jrw, hrw = _whiten(jr, hr, chol)
            out[0] = p_m - th + 0.5 * _trace(hpw, th)
            out[1] = np.sqrt(_dot(jpw, jpw, th) + 0.5 * _frobenius(hpw, hpw, th))
            out[2] = wrap_angle(r_m - ga) + 0.5 * _trace(hrw, th)
            out[3] = np.sqrt(_dot(jrw, jrw, th) + 0.5 * _frobenius(hrw, hrw, th))
            out[4] = _dot(jpw, jrw, th) + 0.5 * _frobenius(hpw, hrw, th)
        else:
            mu = np.asarray(error.mean_reading(a), dtype=np.float64) - a
            _, jp, _, _, jr, _ = _derivatives(a, g, pitch_formula)
            jpw, _ = _whiten(jp, {}, chol)
            jrw, _ = _whiten(jr, {}, chol)
            mu3: list[Array | None] = [mu[:, i] for i in range(3)]
            out[0] = _dot(list(jp), mu3, th)
            out[1] = np.sqrt(_dot(jpw, jpw, th))
            out[2] = _dot(list(jr), mu3, th)
            out[3] = np.sqrt(_dot(jrw, jrw, th))
            out[4] = _dot(jpw, jrw, th)
    bad: NDArray[np.bool_] = np.asarray(~np.isfinite(out).all(axis=0))
    if np.any(bad):
        _store(reference(th[bad], ga[bad], error, g, pitch_formula, roll_formula), out, bad)


def _separable(th: Array, ga: Array) -> tuple[Array, Array, bool] | None:
    """A 2-D grid whose pitch varies along one axis and roll along the other (as from
    ``np.meshgrid`` or broadcasting a column against a row): (pitch per row, roll per
    column, transposed), else None. Trigonometry then runs on the axes, not the grid."""
    if th.ndim != 2 or th.size == 0:
        return None
    for t, gm, transposed in ((th, ga, False), (th.T, ga.T, True)):
        rows, cols = t[:, 0], gm[0, :]
        if np.array_equal(t, np.broadcast_to(rows[:, None], t.shape)) and np.array_equal(
            gm, np.broadcast_to(cols[None, :], gm.shape)
        ):
            return np.ascontiguousarray(rows), np.ascontiguousarray(cols), transposed
    return None


def _wrap(d: Array) -> Array:
    """:func:`~inclino.tilt.wrap_angle` (which keeps the remainder's bits without it)."""
    return wrap_angle(d)


def _gaussian_moments(
    x: Array,
    y: Array,
    z: Array,
    var: Array,
    bias: Array,
    *,
    exact: bool,
    g: float,
    pitch_formula: PitchFormula,
) -> tuple[Array, Array, Array, Array | None, Array, Array, Array | None]:
    """Closed forms for independent Gaussian noise, Sigma = diag(var) (g^2), at the point
    (x, y, z) (the biased mean reading for "exact", the true reading for "linear").

    Returns pitch and roll at the point ("exact" only: "linear" does not use them and
    gets its inputs back in their place), the pitch and roll mean corrections
    (1/2 tr(H Sigma) for "exact", J mu for "linear"), the pitch and roll variances and the
    pitch-roll covariance (J Sigma J'^T, plus 1/2 tr(H Sigma H' Sigma) for "exact");
    None for a roll correction or a covariance that is identically zero.

    With rho^2 = y^2 + z^2 and s = x^2 + rho^2, roll atan2 has J Sigma J^T =
    (vy z^2 + vz y^2) / rho^4, 1/2 tr(H Sigma) = y z (vz - vy) / rho^4 and
    1/2 tr((H Sigma)^2) = (2 (vy^2 + vz^2) y^2 z^2 + vy vz (y^2 - z^2)^2) / rho^8; pitch
    atan2 has J Sigma J^T = (vx rho^2 + x^2 (vy y^2 + vz z^2) / rho^2) / s^2 and the
    Hessian of :func:`~inclino.tilt.pitch_derivative_components`. Isotropic noise
    (vx = vy = vz = v) reduces them to the sphere's: pitch, a latitude, has
    J Sigma J^T = v / s, 1/2 tr(H Sigma) = v x / (2 rho s) (its Laplacian is -tan(theta) / s)
    and ||H||_F^2 = (2 + x^2 / rho^2) / s^2; roll, a longitude, has J Sigma J^T = v / rho^2,
    a zero Laplacian and ||H||_F^2 = 2 / rho^4; and their gradients and Hessians are
    orthogonal, so the covariance is zero.
    """
    vx, vy, vz = (float(v) for v in var)
    iso = vx == vy == vz
    y2, z2 = y * y, z * z
    rho2 = y2 + z2
    k = 1.0 / rho2  # roll's 1 / r^2
    # the angles at the point: only "exact" uses them ("linear" is J mu at the truth)
    roll = np.arctan2(y, z) if exact else y
    # roll: gradient (0, z k, -y k); Hessian yy = -2 yz k^2 = -zz, yz = (y^2 - z^2) k^2
    if exact:
        corr_r: Array | None
        if iso:
            vk = vy * k
            var_r = vk * (1.0 + vk)
            corr_r = None
        else:
            kk = k * k
            yz = y * z
            hr_yz = (y2 - z2) * kk
            var_r = (
                (vy * z2 + vz * y2) * kk
                + (2.0 * (vy * vy + vz * vz)) * ((yz * kk) * (yz * kk))
                + (vy * vz) * (hr_yz * hr_yz)
            )
            corr_r = ((vz - vy) * yz) * kk
    else:
        var_r = vy * k if iso else (vy * z2 + vz * y2) * (k * k)
        corr_r = (bias[1] * z - bias[2] * y) * k

    if pitch_formula == "asin":  # depends on x alone: on a grid, one value per row
        u = -x / g
        c = np.sqrt(1.0 - u * u)
        pitch = np.arcsin(u)
        jx = -1.0 / (g * c)
        var_p = vx * jx * jx
        cov: Array | None = None  # independent axes: pitch (x) and roll (y, z) share none
        if exact:
            hxx = u / (g * g * c**3)
            var_p = var_p + 0.5 * (vx * vx) * (hxx * hxx)
            corr_p = 0.5 * vx * hxx
        else:
            corr_p = bias[0] * jx
        return pitch, roll, corr_p, corr_r, var_p, var_r, cov

    rho = np.sqrt(rho2)
    pitch = np.arctan2(-x, rho) if exact else x
    x2 = x * x
    s = x2 + rho2
    k1 = 1.0 / s
    q = 1.0 / rho
    c = x * k1 * q  # pitch gradient: (-rho k1, c y, c z)
    if not exact:
        corr_p = bias[0] * (-rho * k1) + c * (bias[1] * y + bias[2] * z)
        if iso:
            return pitch, roll, corr_p, corr_r, vx * k1, var_r, None
        var_p = (vx * rho2 + x2 * (vy * y2 + vz * z2) * k) * (k1 * k1)
        cov = (vy - vz) * (c * (y * z) * k)
        return pitch, roll, corr_p, corr_r, var_p, var_r, cov
    if iso:
        v = vx
        corr_p = (0.5 * v) * c
        var_p = (v * k1) * (1.0 + (0.5 * v) * k1 * (2.0 + x2 * k))
        return pitch, roll, corr_p, corr_r, var_p, var_r, None
    k2 = k1 * k1
    yz = y * z
    kk = k * k
    d = (rho2 - x2) * q * k2
    e = x * (q * q * q) * k2
    hp_xx = 2.0 * x * rho * k2
    hp_yy = e * (z2 * s - 2.0 * y2 * rho2)
    hp_zz = e * (y2 * s - 2.0 * z2 * rho2)
    hp_yz = -e * yz * (s + 2.0 * rho2)
    hr_yy = -2.0 * yz * kk
    hr_yz = (y2 - z2) * kk
    corr_p = 0.5 * (vx * hp_xx + vy * hp_yy + vz * hp_zz)
    d2 = d * d
    var_p = (vx * rho2 + x2 * (vy * y2 + vz * z2) * k) * k2 + (
        0.5 * (vx * vx * hp_xx * hp_xx + vy * vy * hp_yy * hp_yy + vz * vz * hp_zz * hp_zz)
        + (vx * vy) * d2 * y2
        + (vx * vz) * d2 * z2
        + (vy * vz) * hp_yz * hp_yz
    )
    # J_p Sigma J_r^T = vy (c y)(z k) + vz (c z)(-y k); then 1/2 sum_ij v_i v_j Hp_ij Hr_ij
    cov = (
        (vy - vz) * (c * yz * k)
        + 0.5 * hr_yy * (vy * vy * hp_yy - vz * vz * hp_zz)
        + (vy * vz) * hp_yz * hr_yz
    )
    return pitch, roll, corr_p, corr_r, var_p, var_r, cov


def _gaussian_block(
    th: Array,
    ga: Array,
    ax: Array,
    ay: Array,
    az: Array,
    error: GaussianAccelError,
    g: float,
    pitch_formula: PitchFormula,
    exact: bool,
    out: Array,
) -> None:
    """ "linear" / "exact" for a Gaussian source with independent axes on one block, from
    the ideal reading (ax, ay, az) (broadcastable to the block); ``out`` (5, ...).

    Points of the block where an output is not finite (singular attitudes, asin out of
    its domain) are recomputed by the reference, so that NaN and inf are where it puts
    them."""
    bias = error.bias_g
    var = np.diagonal(error.covariance_g2)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        if exact:
            x, y, z = ax + bias[0], ay + bias[1], az + bias[2]  # mean_reading
        else:
            x, y, z = ax, ay, az
        p, r, corr_p, corr_r, var_p, var_r, cov = _gaussian_moments(
            x, y, z, var, bias, exact=exact, g=g, pitch_formula=pitch_formula
        )
        if exact:
            np.subtract(p, th, out=out[0])
            out[0] += corr_p
            out[2] = _wrap(r - ga)
            if corr_r is not None:
                out[2] += corr_r
        else:
            out[0] = corr_p
            if corr_r is None:
                out[2].fill(0.0)
            else:
                out[2] = corr_r
        np.sqrt(var_p, out=out[1])
        np.sqrt(var_r, out=out[3])
        if cov is None:
            out[4].fill(0.0)
        else:
            out[4] = cov
        finite = bool(np.isfinite(out.sum()))  # one pass; an overflow only costs a check
    if not finite:
        bad = np.asarray(~np.isfinite(out).all(axis=0))
        if bad.any():
            thb, gab = np.broadcast_arrays(th, ga)
            reference = _exact_reference if exact else _linear_reference
            res = reference(thb[bad], gab[bad], error, g, pitch_formula, "atan2")
            for i, name in enumerate(_STAT_NAMES):
                out[i][bad] = getattr(res, name)


_STAT_NAMES = ("pitch_mean", "pitch_std", "roll_mean", "roll_std", "pitch_roll_cov")


def _analytic_gaussian(
    th: Array,
    ga: Array,
    error: GaussianAccelError,
    g: float,
    pitch_formula: PitchFormula,
    exact: bool,
    workers: int,
    out: Array,
) -> None:
    """Fill ``out`` (5,) + th.shape for a Gaussian source with a diagonal covariance."""
    caller_err = np.geterr()
    sep = _separable(th, ga)
    if sep is not None:
        rows, cols, transposed = sep
        grid = out.transpose(0, 2, 1) if transposed else out
        sg, cg = np.sin(cols), np.cos(cols)
        st_all, ct_all = np.sin(rows), np.cos(rows)
        per = max(1, MAP_BLOCK_POINTS // cols.size)

        def rows_body(s: int, e: int) -> None:
            with np.errstate(**caller_err):
                ct = g * ct_all[s:e, None]  # gravity_body: g cos(theta) sin(gamma) ...
                _gaussian_block(
                    rows[s:e, None],
                    cols[None, :],
                    -g * st_all[s:e, None],
                    ct * sg,
                    ct * cg,
                    error,
                    g,
                    pitch_formula,
                    exact,
                    grid[:, s:e, :],
                )

        for_each_span(rows.size, per, workers, rows_body)
        return
    th1, ga1 = th.reshape(-1), ga.reshape(-1)
    flat = out.reshape(5, -1)

    def body(s: int, e: int) -> None:
        with np.errstate(**caller_err):
            a = gravity_body(th1[s:e], ga1[s:e], g=g)
            _gaussian_block(
                th1[s:e],
                ga1[s:e],
                a[:, 0],
                a[:, 1],
                a[:, 2],
                error,
                g,
                pitch_formula,
                exact,
                flat[:, s:e],
            )

    for_each_span(th1.size, MAP_BLOCK_POINTS, workers, body)


def _store(stats: TiltErrorStats, out: Array, where: slice | NDArray[np.bool_]) -> None:
    for i, name in enumerate(
        ("pitch_mean", "pitch_std", "roll_mean", "roll_std", "pitch_roll_cov")
    ):
        out[i, where] = getattr(stats, name)


def _analytic(
    th: Array,
    ga: Array,
    error: AccelErrorSource,
    g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
    exact: bool,
    workers: int | None,
) -> TiltErrorStats:
    """The blocked, multi-threaded "linear" / "exact" over the grid; agrees with the
    reference (:func:`_linear_reference`, :func:`_exact_reference`) to rounding (tested).

    A :class:`~inclino.sensor.error_source.GaussianAccelError` with independent axes takes the
    closed forms of :func:`_gaussian_moments` (on a separable grid, the trigonometry runs
    on the axes only); any other source the component-wise derivatives of
    :func:`_analytic_block`. Points where an output is not finite are recomputed by the
    reference, so NaN and inf are where it puts them.
    """
    shape = th.shape
    n_workers = resolve_workers(workers)
    out = np.empty((5,) + shape)
    # exactly the Gaussian source: a subclass may read differently (mean_reading, sample)
    gauss = (
        error
        if isinstance(error, GaussianAccelError) and (type(error) is GaussianAccelError)
        else None
    )
    cov = gauss.covariance_g2 if gauss is not None else None
    if (
        gauss is not None
        and cov is not None
        and roll_formula == "atan2"
        and np.count_nonzero(cov - np.diag(np.diagonal(cov))) == 0
    ):
        _analytic_gaussian(th, ga, gauss, g, pitch_formula, exact, n_workers, out)
    else:
        th1, ga1 = th.reshape(-1), ga.reshape(-1)
        flat = out.reshape(5, -1)
        caller_err = np.geterr()

        def body(s: int, e: int) -> None:
            with np.errstate(**caller_err):
                _analytic_block(
                    th1[s:e], ga1[s:e], error, g, pitch_formula, roll_formula, exact, flat[:, s:e]
                )

        for_each_span(th1.size, MAP_BLOCK_POINTS, n_workers, body)
    stats = TiltErrorStats(
        pitch_mean=out[0],
        pitch_std=out[1],
        roll_mean=out[2],
        roll_std=out[3],
        pitch_roll_cov=out[4],
        method="exact" if exact else "linear",
    )
    return stats if exact else _first_order_singularity(stats, th)


def _mc_task(
    a_true: Array,
    th: Array,
    ga: Array,
    shift_p: Array,
    shift_r: Array,
    error: AccelErrorSource,
    draws: int,
    rng: np.random.Generator,
    g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
) -> tuple[Array, ...]:
    """Shifted sums over ``draws`` samples at each of the points in ``a_true`` (k, 3).

    The plain numpy version (reference of :func:`_mc_sums`), with 64 k-sample tasks."""
    a = np.broadcast_to(a_true, (draws,) + a_true.shape)
    reading = error.sample(a, rng)
    res = tilt(reading, pitch_formula=pitch_formula, roll_formula=roll_formula, g=g)
    dp = res.pitch - th - shift_p
    dr = wrap_angle(res.roll - ga - shift_r)
    ok = np.isfinite(dp) & np.isfinite(dr)
    dp = np.where(ok, dp, 0.0)
    dr = np.where(ok, dr, 0.0)
    return (
        ok.sum(axis=0),
        dp.sum(axis=0),
        (dp * dp).sum(axis=0),
        dr.sum(axis=0),
        (dr * dr).sum(axis=0),
        (dp * dr).sum(axis=0),
        (dp**3).sum(axis=0),
        (dp**4).sum(axis=0),
        (dr**3).sum(axis=0),
        (dr**4).sum(axis=0),
    )


def _monte_carlo_reference(
    th: Array,
    ga: Array,
    error: AccelErrorSource,
    g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
    samples: int,
    rng: RngLike,
    workers: int | None,
) -> TiltErrorStats:
    if samples < 2:
        raise ValueError(f"Monte Carlo needs at least 2 samples per point, got {samples}")
    shape = th.shape
    th1, ga1 = th.reshape(-1), ga.reshape(-1)
    a = gravity_body(th1, ga1, g=g)
    # Shift the sums by the deterministic error so that they stay well conditioned.
    det = tilt(error.mean_reading(a), pitch_formula=pitch_formula, roll_formula=roll_formula, g=g)
    shift_p = np.nan_to_num(det.pitch - th1)
    shift_r = np.nan_to_num(wrap_angle(det.roll - ga1))

    n_points = th1.size
    draws_per_task = min(samples, 1 << 16)
    points_per_task = max(1, (1 << 16) // draws_per_task)
    tasks = [
        (p0, min(p0 + points_per_task, n_points), d0, min(d0 + draws_per_task, samples))
        for p0 in range(0, n_points, points_per_task)
        for d0 in range(0, samples, draws_per_task)
    ]
    gens = spawn(rng, len(tasks))
    acc = np.zeros((_N_SUMS, n_points))

    def run(i: int) -> tuple[int, tuple[Array, ...]]:
        p0, p1, d0, d1 = tasks[i]
        sl = slice(p0, p1)
        return p0, _mc_task(
            a[sl],
            th1[sl],
            ga1[sl],
            shift_p[sl],
            shift_r[sl],
            error,
            d1 - d0,
            gens[i],
            g,
            pitch_formula,
            roll_formula,
        )

    n_workers = workers or os.cpu_count() or 1
    if n_workers == 1 or len(tasks) == 1:
        results = map(run, range(len(tasks)))
        for p0, sums in results:
            acc[:, p0 : p0 + sums[0].size] += np.stack(sums)
    else:
        with ThreadPoolExecutor(max_workers=n_workers) as pool:
            for p0, sums in pool.map(run, range(len(tasks))):
                acc[:, p0 : p0 + sums[0].size] += np.stack(sums)

    return _mc_stats(acc, shift_p, shift_r, shape)


#: Shifted sums kept per point: n, dp, dp^2, dr, dr^2, dp dr, dp^3, dp^4, dr^3, dr^4.
_N_SUMS = 10


class _MCBuffers:
    """Per-thread scratch of one Monte Carlo task (k points x d draws <= MC_CHUNK_SAMPLES)."""

    def __init__(self) -> None:
        n = MC_CHUNK_SAMPLES
        self.z = np.empty(3 * n, np.float32)
        self.f = np.empty((7, n))
        self.mask = np.empty(n, np.bool_)


def _mc_sums(
    nx: Array,
    ay: Array,
    az: Array,
    c_p: Array,
    c_r: Array,
    g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
    mu: float,
    buf: Array,
    mask: NDArray[np.bool_],
) -> tuple[Array, ...]:
    """Shifted sums of the pitch and roll errors over the draws (axis 1) of readings
    (-a_x, a_y, a_z), each (k, d) float64, modified in place.

    d theta = theta(a) - c_p and d gamma = wrap(gamma(a) - c_r), gamma = atan2(a_y, q)
    (q = a_z, or the regularised denominator); the wrap (:func:`_wrap`, the bits of
    :func:`~inclino.tilt.wrap_angle`) runs only on a task whose differences leave
    [-pi, pi). A draw counts where both are finite and the reading has a direction (the
    NaN cases of :func:`~inclino.tilt.tilt`).

    Returns (n, sum dp, sum dp^2, sum dr, sum dr^2, sum dp dr, sum dp^3, sum dp^4,
    sum dr^3, sum dr^4), each (k,): the powers give the standard error of each standard
    deviation whatever the error's distribution (quantised readings are far from normal).
    """
    k, d = nx.shape
    r2, dp, dr, t = (b[: k * d].reshape(k, d) for b in buf[:4])
    np.multiply(ay, ay, out=r2)
    np.multiply(az, az, out=t)
    np.add(r2, t, out=r2)
    finite = bool(np.isfinite(nx.max()) and np.isfinite(nx.min()) and np.isfinite(r2.max()))
    if pitch_formula == "asin":
        np.divide(nx, g, out=t)
        np.arcsin(t, out=dp)
    else:
        np.sqrt(r2, out=t)
        np.arctan2(nx, t, out=dp)
    np.subtract(dp, c_p, out=dp)
    # a vector without direction makes NaN angles in the reference: count those out
    degenerate = not r2.min() > 0.0
    zero = None
    if degenerate or not finite:  # the reference's ZERO_VECTOR: |a|^2 not > 0, or not finite
        norm2 = nx * nx + r2
        zero = ~(norm2 > 0.0) | ~np.isfinite(norm2)
    if roll_formula == "regularized":
        # q = sign(a_z) sqrt(a_z^2 + mu a_x^2), sign(0) = +1, written over a_z
        np.multiply(nx, nx, out=t)
        t *= mu
        sign_neg = mask[: k * d].reshape(k, d)
        np.less(az, 0.0, out=sign_neg)
        np.multiply(az, az, out=dr)
        np.add(dr, t, out=t)
        np.sqrt(t, out=az)
        np.negative(az, out=az, where=sign_neg)
    np.arctan2(ay, az, out=dr)
    np.subtract(dr, c_r, out=dr)
    if not (dr.max() < np.pi and dr.min() >= -np.pi):  # NaN fails too: wrap (same bits)
        dr[...] = _wrap(dr)
    s_p, s_r = dp.sum(axis=1), dr.sum(axis=1)
    if zero is None and np.isfinite(s_p).all() and np.isfinite(s_r).all():
        n = np.full(k, float(d))
    else:
        # NaN pitch (asin domain), a_y = q = 0 (no roll), no direction or no value
        ok = np.isfinite(dp) & np.isfinite(dr)
        ok &= ~((ay == 0.0) & (az == 0.0))
        if zero is not None:
            ok &= ~zero
        dp[~ok] = 0.0
        dr[~ok] = 0.0
        n = ok.sum(axis=1).astype(np.float64)
        s_p, s_r = dp.sum(axis=1), dr.sum(axis=1)
    s_pr = np.einsum("ij,ij->i", dp, dr)
    np.multiply(dp, dp, out=t)  # r2 and t are free: powers for the fourth moments
    np.multiply(dr, dr, out=r2)
    return (
        n,
        s_p,
        t.sum(axis=1),
        s_r,
        r2.sum(axis=1),
        s_pr,
        np.einsum("ij,ij->i", t, dp),
        np.einsum("ij,ij->i", t, t),
        np.einsum("ij,ij->i", r2, dr),
        np.einsum("ij,ij->i", r2, r2),
    )


def _task_generator(root: np.random.SeedSequence, i: int) -> np.random.Generator:
    """The generator of task i: child i of ``root`` (as ``root.spawn`` would make it),
    built when the task runs, so that memory does not grow with the number of tasks.

    SFC64 bits: the ziggurat normals run about 10 % faster than with PCG64 here."""
    child = np.random.SeedSequence(
        root.entropy, spawn_key=tuple(root.spawn_key) + (i,), pool_size=root.pool_size
    )
    return np.random.Generator(np.random.SFC64(child))


def _monte_carlo(
    th: Array,
    ga: Array,
    error: AccelErrorSource,
    g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
    samples: int,
    rng: RngLike,
    workers: int | None,
    mu: float = DEFAULT_MU,
) -> TiltErrorStats:
    """Monte Carlo in tasks of at most ``MC_CHUNK_SAMPLES`` samples, on all cores.

    Each task draws its noise from its own generator (child i of one seed sequence) and
    reduces its draws to six shifted sums per point at once (:func:`_mc_sums`), so memory
    is a few MB per thread whatever the sample count. Tasks are consumed in a fixed
    order, so the result does not depend on ``workers``. For a
    :class:`~inclino.sensor.error_source.GaussianAccelError` the noise is drawn in float32 by the
    ziggurat (``standard_normal(dtype=float32)``, half the cost of float64) and scaled by
    the covariance's factor in float64; the readings, angles and sums are float64. Other
    sources draw through ``error.sample``.
    """
    if samples < 2:
        raise ValueError(f"Monte Carlo needs at least 2 samples per point, got {samples}")
    shape = th.shape
    th1, ga1 = np.ravel(th), np.ravel(ga)
    a = gravity_body(th1, ga1, g=g)
    mean = np.asarray(error.mean_reading(a), dtype=np.float64)
    # Shift the sums by the deterministic error so that they stay well conditioned.
    det = tilt(mean, pitch_formula=pitch_formula, roll_formula=roll_formula, g=g)
    shift_p = np.nan_to_num(det.pitch - th1)
    shift_r = np.nan_to_num(wrap_angle(det.roll - ga1))
    c_p = th1 + shift_p
    c_r = ga1 + shift_r

    # exactly the Gaussian source: a subclass goes through its own sample()
    gaussian = isinstance(error, GaussianAccelError) and type(error) is GaussianAccelError
    chol = _factor(error.covariance_g2) if isinstance(error, GaussianAccelError) else None
    mod = _kernels.ext() if gaussian else None
    if mod is not None and chol is not None:
        return _monte_carlo_compiled(
            mod, mean, chol, c_p, c_r, shift_p, shift_r, shape, g, pitch_formula,
            roll_formula, samples, rng, workers, mu,
        )  # fmt: skip

    n_points = th1.size
    draws_per_task = min(samples, MC_CHUNK_SAMPLES)
    points_per_task = max(1, MC_CHUNK_SAMPLES // draws_per_task)
    draw_starts = range(0, samples, draws_per_task)
    n_tasks = -(-n_points // points_per_task) * len(draw_starts)
    root = spawn(rng, 1)[0].bit_generator.seed_seq
    assert isinstance(root, np.random.SeedSequence)
    local = threading.local()
    caller_err = np.geterr()

    def tasks() -> Iterator[tuple[int, int, int, int, int]]:
        i = 0
        for p0 in range(0, n_points, points_per_task):
            for d0 in draw_starts:
                yield (
                    i,
                    p0,
                    min(p0 + points_per_task, n_points),
                    d0,
                    min(d0 + draws_per_task, samples),
                )
                i += 1

    def run(task: tuple[int, int, int, int, int]) -> tuple[int, tuple[Array, ...]]:
        i, p0, p1, d0, d1 = task
        k, d = p1 - p0, d1 - d0
        bufs = getattr(local, "bufs", None)
        if bufs is None:
            bufs = local.bufs = _MCBuffers()
        gen = _task_generator(root, i)
        nx, ay, az = (b[: k * d].reshape(k, d) for b in bufs.f[4:])
        with np.errstate(**caller_err):
            if gaussian and chol is not None:
                z = bufs.z[: 3 * k * d].reshape(3, k, d)
                gen.standard_normal(out=z, dtype=np.float32)
                for axis, col in enumerate((nx, ay, az)):
                    sign = -1.0 if axis == 0 else 1.0  # the x column is kept negated
                    terms = [
                        (np.float64(sign * chol[axis, j]), z[j])
                        for j in range(3)
                        if chol[axis, j] != 0.0
                    ]
                    if terms:  # float64 coefficients: the products are float64
                        np.multiply(terms[0][1], terms[0][0], out=col)
                        for c, zj in terms[1:]:
                            col += c * zj
                    else:
                        col.fill(0.0)
                    col += (sign * mean[p0:p1, axis])[:, None]
            else:
                reading = np.asarray(
                    error.sample(np.broadcast_to(a[p0:p1], (d, k, 3)), gen), dtype=np.float64
                )
                np.negative(reading[..., 0].T, out=nx)
                np.copyto(ay, reading[..., 1].T)
                np.copyto(az, reading[..., 2].T)
            with np.errstate(invalid="ignore", divide="ignore"):
                sums = _mc_sums(
                    nx,
                    ay,
                    az,
                    c_p[p0:p1, None],
                    c_r[p0:p1, None],
                    g,
                    pitch_formula,
                    roll_formula,
                    mu,
                    bufs.f,
                    bufs.mask,
                )
        return p0, sums

    acc = np.zeros((_N_SUMS, n_points))
    n_workers = min(resolve_workers(workers), n_tasks)
    for p0, sums in ordered_map(run, tasks(), n_workers):
        acc[:, p0 : p0 + sums[0].size] += np.stack(sums)
    return _mc_stats(acc, shift_p, shift_r, shape)


def _monte_carlo_compiled(
    mod: Any,
    mean: Array,
    chol: Array,
    c_p: Array,
    c_r: Array,
    shift_p: Array,
    shift_r: Array,
    shape: tuple[int, ...],
    g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
    samples: int,
    rng: RngLike,
    workers: int | None,
    mu: float,
) -> TiltErrorStats:
    """The Gaussian Monte Carlo fused in the compiled kernel (inclino._kernels_ext): per
    sample, 4 x 32 bits of Philox4x32-10 at counter (sample, point) under a key drawn from
    ``rng``, three standard normals by Box-Muller (float32, 24-bit uniforms), the reading
    a = m + L z (float64), the pitch and roll errors as one atan2 each of the reading
    rotated by the point's centre c (theta - c = atan2(sin theta cos c - cos theta sin c,
    cos theta cos c + sin theta sin c), float32 atan2 of the small difference), and the
    same ten shifted sums as :func:`_mc_sums`; no sample is stored. The draws of a
    (seed, point, sample) never depend on ``workers``."""
    key = spawn(rng, 1)[0].integers(0, 1 << 32, size=2, dtype=np.uint64)
    n_points = c_p.size
    acc = np.empty((_N_SUMS, n_points))
    mod.monte_carlo(
        np.ascontiguousarray(mean, dtype=np.float64),
        np.ascontiguousarray(chol, dtype=np.float64),
        np.cos(c_p),
        np.sin(c_p),
        np.cos(c_r),
        np.sin(c_r),
        acc,
        int(samples),
        int(key[0]),
        int(key[1]),
        pitch_formula == "asin",
        roll_formula == "regularized",
        float(g),
        float(mu),
        resolve_workers(workers),
    )
    return _mc_stats(acc, shift_p, shift_r, shape)


def _mc_stats(acc: Array, shift_p: Array, shift_r: Array, shape: tuple[int, ...]) -> TiltErrorStats:
    """Mean, std, covariance and their standard errors from the shifted sums.

    The standard error of a standard deviation s is sqrt((m4 - s^4) / (4 s^2 n)) with m4 the
    sample's fourth central moment (delta method on Var(s^2) = (mu4 - sigma^4) / n); for
    normal errors it is s / sqrt(2 n), but a quantised reading can be far from normal.
    """
    n, s_p, s_pp, s_r, s_rr, s_pr, s_p3, s_p4, s_r3, s_r4 = acc
    with np.errstate(invalid="ignore", divide="ignore"):
        m_p, m_r = s_p / n, s_r / n
        dof = n - 1
        var_p = (s_pp - n * m_p * m_p) / dof
        var_r = (s_rr - n * m_r * m_r) / dof
        cov_pr = (s_pr - n * m_p * m_r) / dof
        std_p, std_r = np.sqrt(np.clip(var_p, 0, None)), np.sqrt(np.clip(var_r, 0, None))

        def se(s: Array) -> Array:  # standard error of a mean
            out: Array = s / np.sqrt(n)
            return out

        def central4(m: Array, s2: Array, s3: Array, s4: Array) -> Array:
            # E[(d - m)^4] from the raw power sums of the shifted errors d
            e2, e3, e4 = s2 / n, s3 / n, s4 / n
            out: Array = e4 - 4 * m * e3 + 6 * m * m * e2 - 3 * m**4
            return out

        def se_std(s: Array, m4: Array) -> Array:  # of a standard deviation
            var = s * s
            out: Array = np.sqrt(np.clip(m4 - var * var, 0, None) / (4 * var * n))
            return out

        m4_p = central4(m_p, s_pp, s_p3, s_p4)
        m4_r = central4(m_r, s_rr, s_r3, s_r4)

        return TiltErrorStats(
            pitch_mean=(m_p + shift_p).reshape(shape),
            pitch_std=std_p.reshape(shape),
            roll_mean=wrap_angle(m_r + shift_r).reshape(shape),
            roll_std=std_r.reshape(shape),
            pitch_roll_cov=cov_pr.reshape(shape),
            method="monte-carlo",
            n_samples=n.astype(np.int64).reshape(shape),
            pitch_mean_se=se(std_p).reshape(shape),
            pitch_std_se=se_std(std_p, m4_p).reshape(shape),
            roll_mean_se=se(std_r).reshape(shape),
            roll_std_se=se_std(std_r, m4_r).reshape(shape),
        )


#: |cos(pitch)| at or below which a first-order method is evaluated at the singularity.
_COS_SINGULAR = 1e-12


def _first_order_singularity(
    stats: TiltErrorStats, th: Array, *, paper: bool = False
) -> TiltErrorStats:
    """At pitch +/-90 deg a first-order method divides by cos(pitch) = 6e-17: roll is
    unobservable there, so its error is reported as a NaN mean and an infinite standard
    deviation (and, for the paper's Eqs 7-10, pitch too), never as a huge finite number."""
    at = np.abs(np.cos(th)) <= _COS_SINGULAR
    if not np.any(at):
        return stats

    def mask(x: Array, value: float) -> Array:
        out: Array = np.where(at, value, x)
        return out

    return dataclasses.replace(
        stats,
        roll_mean=mask(stats.roll_mean, np.nan),
        roll_std=mask(stats.roll_std, np.inf),
        pitch_roll_cov=mask(stats.pitch_roll_cov, np.nan),
        pitch_mean=mask(stats.pitch_mean, np.nan) if paper else stats.pitch_mean,
        pitch_std=mask(stats.pitch_std, np.inf) if paper else stats.pitch_std,
    )


def propagate(
    pitch: ArrayLike,
    roll: ArrayLike,
    error: AccelErrorSource,
    *,
    method: Method = "exact",
    pitch_formula: PitchFormula = "atan2",
    roll_formula: RollFormula = "atan2",
    gravity_g: float = 1.0,
    samples: int = 10_000,
    rng: RngLike = None,
    workers: int | None = None,
) -> TiltErrorStats:
    """Pitch and roll error statistics over a grid of true attitudes.

    Parameters
    ----------
    pitch, roll : array_like, rad
        True attitudes, broadcast to the grid's shape; |pitch| <= pi/2.
    error : AccelErrorSource
        The accelerometer's error (e.g. :class:`~inclino.sensor.error_source.GaussianAccelError`).
    method : {"paper", "linear", "exact", "monte-carlo"}
        See the module docstring.
    pitch_formula : {"atan2", "asin"}
        ``"asin"`` is the paper's Eq. 3 (``"paper"`` always assumes it).
    roll_formula : {"atan2", "regularized"}
    gravity_g : float
        Local gravity in g_n; also the nominal g of the asin formula.
    samples : int
        Monte Carlo draws per attitude.
    rng : numpy.random.Generator, int or None
        Monte Carlo seed; results do not depend on ``workers``.
    workers : int or None
        Threads for Monte Carlo and the blocked "linear" / "exact" (default: all cores);
        results do not depend on it.

    Returns
    -------
    TiltErrorStats
    """
    th, ga = _grid(pitch, roll)
    if method == "paper":
        return _paper(th, ga, error, gravity_g)
    if method in ("linear", "exact"):
        return _analytic(
            th, ga, error, gravity_g, pitch_formula, roll_formula, method == "exact", workers
        )
    if method == "monte-carlo":
        return _monte_carlo(
            th, ga, error, gravity_g, pitch_formula, roll_formula, samples, rng, workers
        )
    raise ValueError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
