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

from typing import Literal

from numpy.typing import ArrayLike

from ...random import RngLike
from ...sensor.error_source import AccelErrorSource
from ...tilt import PitchFormula, RollFormula
from .analytic import _analytic
from .monte_carlo import _monte_carlo
from .reference import paper_method
from .stats import TiltErrorStats, _grid

__all__ = ["Method", "METHODS", "TiltErrorStats", "propagate"]


Method = Literal["paper", "linear", "exact", "monte-carlo"]


METHODS: tuple[Method, ...] = ("paper", "linear", "exact", "monte-carlo")


def propagate(
    pitch_rad: ArrayLike,
    roll_rad: ArrayLike,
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
    pitch_rad, roll_rad : array_like, rad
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
    th, ga = _grid(pitch_rad, roll_rad)
    if method == "paper":
        return paper_method(th, ga, error, gravity_g)
    if method in ("linear", "exact"):
        return _analytic(
            th, ga, error, gravity_g, pitch_formula, roll_formula, method == "exact", workers
        )
    if method == "monte-carlo":
        return _monte_carlo(
            th, ga, error, gravity_g, pitch_formula, roll_formula, samples, rng, workers
        )
    raise ValueError(f"unknown method {method!r}; use one of {', '.join(METHODS)}")
