"""The sensor part of a study: the error models at rest, level, and the catalog part."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...sensor.catalog import PartSpec, load_catalog
from ...sensor.error_source import AccelErrorSource
from ...units import MG_PER_G
from ..inputs import StudyInputs

__all__ = ["ErrorAtRest", "SensorStudy", "error_at_rest", "is_noiseless", "sensor_study"]

#: The attitude "at rest, level": a = (0, 0, 1 g_n).
LEVEL_G = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class ErrorAtRest:
    """One axis of an error source at rest, level: mean error and noise (1 sd), mg."""

    axis: str
    mean_error_mg: float
    noise_std_mg: float


@dataclass(frozen=True)
class SensorStudy:
    """The error model of the paper's simulation and the experiment's sensor, at rest.

    Attributes
    ----------
    error_at_rest : tuple of ErrorAtRest
        The paper's-simulation error source, x, y, z.
    sensor_at_rest : tuple of ErrorAtRest or None
        The experiment's sensor (None: no sensor apart from the error model).
    sensor_notes : tuple of str
        How the sensor model was made (a SensorModel's notes; empty otherwise).
    part : PartSpec or None
        The catalog part, with its datasheet figures.
    """

    error_at_rest: tuple[ErrorAtRest, ...]
    sensor_at_rest: tuple[ErrorAtRest, ...] | None
    sensor_notes: tuple[str, ...]
    part: PartSpec | None


def error_at_rest(error: AccelErrorSource) -> tuple[ErrorAtRest, ...]:
    """Bias and noise of an error source at rest, level (what the paper's model sees):
    mean error = E[a_meas] - a, noise = sqrt(diag(Cov a_meas)), at a = (0, 0, 1 g), in mg."""
    a = np.array(LEVEL_G)
    mu = np.asarray(error.mean_reading(a), dtype=np.float64) - a
    cov = np.asarray(error.noise_covariance(a), dtype=np.float64).reshape(3, 3)
    sd = np.sqrt(np.diag(cov))
    return tuple(
        ErrorAtRest(ax, float(mu[i]) * MG_PER_G, float(sd[i]) * MG_PER_G)
        for i, ax in enumerate("xyz")
    )


def is_noiseless(sensor: AccelErrorSource) -> bool:
    """True when the sensor model has no noise at rest (e.g. a part without a noise figure)."""
    cov = np.asarray(sensor.noise_covariance(np.array(LEVEL_G)), dtype=np.float64)
    return not bool(np.any(np.diag(cov.reshape(3, 3)) > 0))


def sensor_study(inputs: StudyInputs) -> SensorStudy:
    """The sensor part of a study (see :class:`SensorStudy`)."""
    sensor = inputs.sensor
    notes: tuple[str, ...] = ()
    if sensor is not None:
        notes = tuple(str(n) for n in getattr(sensor, "notes", ()))
    return SensorStudy(
        error_at_rest=error_at_rest(inputs.error),
        sensor_at_rest=error_at_rest(sensor) if sensor is not None else None,
        sensor_notes=notes,
        part=load_catalog().get(inputs.part) if inputs.part is not None else None,
    )
