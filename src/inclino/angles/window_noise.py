"""The noise of one window's mean reading (:class:`WindowNoise`: the sensor model's Allan
variance at the window's length, per axis, g_n^2), and the sensor a recording's angles
assume (:func:`resolve_sensor`)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..noise.averaging import AllanModel
from ..sensor.model import SensorModel
from ..units import BIAS_INSTABILITY_FACTOR
from .table import Array

__all__ = ["WindowNoise", "resolve_sensor"]


@dataclass(frozen=True)
class WindowNoise:
    """Per-axis noise of the mean of n consecutive readings (module docstring).

    Parameters
    ----------
    sample_var_g2 : ndarray, shape (3,), g_n^2
        v: variance of one reading (white noise and quantisation).
    density_g_per_rthz : ndarray, shape (3,), g_n / sqrt(Hz), one-sided
        ND.
    bias_instability_g : ndarray, shape (3,), g_n
        B (the Allan floor is 0.664 B).
    random_walk_g_per_rts : ndarray, shape (3,), g_n / sqrt(s)
        K.
    """

    sample_var_g2: Array
    density_g_per_rthz: Array
    bias_instability_g: Array
    random_walk_g_per_rts: Array

    @classmethod
    def none(cls) -> WindowNoise:
        """No sensor model: zero noise (sigma is then the calibration's part alone)."""
        z = np.zeros(3)
        return cls(z, z, z, z)

    @classmethod
    def from_sensor(cls, model: SensorModel, rate_hz: float) -> WindowNoise:
        """The noise terms of a sensor model read at ``rate_hz``.

        v is the model's one-reading variance (white over its bandwidth, quantised); a
        model without a bandwidth (e.g. from ``inclino characterize``) is taken as sampled
        white noise, v = ND^2 f_s / 2, plus LSB^2 / 12 when it has an output scale.
        """
        allan = AllanModel.from_sensor(model) if _has_density(model) else None
        nd = np.zeros(3) if allan is None else allan.noise_density_g_per_rthz
        noise_only = model.only("noise", "quantization")
        noise_only = replace(noise_only, averaging_s=None)
        try:
            level = np.array([0.0, 0.0, 1.0])
            v = np.diag(noise_only.noise_covariance(level)).copy()
        except ValueError:  # a density without a bandwidth
            v = nd**2 * rate_hz / 2.0
            lsb = model.lsb_g
            if lsb is not None:
                v = v + lsb**2 / 12.0
        return cls(
            sample_var_g2=np.asarray(v, dtype=np.float64),
            density_g_per_rthz=np.asarray(nd, dtype=np.float64),
            bias_instability_g=np.asarray(model.bias_instability_g, dtype=np.float64),
            random_walk_g_per_rts=np.asarray(model.random_walk_g_per_rts, dtype=np.float64),
        )

    def variance_g2(self, n: ArrayLike, rate_hz: float) -> Array:
        """s_i^2 of the mean of ``n`` readings at ``rate_hz`` (module docstring), (m, 3)."""
        n_arr = np.asarray(n, dtype=np.float64).reshape(-1, 1)
        tau = n_arr / rate_hz
        v = self.sample_var_g2
        white = np.minimum(v, np.maximum(v / n_arr, self.density_g_per_rthz**2 / (2.0 * tau)))
        flicker = (BIAS_INSTABILITY_FACTOR * self.bias_instability_g) ** 2
        walk = self.random_walk_g_per_rts**2 * tau / 3.0
        out: Array = white + flicker + walk
        return out


def _has_density(model: SensorModel) -> bool:
    try:
        model.white_noise_density_g_per_rthz()
    except ValueError:
        return model.noise_density_g_per_rthz is not None
    return True


def resolve_sensor(sensor: SensorModel | str | Path, rate_hz: float) -> SensorModel:
    """A sensor model from an object, a ``.toml`` model file or a catalog part's name.

    A catalog part is taken at the bandwidth ``rate_hz / 2`` (a digital part's output
    filter at that output data rate), clipped into what the part offers; a model file is
    used as written.
    """
    if isinstance(sensor, SensorModel):
        return sensor
    from ..sensor import load_sensor

    p = Path(sensor)
    if str(sensor).lower().endswith(".toml") or p.is_file():
        return load_sensor(p)
    return load_sensor(str(sensor), bandwidth_hz=rate_hz / 2.0)


def _slow(noise: WindowNoise) -> bool:
    return bool(np.any(noise.bias_instability_g > 0) or np.any(noise.random_walk_g_per_rts > 0))
