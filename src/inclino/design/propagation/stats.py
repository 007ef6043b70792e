"""The result of a propagation (:class:`TiltErrorStats`) and what every method shares:
the attitude grid, the reading covariance, the first-order singularity at |pitch| = 90 deg."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...sensor.error_source import AccelErrorSource
from ...tilt import wrap_angle

__all__ = ["MAP_BLOCK_POINTS", "TiltErrorStats"]

Array = NDArray[np.float64]

#: Grid points per block of the blocked analytic methods ("linear", "exact").
MAP_BLOCK_POINTS: int = 1 << 13


@dataclass(frozen=True)
class TiltErrorStats:
    """Mean and standard deviation of pitch and roll error over a grid of attitudes.

    All arrays have the grid's shape; angles in rad.

    Attributes
    ----------
    pitch_mean_rad, pitch_std_rad, roll_mean_rad, roll_std_rad : ndarray, rad
    pitch_roll_cov_rad2 : ndarray, rad^2
        Covariance of pitch and roll error; NaN where the method does not define it.
    method : str
    paper_sign : bool
        True for ``"paper"``: values are true - measured as printed in the paper.
    n_samples : ndarray of int or None
        Monte Carlo: valid draws per point (draws with a NaN angle are excluded).
    pitch_mean_se_rad, pitch_std_se_rad, roll_mean_se_rad, roll_std_se_rad : ndarray or None, rad
        Monte Carlo: standard error of each estimate, sigma / sqrt(n) for a mean and
        sqrt((m4 - s^4) / (4 s^2 n)) for a standard deviation s (m4: the sample's fourth
        central moment; s / sqrt(2 n) for normal errors).
    """

    pitch_mean_rad: Array
    pitch_std_rad: Array
    roll_mean_rad: Array
    roll_std_rad: Array
    pitch_roll_cov_rad2: Array
    method: str
    paper_sign: bool = False
    n_samples: NDArray[np.int64] | None = None
    pitch_mean_se_rad: Array | None = None
    pitch_std_se_rad: Array | None = None
    roll_mean_se_rad: Array | None = None
    roll_std_se_rad: Array | None = None

    @property
    def shape(self) -> tuple[int, ...]:
        return self.pitch_mean_rad.shape

    @property
    def pitch_roll_corr(self) -> Array:
        """Correlation coefficient of pitch and roll error."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.pitch_roll_cov_rad2 / (self.pitch_std_rad * self.roll_std_rad)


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


def _wrap(d: Array) -> Array:
    """:func:`~inclino.tilt.wrap_angle` (which keeps the remainder's bits without it)."""
    return wrap_angle(d)


def _store(stats: TiltErrorStats, out: Array, where: slice | NDArray[np.bool_]) -> None:
    for i, name in enumerate(
        ("pitch_mean_rad", "pitch_std_rad", "roll_mean_rad", "roll_std_rad", "pitch_roll_cov_rad2")
    ):
        out[i, where] = getattr(stats, name)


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
        roll_mean_rad=mask(stats.roll_mean_rad, np.nan),
        roll_std_rad=mask(stats.roll_std_rad, np.inf),
        pitch_roll_cov_rad2=mask(stats.pitch_roll_cov_rad2, np.nan),
        pitch_mean_rad=mask(stats.pitch_mean_rad, np.nan) if paper else stats.pitch_mean_rad,
        pitch_std_rad=mask(stats.pitch_std_rad, np.inf) if paper else stats.pitch_std_rad,
    )
