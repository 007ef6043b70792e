"""Units and physical constants: the one place where a conversion factor is written.

Inside inclino, angles are radians and accelerations are in units of standard gravity
g_n unless a name says otherwise (``_deg``, ``_mps2``, ``_counts``, ``_ug_per_rthz``).
Conversions happen at the boundary (CLI, file readers, report) through these helpers.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "BIAS_INSTABILITY_FACTOR",
    "G_N_MPS2",
    "UG_PER_G",
    "MG_PER_G",
    "deg_to_rad",
    "rad_to_deg",
    "g_to_mps2",
    "mps2_to_g",
]

#: sqrt(2 ln 2 / pi) = 0.664: the Allan-deviation floor of flicker bias instability B is
#: 0.664 B (IEEE Std 952-1997, C.4). A unit convention between a datasheet's Allan floor and
#: the sensor model's B, written here once so that sensor and noise share it.
BIAS_INSTABILITY_FACTOR: float = math.sqrt(2.0 * math.log(2.0) / math.pi)

#: Standard gravity g_n (m/s^2), CGPM 1901 / ISO 80000-3.
G_N_MPS2: float = 9.80665
#: Micro-g per g.
UG_PER_G: float = 1e6
#: Milli-g per g.
MG_PER_G: float = 1e3

_DEG_PER_RAD = 180.0 / math.pi


def deg_to_rad(angle_deg: ArrayLike) -> NDArray[np.float64]:
    """Degrees to radians."""
    return np.asarray(angle_deg, dtype=np.float64) / _DEG_PER_RAD


def rad_to_deg(angle_rad: ArrayLike) -> NDArray[np.float64]:
    """Radians to degrees."""
    return np.asarray(angle_rad, dtype=np.float64) * _DEG_PER_RAD


def g_to_mps2(accel_g: ArrayLike) -> NDArray[np.float64]:
    """Acceleration in g_n to m/s^2."""
    return np.asarray(accel_g, dtype=np.float64) * G_N_MPS2


def mps2_to_g(accel_mps2: ArrayLike) -> NDArray[np.float64]:
    """Acceleration in m/s^2 to g_n."""
    return np.asarray(accel_mps2, dtype=np.float64) / G_N_MPS2
