"""Averaging advice: the random tilt error against averaging time at one attitude, its
optimum, and the averaging time that meets a target (from the per-axis Allan model
sigma_i^2(tau) = ND_i^2 / (2 tau) + (0.664 B_i)^2 + K_i^2 tau / 3, IEEE Std 952 Annex C).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..tilt import PitchFormula, RollFormula, gravity_body, pitch_derivatives, roll_derivatives
from ..units import BIAS_INSTABILITY_FACTOR

if TYPE_CHECKING:
    from .characterize import Characterization

__all__ = [
    "AllanModel",
    "AveragingCurve",
    "AveragingTarget",
    "averaging_curve",
    "averaging_time_for",
]


@dataclass(frozen=True)
class AllanModel:
    """Per-axis Allan variance sigma_i^2(tau) = ND_i^2 / (2 tau) + (0.664 B_i)^2 + K_i^2 tau / 3.

    Attributes
    ----------
    noise_density_g_per_rthz, bias_instability_g, random_walk_g_per_rts : ndarray, shape (3,)
        ND (one-sided), B, K per axis.
    """

    noise_density_g_per_rthz: NDArray[np.float64]
    bias_instability_g: NDArray[np.float64]
    random_walk_g_per_rts: NDArray[np.float64]

    @classmethod
    def from_characterization(
        cls, char: Characterization, *, unresolved: Literal["estimate", "bound"] = "bound"
    ) -> AllanModel:
        """From fitted terms; an unresolved term at its upper bound (default) or estimate."""
        c = np.array([a.coefficients(unresolved=unresolved) for a in char.axes])
        return cls(c[:, 0], c[:, 1], c[:, 2])

    @classmethod
    def from_sensor(cls, model: Any) -> AllanModel:
        """From a :class:`inclino.sensor.SensorModel` (its density, B and K)."""
        nd = model.noise_density_g_per_rthz
        if nd is None:
            nd = model.white_noise_density_g_per_rthz()
        return cls(
            np.asarray(nd, dtype=np.float64),
            np.asarray(model.bias_instability_g, dtype=np.float64),
            np.asarray(model.random_walk_g_per_rts, dtype=np.float64),
        )

    @property
    def coefficients(self) -> NDArray[np.float64]:
        """Allan-variance coefficients, shape (3 axes, 3 terms): against 1/tau, 1, tau (g^2 s^-p)."""
        return np.stack(
            [
                self.noise_density_g_per_rthz**2 / 2.0,
                (BIAS_INSTABILITY_FACTOR * self.bias_instability_g) ** 2,
                self.random_walk_g_per_rts**2 / 3.0,
            ],
            axis=-1,
        )

    def adev_g(self, tau_s: ArrayLike) -> NDArray[np.float64]:
        """sigma_i(tau) (g), shape (..., 3)."""
        t = np.asarray(tau_s, dtype=np.float64)[..., None]
        c = self.coefficients
        return np.sqrt(c[:, 0] / t + c[:, 1] + c[:, 2] * t)


def _angle_coefficients(
    model: AllanModel,
    pitch_rad: float,
    roll_rad: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
) -> NDArray[np.float64]:
    """(A, B, C) of sigma_angle^2 = A / tau + B + C tau for pitch and roll, shape (2, 3).

    Linear propagation of independent axis noise: sigma_theta^2 = sum_i (d theta / d a_i)^2
    sigma_i^2 (the paper's Eqs 9-10 generalised to any attitude and formula).
    """
    a = gravity_body(pitch_rad, roll_rad)
    _, gp, _ = pitch_derivatives(a, formula=pitch_formula)
    _, gr, _ = roll_derivatives(a, formula=roll_formula)
    jac2 = np.stack([np.asarray(gp) ** 2, np.asarray(gr) ** 2])  # (2, 3) rad^2 / g^2
    return np.asarray(jac2 @ model.coefficients, dtype=np.float64)


@dataclass(frozen=True)
class AveragingCurve:
    """Random tilt error against averaging time at one attitude.

    Attributes
    ----------
    tau_s : ndarray, shape (K,)
        Averaging times (s).
    pitch_std_rad, roll_std_rad : ndarray, shape (K,)
        Standard deviation of the averaged pitch and roll (rad), i.e. the Allan deviation
        of the angle: the scatter of one tau-average about the next.
    pitch_rad, roll_rad : float
        The attitude.
    optimal_tau_s : ndarray, shape (2,)
        Averaging time minimising the pitch and the roll error, sqrt(A / C) (inf when the
        random walk is zero: the error then falls to the floor forever).
    best_std_rad : ndarray, shape (2,)
        The minimum: sqrt(B + 2 sqrt(A C)).
    floor_std_rad : ndarray, shape (2,)
        The bias-instability floor sqrt(B) no averaging goes below.
    """

    tau_s: NDArray[np.float64]
    pitch_std_rad: NDArray[np.float64]
    roll_std_rad: NDArray[np.float64]
    pitch_rad: float
    roll_rad: float
    optimal_tau_s: NDArray[np.float64]
    best_std_rad: NDArray[np.float64]
    floor_std_rad: NDArray[np.float64]


def averaging_curve(
    model: AllanModel,
    tau_s: ArrayLike,
    *,
    pitch_rad: float = 0.0,
    roll_rad: float = 0.0,
    pitch_formula: PitchFormula = "atan2",
    roll_formula: RollFormula = "atan2",
) -> AveragingCurve:
    """Pitch and roll error against averaging time, with the optimum.

    Parameters
    ----------
    model : AllanModel
        Per-axis noise terms.
    tau_s : array_like, shape (K,)
        Averaging times (s), > 0.
    pitch_rad, roll_rad : float
        Attitude (rad).
    pitch_formula, roll_formula
        Tilt formulas (see :func:`inclino.tilt.tilt`).

    Returns
    -------
    AveragingCurve

    Notes
    -----
    Only the random terms average; a constant bias does not, and is not in this curve.
    sigma_angle^2(tau) = A / tau + B + C tau, minimum at tau* = sqrt(A / C) where it is
    B + 2 sqrt(A C).
    """
    t = np.asarray(tau_s, dtype=np.float64).ravel()
    if np.any(~np.isfinite(t) | (t <= 0)):
        raise ValueError("averaging times must be finite and > 0 s")
    coef = _angle_coefficients(model, pitch_rad, roll_rad, pitch_formula, roll_formula)
    var = coef[:, 0:1] / t + coef[:, 1:2] + coef[:, 2:3] * t
    a, b, c = coef[:, 0], coef[:, 1], coef[:, 2]
    with np.errstate(divide="ignore", over="ignore"):
        tau_opt = np.where(c > 0, np.sqrt(a / np.where(c > 0, c, 1.0)), np.inf)
    best = np.sqrt(b + 2.0 * np.sqrt(a * c))
    return AveragingCurve(
        tau_s=t,
        pitch_std_rad=np.sqrt(var[0]),
        roll_std_rad=np.sqrt(var[1]),
        pitch_rad=float(pitch_rad),
        roll_rad=float(roll_rad),
        optimal_tau_s=tau_opt,
        best_std_rad=best,
        floor_std_rad=np.sqrt(b),
    )


@dataclass(frozen=True)
class AveragingTarget:
    """The averaging time that brings pitch and roll error to a target.

    Attributes
    ----------
    target_rad : float
        Target (rad) for k_sigma standard deviations.
    k_sigma : float
        The target is k_sigma * std.
    tau_s : ndarray, shape (2,)
        Shortest averaging time reaching the target for pitch and roll (s); nan where
        unreachable.
    reachable : ndarray of bool, shape (2,)
    best_rad : ndarray, shape (2,)
        The best achievable k_sigma * std (rad), at the optimal time.
    limit : tuple of str
        Per angle: ``"reached"``, ``"bias instability floor"`` (the floor itself is above
        the target) or ``"random walk"`` (the floor is below the target but the random
        walk turns the curve up before it gets there).
    """

    target_rad: float
    k_sigma: float
    tau_s: NDArray[np.float64]
    reachable: NDArray[np.bool_]
    best_rad: NDArray[np.float64]
    limit: tuple[str, str]

    @property
    def both_tau_s(self) -> float:
        """Averaging time meeting the target on pitch and roll at once (nan if not both)."""
        return float(np.max(self.tau_s)) if bool(np.all(self.reachable)) else float("nan")


def averaging_time_for(
    model: AllanModel,
    target_rad: float,
    *,
    k_sigma: float = 1.0,
    pitch_rad: float = 0.0,
    roll_rad: float = 0.0,
    pitch_formula: PitchFormula = "atan2",
    roll_formula: RollFormula = "atan2",
) -> AveragingTarget:
    """Shortest averaging time with k_sigma * std(angle) <= target, or why none exists.

    Solves C tau^2 + (B - s^2) tau + A = 0 with s = target / k_sigma (smallest positive
    root); no root when s^2 < B + 2 sqrt(A C).

    Parameters
    ----------
    model : AllanModel
    target_rad : float
        Target error (rad), > 0.
    k_sigma : float
        Coverage factor (1: one standard deviation).
    pitch_rad, roll_rad, pitch_formula, roll_formula
        As :func:`averaging_curve`.

    Returns
    -------
    AveragingTarget
    """
    if not (target_rad > 0 and math.isfinite(target_rad)):
        raise ValueError(f"target must be > 0, got {target_rad}")
    if not k_sigma > 0:
        raise ValueError(f"k_sigma must be > 0, got {k_sigma}")
    coef = _angle_coefficients(model, pitch_rad, roll_rad, pitch_formula, roll_formula)
    s2 = (target_rad / k_sigma) ** 2
    taus = np.full(2, np.nan)
    ok = np.zeros(2, dtype=bool)
    limit: list[str] = []
    for j in range(2):
        a, b, c = (float(x) for x in coef[j])
        best2 = b + 2.0 * math.sqrt(a * c)
        if s2 <= b:
            limit.append("bias instability floor")
        elif s2 < best2:
            limit.append("random walk")
        else:
            ok[j] = True
            limit.append("reached")
            if a == 0.0:
                taus[j] = 0.0
            elif c == 0.0:
                taus[j] = a / (s2 - b)
            else:
                disc = max((s2 - b) ** 2 - 4.0 * a * c, 0.0)
                taus[j] = 2.0 * a / ((s2 - b) + math.sqrt(disc))  # the smaller root, stably
    best = k_sigma * np.sqrt(coef[:, 1] + 2.0 * np.sqrt(coef[:, 0] * coef[:, 2]))
    return AveragingTarget(float(target_rad), float(k_sigma), taus, ok, best, (limit[0], limit[1]))
