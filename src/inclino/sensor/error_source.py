"""Accelerometer error sources: what a sensor reads, given the true specific force.

An :class:`AccelErrorSource` is anything with three vectorised methods:

- ``mean_reading(accel_true_g)``: the deterministic part of the reading (bias, scale,
  misalignment, nonlinearity, quantisation ...) in g_n, shape (..., 3);
- ``noise_covariance(accel_true_g)``: covariance of the random part (g_n^2), shape (3, 3)
  or (..., 3, 3);
- ``sample(accel_true_g, rng)``: one random reading per true vector, shape (..., 3).

The paper's model is :class:`GaussianAccelError`: independent per-axis N(mu, sigma^2)
(paper Section 2). Richer sensor models (``inclino.sensor``) implement the same protocol,
so every propagation method and the Monte Carlo accept either.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..random import RngLike, as_generator

__all__ = ["AccelErrorSource", "GaussianAccelError", "PAPER_BIAS_G", "PAPER_NOISE_G"]

#: The paper's simulated accelerometer error, Section 3: N(0.012 g_n, 0.001 g_n), each axis.
PAPER_BIAS_G: float = 0.012
PAPER_NOISE_G: float = 0.001


@runtime_checkable
class AccelErrorSource(Protocol):
    """The protocol every error model implements (see module docstring)."""

    def mean_reading(self, accel_true_g: NDArray[np.float64]) -> NDArray[np.float64]: ...

    def noise_covariance(self, accel_true_g: NDArray[np.float64]) -> NDArray[np.float64]: ...

    def sample(
        self, accel_true_g: NDArray[np.float64], rng: RngLike = None
    ) -> NDArray[np.float64]: ...


def _vec3(value: ArrayLike, name: str) -> NDArray[np.float64]:
    v = np.asarray(value, dtype=np.float64)
    if v.ndim == 0:
        v = np.full(3, float(v))
    if v.shape != (3,):
        raise ValueError(f"{name} must be a scalar or 3 values, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite, got {v.tolist()}")
    return v


@dataclass(frozen=True)
class GaussianAccelError:
    """Additive Gaussian error: a_meas = a_true + bias + n, n ~ N(0, Sigma).

    Parameters
    ----------
    bias_g : ndarray, shape (3,), g_n
        Mean error mu of each axis (the paper's "zero bias error").
    covariance_g2 : ndarray, shape (3, 3), g_n^2
        Covariance Sigma of the random error; correlations between axes allowed.
    """

    bias_g: NDArray[np.float64]
    covariance_g2: NDArray[np.float64]
    _chol: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        bias = _vec3(self.bias_g, "bias_g")
        cov = np.asarray(self.covariance_g2, dtype=np.float64)
        if cov.shape != (3, 3):
            raise ValueError(f"covariance_g2 must have shape (3, 3), got {cov.shape}")
        if not np.all(np.isfinite(cov)) or not np.allclose(cov, cov.T, rtol=1e-12, atol=0):
            raise ValueError("covariance_g2 must be finite and symmetric")
        w, v = np.linalg.eigh(cov)
        if w.min() < -1e-12 * max(w.max(), 1e-300):
            raise ValueError(f"covariance_g2 must be positive semi-definite (eigenvalues {w})")
        chol = v * np.sqrt(np.clip(w, 0.0, None))  # Sigma = L L^T, also for singular Sigma
        object.__setattr__(self, "bias_g", bias)
        object.__setattr__(self, "covariance_g2", cov)
        object.__setattr__(self, "_chol", chol)

    @classmethod
    def from_std(cls, bias_g: ArrayLike, noise_std_g: ArrayLike) -> GaussianAccelError:
        """Independent axes: bias mu (g_n) and standard deviation sigma (g_n), each a scalar
        (all axes) or 3 values."""
        std = _vec3(noise_std_g, "noise_std_g")
        if np.any(std < 0):
            raise ValueError(f"noise standard deviation must be >= 0, got {std.tolist()}")
        return cls(bias_g=_vec3(bias_g, "bias_g"), covariance_g2=np.diag(std**2))

    @classmethod
    def paper(cls) -> GaussianAccelError:
        """The paper's Section 3 error: N(0.012 g_n, (0.001 g_n)^2) on each axis."""
        return cls.from_std(PAPER_BIAS_G, PAPER_NOISE_G)

    @property
    def noise_std_g(self) -> NDArray[np.float64]:
        """Per-axis standard deviation (g_n)."""
        return np.sqrt(np.diag(self.covariance_g2))

    def mean_reading(self, accel_true_g: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(accel_true_g, dtype=np.float64) + self.bias_g

    def noise_covariance(self, accel_true_g: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.covariance_g2

    def sample(self, accel_true_g: NDArray[np.float64], rng: RngLike = None) -> NDArray[np.float64]:
        gen = as_generator(rng)
        a = np.asarray(accel_true_g, dtype=np.float64)
        z = gen.standard_normal(a.shape)
        return a + self.bias_g + z @ self._chol.T
