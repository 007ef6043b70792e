"""The noise part of a study: the Allan deviation of a simulated static record."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...noise.allan import AllanDeviation, overlapping_adev
from ...random import as_generator
from ..inputs import StudyInputs
from .sensor import LEVEL_G

__all__ = ["NOISE_RATE_HZ", "NOISE_SAMPLES", "NoiseStudy", "noise_part"]

#: The assumed sampling rate (Hz) and length of the simulated static record.
NOISE_RATE_HZ = 100.0
NOISE_SAMPLES = 2**15


@dataclass(frozen=True)
class NoiseStudy:
    """Allan deviation of each axis of a static record drawn from the test sensor.

    Attributes
    ----------
    rate_hz : float
        Sampling rate of the record (Hz).
    samples : int
    adev : tuple of AllanDeviation
        x, y, z.
    noise_std_g : float
        The model's white noise on x (1 sd of one reading, g), for the white-noise line
        sigma / sqrt(tau f_s).
    """

    rate_hz: float
    samples: int
    adev: tuple[AllanDeviation, ...]
    noise_std_g: float


def noise_part(inputs: StudyInputs) -> NoiseStudy:
    """Draw ``NOISE_SAMPLES`` readings at rest, level, from the test sensor (the first
    child of ``inputs.rng``) and take each axis's overlapping Allan deviation."""
    n = NOISE_SAMPLES
    gen = as_generator(inputs.rng).spawn(1)[0]
    a_true = np.broadcast_to(np.array(LEVEL_G), (n, 3))
    readings = inputs.test_sensor.sample(np.ascontiguousarray(a_true), gen)
    adevs = tuple(overlapping_adev(readings[:, i], NOISE_RATE_HZ) for i in range(3))
    sd = float(np.sqrt(np.asarray(inputs.test_sensor.noise_covariance(a_true[0]))[0, 0]))
    return NoiseStudy(rate_hz=NOISE_RATE_HZ, samples=n, adev=adevs, noise_std_g=sd)
