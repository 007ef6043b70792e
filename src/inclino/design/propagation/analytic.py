"""The linear and exact methods over any grid: blocks of attitudes, the error's covariance
whitened once, the Gaussian closed forms where the grid allows them."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..._parallel import for_each_span, resolve_workers
from ...sensor.error_source import AccelErrorSource, GaussianAccelError
from ...tilt import (
    Grad3,
    Hess6,
    PitchFormula,
    RollFormula,
    gravity_body,
    pitch_derivative_components,
    roll_atan2_derivative_components,
    wrap_angle,
)
from .gaussian import _analytic_gaussian
from .reference import exact_reference, linear_reference
from .stats import (
    MAP_BLOCK_POINTS,
    Array,
    TiltErrorStats,
    _factor,
    _first_order_singularity,
    _store,
)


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
    m: Array, gravity_g: float, pitch_formula: PitchFormula
) -> tuple[Array, Grad3, Hess6, Array, Grad3, Hess6]:
    x, y, z = (np.ascontiguousarray(m[:, i]) for i in range(3))
    p, jp, hp = pitch_derivative_components(x, y, z, formula=pitch_formula, gravity_g=gravity_g)
    r, jr, hr = roll_atan2_derivative_components(y, z)
    return p, jp, hp, r, jr, hr


def _analytic_block(
    th: Array,
    ga: Array,
    error: AccelErrorSource,
    gravity_g: float,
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
    a = gravity_body(th, ga, gravity_g=gravity_g)
    cov = np.asarray(error.noise_covariance(a), dtype=np.float64)
    reference = exact_reference if exact else linear_reference
    if cov.shape != (3, 3) or roll_formula != "atan2":
        _store(reference(th, ga, error, gravity_g, pitch_formula, roll_formula), out, slice(None))
        return
    chol = _factor(cov)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        if exact:
            m = np.asarray(error.mean_reading(a), dtype=np.float64)
            p_m, jp, hp, r_m, jr, hr = _derivatives(m, gravity_g, pitch_formula)
            jpw, hpw = _whiten(jp, hp, chol)
            jrw, hrw = _whiten(jr, hr, chol)
            out[0] = p_m - th + 0.5 * _trace(hpw, th)
            out[1] = np.sqrt(_dot(jpw, jpw, th) + 0.5 * _frobenius(hpw, hpw, th))
            out[2] = wrap_angle(r_m - ga) + 0.5 * _trace(hrw, th)
            out[3] = np.sqrt(_dot(jrw, jrw, th) + 0.5 * _frobenius(hrw, hrw, th))
            out[4] = _dot(jpw, jrw, th) + 0.5 * _frobenius(hpw, hrw, th)
        else:
            mu = np.asarray(error.mean_reading(a), dtype=np.float64) - a
            _, jp, _, _, jr, _ = _derivatives(a, gravity_g, pitch_formula)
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
        _store(reference(th[bad], ga[bad], error, gravity_g, pitch_formula, roll_formula), out, bad)


def _analytic(
    th: Array,
    ga: Array,
    error: AccelErrorSource,
    gravity_g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
    exact: bool,
    workers: int | None,
) -> TiltErrorStats:
    """The blocked, multi-threaded "linear" / "exact" over the grid; agrees with the
    reference (:func:`linear_reference`, :func:`exact_reference`) to rounding (tested).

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
        _analytic_gaussian(th, ga, gauss, gravity_g, pitch_formula, exact, n_workers, out)
    else:
        th1, ga1 = th.reshape(-1), ga.reshape(-1)
        flat = out.reshape(5, -1)
        caller_err = np.geterr()

        def body(s: int, e: int) -> None:
            with np.errstate(**caller_err):
                _analytic_block(
                    th1[s:e],
                    ga1[s:e],
                    error,
                    gravity_g,
                    pitch_formula,
                    roll_formula,
                    exact,
                    flat[:, s:e],
                )

        for_each_span(th1.size, MAP_BLOCK_POINTS, n_workers, body)
    stats = TiltErrorStats(
        pitch_mean_rad=out[0],
        pitch_std_rad=out[1],
        roll_mean_rad=out[2],
        roll_std_rad=out[3],
        pitch_roll_cov_rad2=out[4],
        method="exact" if exact else "linear",
    )
    return stats if exact else _first_order_singularity(stats, th)
