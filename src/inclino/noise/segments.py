"""The static parts of a recording that a noise characterisation may use: the calibration's
static detector (Tedaldi et al. 2014), with segments that are too short or that turn slowly
left out and counted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..calibration.static import detect_static, sliding_variance_magnitude
from ..errors import InputError

__all__ = [
    "MAX_STATIC_TURN_DEG",
    "MIN_STATIC_S",
    "MIN_STATIC_SAMPLES",
    "StaticSegments",
    "find_static_segments",
]

#: Shortest static segment used (s, and samples): shorter ones are dropped and counted.
MIN_STATIC_S: float = 2.0
MIN_STATIC_SAMPLES: int = 64
#: A segment whose mean direction turns by more than this (deg) between its first and its
#: last window moved (a slow turn can stay under the variance threshold): left out.
MAX_STATIC_TURN_DEG: float = 2.0
#: The initial period must be this still: its variance magnitude at most threshold_factor
#: times this quantile of the recording's sliding variance magnitude.
_QUIET_QUANTILE: float = 0.1


@dataclass(frozen=True)
class StaticSegments:
    """The static parts of a recording that :func:`characterize` may use.

    Attributes
    ----------
    starts, ends : tuple of int
        Sample index of each kept segment's first sample and one past its last.
    rate_hz : float
    n_short : int
        Static intervals dropped for being shorter than ``min_static_s``.
    n_turning : int
        Intervals dropped because their direction turned by more than MAX_STATIC_TURN_DEG.
    min_static_s : float
    """

    starts: tuple[int, ...]
    ends: tuple[int, ...]
    rate_hz: float
    n_short: int
    n_turning: int
    min_static_s: float

    def __len__(self) -> int:
        return len(self.starts)

    @property
    def durations_s(self) -> tuple[float, ...]:
        return tuple((e - s) / self.rate_hz for s, e in zip(self.starts, self.ends))

    def describe(self) -> str:
        """One line: how many static segments, how long, what was left out."""
        d = self.durations_s
        text = (
            f"{len(d)} static segment(s) of {min(d):.3g} to {max(d):.3g} s ({sum(d):.4g} s)"
            if d
            else "no static segment"
        )
        left = []
        if self.n_short:
            left.append(f"{self.n_short} shorter than {self.min_static_s:g} s")
        if self.n_turning:
            left.append(f"{self.n_turning} turning by more than {MAX_STATIC_TURN_DEG:g} deg")
        return text + (f"; left out: {', '.join(left)}" if left else "")

    def to_dict(self) -> dict[str, Any]:
        return {
            "starts": list(self.starts),
            "ends": list(self.ends),
            "durations_s": list(self.durations_s),
            "n_short": self.n_short,
            "n_turning": self.n_turning,
            "min_static_s": self.min_static_s,
        }


def find_static_segments(
    accel_g: ArrayLike,
    rate_hz: float,
    *,
    init_static_s: float = 2.0,
    window_s: float = 1.0,
    threshold_factor: float = 4.0,
    min_static_s: float = MIN_STATIC_S,
) -> StaticSegments:
    """The static segments of a recording, by the calibration's detector
    (:func:`inclino.calibration.static.detect_static`, Tedaldi et al. 2014).

    The variance magnitude in a sliding window of ``window_s`` is compared with
    ``threshold_factor`` times its value over the first ``init_static_s`` seconds. Then:

    - the initial period must itself be still: its variance magnitude at most
      ``threshold_factor`` times the 10th percentile of the sliding magnitude over the
      recording (else the threshold would count motion as rest);
    - a static interval whose mean direction turns by more than MAX_STATIC_TURN_DEG between
      its first and last window is left out (a slow, steady turn);
    - intervals shorter than ``min_static_s`` (or MIN_STATIC_SAMPLES) are left out.

    Parameters
    ----------
    accel_g : array_like, shape (N, 3), g
    rate_hz : float, Hz

    Returns
    -------
    StaticSegments
        Possibly empty: the caller says why (:meth:`StaticSegments.describe`).

    Raises
    ------
    InputError
        The initial period is not still, or is longer than the recording.
    """
    a = np.asarray(accel_g, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"readings must have shape (N, 3), got {a.shape}")
    if not (math.isfinite(min_static_s) and min_static_s > 0):
        raise InputError(f"the shortest static segment must be > 0 s, got {min_static_s}")
    st = detect_static(
        a,
        rate_hz=rate_hz,
        init_static_s=init_static_s,
        window_s=window_s,
        threshold_factor=threshold_factor,
        min_duration_s=min(0.5, min_static_s),
    )
    window = max(int(round(window_s * rate_hz)), 3)
    quiet = float(np.quantile(sliding_variance_magnitude(a, window), _QUIET_QUANTILE))
    if st.init_magnitude > threshold_factor * max(quiet, 1e-300):
        raise InputError(
            f"the first {init_static_s:g} s are not at rest (their variance is "
            f"{st.init_magnitude / max(quiet, 1e-300):.3g} times that of the recording's "
            "quietest tenth), so rest cannot be told from motion: start the recording at "
            "rest, change --init-static, or give --sections"
        )
    min_n = max(int(round(min_static_s * rate_hz)), MIN_STATIC_SAMPLES)
    starts, ends = [], []
    n_short = n_turning = 0
    cos_max = math.cos(math.radians(MAX_STATIC_TURN_DEG))
    for s0, e0 in zip(st.starts.tolist(), st.ends.tolist()):  # intervals, not samples
        w = min(window, e0 - s0)
        first, last = a[s0 : s0 + w].mean(axis=0), a[e0 - w : e0].mean(axis=0)
        den = float(np.linalg.norm(first) * np.linalg.norm(last))
        if den > 0 and float(first @ last) / den < cos_max:
            n_turning += 1
        elif e0 - s0 < min_n:
            n_short += 1
        else:
            starts.append(int(s0))
            ends.append(int(e0))
    return StaticSegments(
        tuple(starts), tuple(ends), float(rate_hz), n_short, n_turning, float(min_static_s)
    )
