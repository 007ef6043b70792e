"""The calibration's own uncertainty, as an accelerometer error source for propagation.

After compensation with estimated parameters theta_hat = theta + delta, the calibrated
reading of a true specific force a is, to first order,

    a_cal = a + J(a) delta,   J(a) = d a_cal / d [b, M] = [-M, (M^-1 a)^T per row]

(:meth:`CalibrationResult.application_jacobian`), with delta ~ N(0, C) and C the
parameter covariance. Over the population of calibrations the residual error is therefore
zero-mean with an attitude-dependent covariance J(a) C J(a)^T; the sensor's own noise after
calibration, M Sigma_n M^T, adds to it. :class:`CalibratedAccelError` implements the
:class:`~inclino.sensor.error_source.AccelErrorSource` protocol with that covariance, in g_n, so
:func:`inclino.design.propagation.propagate` turns it into the predicted pitch and roll accuracy
after compensation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..random import RngLike, as_generator
from ..units import G_N_MPS2
from .result import CalibrationResult

__all__ = ["CalibratedAccelError", "residual_error_model"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class CalibratedAccelError:
    """Residual accelerometer error after compensation (module docstring), in g_n.

    Parameters
    ----------
    calibration : CalibrationResult
    noise_covariance_g2 : ndarray, shape (3, 3), g_n^2
        Covariance of one compensated reading's noise (after averaging, if any); zero for
        the calibration's contribution alone.
    """

    calibration: CalibrationResult
    noise_covariance_g2: Array = field(default_factory=lambda: np.zeros((3, 3)))
    _to_g: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        cov = np.asarray(self.noise_covariance_g2, dtype=np.float64)
        if cov.shape != (3, 3):
            raise ValueError(f"noise_covariance_g2 must have shape (3, 3), got {cov.shape}")
        object.__setattr__(self, "noise_covariance_g2", cov)
        to_g = 1.0 / G_N_MPS2 if self.calibration.unit_out == "mps2" else 1.0
        object.__setattr__(self, "_to_g", to_g)

    def mean_reading(self, accel_true_g: Array) -> Array:
        """Unbiased to first order: the true specific force, (..., 3) g_n."""
        return np.asarray(accel_true_g, dtype=np.float64)

    def calibration_covariance(self, accel_true_g: ArrayLike) -> Array:
        """J(a) C J(a)^T in g_n^2, shape (..., 3, 3)."""
        a = np.asarray(accel_true_g, dtype=np.float64) / self._to_g  # unit_out
        jac = self.calibration.application_jacobian(a)
        c = self.calibration.parameter_covariance
        out: Array = np.einsum("...ip,pq,...jq->...ij", jac, c, jac) * self._to_g**2
        return out

    def noise_covariance(self, accel_true_g: Array) -> Array:
        """Calibration covariance plus the reading noise, shape (..., 3, 3), g_n^2."""
        return self.calibration_covariance(accel_true_g) + self.noise_covariance_g2

    def sample(self, accel_true_g: Array, rng: RngLike = None) -> Array:
        """One draw per true vector of the residual error (a new calibration each)."""
        gen = as_generator(rng)
        a = np.asarray(accel_true_g, dtype=np.float64)
        cov = np.broadcast_to(self.noise_covariance(a), a.shape + (3,))
        w, v = np.linalg.eigh(cov)
        chol = v * np.sqrt(np.clip(w, 0.0, None))[..., None, :]
        z = gen.standard_normal(a.shape)
        out: Array = a + np.einsum("...ij,...j->...i", chol, z)
        return out


def residual_error_model(
    calibration: CalibrationResult, *, noise_std_g: ArrayLike = 0.0
) -> CalibratedAccelError:
    """The residual error after compensation with ``calibration``, for
    :func:`inclino.design.propagation.propagate`.

    Parameters
    ----------
    calibration : CalibrationResult
    noise_std_g : float or array_like (3,), g_n
        Noise of one compensated reading on each axis (0: the calibration's part only).

    Examples
    --------
    >>> from inclino.design.propagation import propagate
    >>> # stats = propagate(pitch, roll, residual_error_model(cal), method="linear")
    """
    std = np.broadcast_to(np.asarray(noise_std_g, dtype=np.float64), (3,))
    return CalibratedAccelError(calibration, np.diag(std**2))
