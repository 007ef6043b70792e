"""Noise and drift of a real sensor from a static recording: :func:`characterize`, the
public entry, and its result :class:`Characterization` (three axes of fitted terms, with a
versioned JSON form).

The pieces live beside it, one concept a module: the fit of one axis's Allan deviation
(:mod:`inclino.noise.fit`, whose docstring states the model and the fit), the static
segments of a recording (:mod:`inclino.noise.segments`), the sensor model the terms give
(:mod:`inclino.noise.model`) and the averaging they call for (:mod:`inclino.noise.averaging`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..io.jsonio import whole_count
from .allan import TauSpec, overlapping_adev
from .fit import (
    AXES,
    TERM_NAMES,
    AxisCharacterization,
    TermEstimate,
    filter_onset_tau_s,
    fit_noise_terms,
    fit_temperature,
)

__all__ = [
    "CHARACTERIZATION_FORMAT",
    "CHARACTERIZATION_FORMAT_VERSION",
    "MIN_TEMPERATURE_SPAN_C",
    "Characterization",
    "characterize",
]

#: Identifies a characterisation's JSON (``Characterization.to_dict``), and its version.
CHARACTERIZATION_FORMAT: str = "inclino-characterization"
CHARACTERIZATION_FORMAT_VERSION: int = 1
#: Temperature span (degC) below which no temperature sensitivity is fitted.
MIN_TEMPERATURE_SPAN_C: float = 1.0


@dataclass(frozen=True)
class Characterization:
    """Noise terms of the three axes of one static recording.

    Attributes
    ----------
    axes : tuple of AxisCharacterization
        x, y, z.
    rate_hz : float
        Sampling rate (Hz).
    segment_lengths : tuple of int
        Samples in each static segment pooled.
    confidence : float
        Probability of the terms' intervals.
    source : str
        Where the readings came from (file name, sections), for the record.
    """

    axes: tuple[AxisCharacterization, AxisCharacterization, AxisCharacterization]
    rate_hz: float
    segment_lengths: tuple[int, ...]
    confidence: float
    source: str = ""
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def duration_s(self) -> float:
        """Total static time (s)."""
        return float(sum(self.segment_lengths)) / self.rate_hz

    @property
    def longest_segment_s(self) -> float:
        """The longest segment (s): no averaging time beyond half of it is observed."""
        return float(max(self.segment_lengths)) / self.rate_hz

    def term(self, name: str) -> tuple[TermEstimate, TermEstimate, TermEstimate]:
        """One term on the three axes, e.g. ``term("noise_density")``."""
        if name not in TERM_NAMES:
            raise ValueError(f"unknown term {name!r}; use one of {TERM_NAMES}")
        x, y, z = (getattr(a, name) for a in self.axes)
        return (x, y, z)

    def to_sensor_model(self, base: Any = None, *, name: str | None = None) -> Any:
        """A :class:`inclino.sensor.SensorModel` with this recording's noise terms
        (:func:`inclino.noise.model.sensor_model_from_characterization`: resolved terms
        replace the base's, an unresolved one keeps the base's value or takes its upper
        bound)."""
        from .model import sensor_model_from_characterization

        return sensor_model_from_characterization(self, base, name=name)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "format": CHARACTERIZATION_FORMAT,
            "format_version": CHARACTERIZATION_FORMAT_VERSION,
            "rate_hz": self.rate_hz,
            "segment_lengths": list(self.segment_lengths),
            "duration_s": self.duration_s,
            "confidence": self.confidence,
            "source": self.source,
            "notes": list(self.notes),
            "axes": {a.axis: a.to_dict() for a in self.axes},
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Characterization:
        """Inverse of :meth:`to_dict` (e.g. ``characterization.json`` read back)."""
        if data.get("format") != CHARACTERIZATION_FORMAT:
            raise ValueError(
                f"not a characterisation (format = {CHARACTERIZATION_FORMAT!r} expected)"
            )
        if data.get("format_version") != CHARACTERIZATION_FORMAT_VERSION:
            raise ValueError(
                f"characterisation format_version {data.get('format_version')!r} "
                f"is not {CHARACTERIZATION_FORMAT_VERSION}"
            )
        x, y, z = (AxisCharacterization.from_dict(data["axes"][a]) for a in AXES)
        return cls(
            axes=(x, y, z),
            rate_hz=float(data["rate_hz"]),
            segment_lengths=tuple(
                whole_count(n, "segment_lengths") for n in data["segment_lengths"]
            ),
            confidence=float(data["confidence"]),
            source=str(data.get("source", "")),
            notes=tuple(str(n) for n in data.get("notes", ())),
        )


def _segments3(accel_g: ArrayLike | Sequence[ArrayLike]) -> list[NDArray[np.float64]]:
    if isinstance(accel_g, (list, tuple)):
        segs = [np.asarray(s, dtype=np.float64) for s in accel_g]
    else:
        segs = [np.asarray(accel_g, dtype=np.float64)]
    for s in segs:
        if s.ndim != 2 or s.shape[1] != 3:
            raise ValueError(f"readings must have shape (n, 3), got {s.shape}")
    return segs


def characterize(
    accel_g: ArrayLike | Sequence[ArrayLike],
    rate_hz: float,
    *,
    temperature_c: ArrayLike | Sequence[ArrayLike] | None = None,
    confidence: float = 0.95,
    taus: TauSpec = "decade",
    tau_range_s: tuple[float, float] | None = None,
    source: str = "",
) -> Characterization:
    """Characterise the noise of a static recording, axis by axis.

    Parameters
    ----------
    accel_g : array_like, shape (n, 3), or a sequence of such arrays
        Readings (g) at rest; a sequence is a set of static segments of one session.
    rate_hz : float
        Sampling rate (Hz).
    temperature_c : array_like, shape (n,), or a sequence matching the segments, or None
        Sensor temperature. When it spans at least MIN_TEMPERATURE_SPAN_C (1 degC), each
        axis's temperature sensitivity is fitted and removed before the Allan deviation.
    confidence : float
        Probability of each term's interval (default 0.95).
    taus : {"octave", "decade", "all"} or array_like
        Averaging times of the Allan deviation (default ten per decade).
    tau_range_s : (float, float) or None
        Averaging times used by the fit (default: from :func:`filter_onset_tau_s` to the
        longest).
    source : str
        Description kept in the result.

    Returns
    -------
    Characterization

    Examples
    --------
    >>> from inclino.noise.allan import simulate_noise
    >>> y = np.stack([simulate_noise(2**16, 100.0, noise_density_per_rthz=1e-4, rng=i)
    ...               for i in range(3)], axis=-1)
    >>> c = characterize(y, 100.0)
    >>> nd = c.axes[0].noise_density
    >>> nd.resolved, nd.lo < 1e-4 < nd.hi
    (True, True)
    """
    segs = _segments3(accel_g)
    temps: list[NDArray[np.float64]] | None = None
    if temperature_c is not None:
        if isinstance(temperature_c, (list, tuple)) and len(segs) > 1:
            temps = [np.asarray(x, dtype=np.float64).ravel() for x in temperature_c]
        else:
            temps = [np.asarray(temperature_c, dtype=np.float64).ravel()]
        if len(temps) != len(segs) or any(t.size != s.shape[0] for t, s in zip(temps, segs)):
            raise ValueError("temperature_c must match the readings sample for sample")
        all_t = np.concatenate(temps)
        if (
            not np.isfinite(all_t).all()
            or float(all_t.max() - all_t.min()) < MIN_TEMPERATURE_SPAN_C
        ):
            temps = None
    notes: list[str] = []
    if temperature_c is not None and temps is None:
        notes.append(
            f"temperature spans less than {MIN_TEMPERATURE_SPAN_C:g} degC: no temperature sensitivity fitted"
        )
    axes = []
    for i, axis in enumerate(AXES):
        ys = [s[:, i] for s in segs]
        tfit = None
        if temps is not None:
            tfit = fit_temperature(np.concatenate(ys), np.concatenate(temps))
            ys = [y - tfit.slope_g_per_c * (tc - tfit.reference_c) for y, tc in zip(ys, temps)]
        ad = overlapping_adev(ys, rate_hz, taus=taus, confidence=0.683)
        fit_range = tau_range_s if tau_range_s is not None else (filter_onset_tau_s(ad), math.inf)
        axes.append(
            fit_noise_terms(
                ad,
                confidence=confidence,
                tau_range_s=fit_range,
                axis=axis,
                mean_g=float(np.mean(np.concatenate(ys))),
                temperature=tfit,
            )
        )
    return Characterization(
        axes=(axes[0], axes[1], axes[2]),
        rate_hz=float(rate_hz),
        segment_lengths=tuple(int(s.shape[0]) for s in segs),
        confidence=confidence,
        source=source,
        notes=tuple(notes),
    )
