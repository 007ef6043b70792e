"""The exact and linear methods for a Gaussian error on a separable grid: pitch and roll
moments in closed form from shared squares, one block of pitches at a time."""

from __future__ import annotations

import numpy as np

from ..._parallel import for_each_span
from ...sensor.error_source import GaussianAccelError
from ...tilt import PitchFormula, gravity_body
from .reference import exact_reference, linear_reference
from .stats import MAP_BLOCK_POINTS, Array, _wrap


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


def _gaussian_moments(
    x: Array,
    y: Array,
    z: Array,
    var: Array,
    bias: Array,
    *,
    exact: bool,
    gravity_g: float,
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
    yz2 = (y2, z2, rho2, 1.0 / rho2)  # with roll's k = 1 / r^2, shared by both angles
    roll, corr_r, var_r = _roll_moments(y, z, yz2, vy, vz, bias, exact=exact, iso=iso)
    if pitch_formula == "asin":  # depends on x alone: on a grid, one value per row
        pitch, corr_p, var_p = _pitch_asin_moments(x, vx, bias, exact=exact, gravity_g=gravity_g)
        # independent axes: pitch (x) and roll (y, z) share none
        return pitch, roll, corr_p, corr_r, var_p, var_r, None
    pitch, corr_p, var_p, cov = _pitch_atan2_moments(
        x, y, z, yz2, (vx, vy, vz), bias, exact=exact, iso=iso
    )
    return pitch, roll, corr_p, corr_r, var_p, var_r, cov


def _roll_moments(
    y: Array,
    z: Array,
    yz2: tuple[Array, Array, Array, Array],
    vy: float,
    vz: float,
    bias: Array,
    *,
    exact: bool,
    iso: bool,
) -> tuple[Array, Array | None, Array]:
    """Roll atan2 at (y, z) (``y`` itself for "linear"), its mean correction (None where
    identically zero) and its variance (:func:`_gaussian_moments`). Gradient
    (0, z k, -y k), Hessian yy = -2 yz k^2 = -zz, yz = (y^2 - z^2) k^2, with
    ``yz2`` = (y^2, z^2, rho^2, k = 1 / rho^2)."""
    y2, z2, _, k = yz2
    # the angles at the point: only "exact" uses them ("linear" is J mu at the truth)
    roll = np.arctan2(y, z) if exact else y
    corr_r: Array | None
    if exact:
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
    return roll, corr_r, var_r


def _pitch_asin_moments(
    x: Array, vx: float, bias: Array, *, exact: bool, gravity_g: float
) -> tuple[Array, Array, Array]:
    """Pitch asin(-x / g), its mean correction and variance: J = -1 / (g c),
    H = u / (g^2 c^3), u = -x / g, c = sqrt(1 - u^2)."""
    u = -x / gravity_g
    c = np.sqrt(1.0 - u * u)
    pitch = np.arcsin(u)
    jx = -1.0 / (gravity_g * c)
    var_p = vx * jx * jx
    if exact:
        hxx = u / (gravity_g * gravity_g * c**3)
        var_p = var_p + 0.5 * (vx * vx) * (hxx * hxx)
        corr_p = 0.5 * vx * hxx
    else:
        corr_p = bias[0] * jx
    return pitch, corr_p, var_p


def _pitch_atan2_moments(
    x: Array,
    y: Array,
    z: Array,
    yz2: tuple[Array, Array, Array, Array],
    v: tuple[float, float, float],
    bias: Array,
    *,
    exact: bool,
    iso: bool,
) -> tuple[Array, Array, Array, Array | None]:
    """Pitch atan2(-x, rho) (``x`` itself for "linear"), its mean correction, variance and
    its covariance with roll (None where identically zero): :func:`_gaussian_moments`."""
    vx, vy, vz = v
    y2, z2, rho2, k = yz2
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
            return pitch, corr_p, vx * k1, None
        var_p = (vx * rho2 + x2 * (vy * y2 + vz * z2) * k) * (k1 * k1)
        cov = (vy - vz) * (c * (y * z) * k)
        return pitch, corr_p, var_p, cov
    if iso:
        corr_p = (0.5 * vx) * c
        var_p = (vx * k1) * (1.0 + (0.5 * vx) * k1 * (2.0 + x2 * k))
        return pitch, corr_p, var_p, None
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
    return pitch, corr_p, var_p, cov


def _gaussian_block(
    th: Array,
    ga: Array,
    ax: Array,
    ay: Array,
    az: Array,
    error: GaussianAccelError,
    gravity_g: float,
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
            x, y, z, var, bias, exact=exact, gravity_g=gravity_g, pitch_formula=pitch_formula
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
            reference = exact_reference if exact else linear_reference
            res = reference(thb[bad], gab[bad], error, gravity_g, pitch_formula, "atan2")
            for i, name in enumerate(_STAT_NAMES):
                out[i][bad] = getattr(res, name)


_STAT_NAMES = (
    "pitch_mean_rad",
    "pitch_std_rad",
    "roll_mean_rad",
    "roll_std_rad",
    "pitch_roll_cov_rad2",
)


def _analytic_gaussian(
    th: Array,
    ga: Array,
    error: GaussianAccelError,
    gravity_g: float,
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
                ct = gravity_g * ct_all[s:e, None]  # gravity_body: g cos(theta) sin(gamma) ...
                _gaussian_block(
                    rows[s:e, None],
                    cols[None, :],
                    -gravity_g * st_all[s:e, None],
                    ct * sg,
                    ct * cg,
                    error,
                    gravity_g,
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
            a = gravity_body(th1[s:e], ga1[s:e], gravity_g=gravity_g)
            _gaussian_block(
                th1[s:e],
                ga1[s:e],
                a[:, 0],
                a[:, 1],
                a[:, 2],
                error,
                gravity_g,
                pitch_formula,
                exact,
                flat[:, s:e],
            )

    for_each_span(th1.size, MAP_BLOCK_POINTS, workers, body)
