"""What every estimator shares: its units (checked once) and the result it builds.

Each estimator starts with :func:`estimator_units` (the input unit checked, the output unit
and the local gravity resolved) and ends with :meth:`EstimatorUnits.result` (a
:class:`~inclino.calibration.result.CalibrationResult` in those units). A new estimator
copies that shape: units, then its own fit, then the result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .result import UNITS_IN, CalibrationResult, default_gravity, default_unit_out

__all__ = ["EstimatorUnits", "estimator_units"]


@dataclass(frozen=True)
class EstimatorUnits:
    """The units of one calibration: input unit, output unit and local gravity in it.

    Parameters
    ----------
    unit_in : {"g", "mps2", "counts"}
    unit_out : {"g", "mps2"}
    gravity_out : float, unit_out
    """

    unit_in: str
    unit_out: str
    gravity_out: float

    def result(
        self,
        method: str,
        *,
        bias: ArrayLike,
        matrix: ArrayLike,
        residual_rms: float,
        parameter_covariance: ArrayLike,
        n_samples: int,
        n_intervals: int,
        warnings: tuple[str, ...] = (),
        placement_tilt_deg: ArrayLike | None = None,
    ) -> CalibrationResult:
        """The frozen :class:`CalibrationResult` of ``method`` in these units."""
        return CalibrationResult(
            bias=np.asarray(bias, dtype=np.float64),
            matrix=np.asarray(matrix, dtype=np.float64),
            unit_in=self.unit_in,
            unit_out=self.unit_out,
            method=method,
            gravity_out=self.gravity_out,
            residual_rms=float(residual_rms),
            parameter_covariance=np.asarray(parameter_covariance, dtype=np.float64),
            n_samples=n_samples,
            n_intervals=n_intervals,
            warnings=warnings,
            placement_tilt_deg=(
                None
                if placement_tilt_deg is None
                else np.asarray(placement_tilt_deg, dtype=np.float64)
            ),
        )


def estimator_units(unit: str, unit_out: str | None, gravity_out: float | None) -> EstimatorUnits:
    """Check ``unit`` and resolve the output unit (default :func:`default_unit_out`) and the
    local gravity in it (default g_n, :func:`default_gravity`).

    Raises InputError for a unit that is not one of ``UNITS_IN``.
    """
    if unit not in UNITS_IN:
        raise InputError(f"unit must be one of {', '.join(UNITS_IN)}, got {unit!r}")
    u_out = unit_out or default_unit_out(unit)
    g = default_gravity(u_out) if gravity_out is None else float(gravity_out)
    return EstimatorUnits(unit_in=unit, unit_out=u_out, gravity_out=g)
