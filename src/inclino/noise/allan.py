"""Overlapping Allan deviation of a static recording, with chi-squared confidence intervals.

The estimator is NIST SP 1065 (Riley 2008) Eq. (11), written on the phase (the running
integral of the reading) so that every averaging time costs one vectorised pass:

.. math::

    \\sigma_y^2(m\\tau_0) = \\frac{1}{2 (m\\tau_0)^2 (N - 2m)}
    \\sum_{n=1}^{N-2m} (x_{n+2m} - 2 x_{n+m} + x_n)^2,
    \\qquad x_n = \\tau_0 \\sum_{k<n} y_k

with ``N = len(y) + 1`` phase points. Confidence intervals follow SP 1065 Eq. (45):
``sigma^2 * edf / chi2(1 - p/2, edf) <= sigma_true^2 <= sigma^2 * edf / chi2(p/2, edf)``,
with the equivalent degrees of freedom of SP 1065 Table 5 (Howe, Allan, Barnes 1981) for
the power-law noise type that dominates at each averaging time.

Why not allantools
------------------
allantools (LGPL-3.0-or-later) computes the same ``oadev``, and it is the reference our
tests compare against (values recorded in ``tests/test_allan.py``). It is not a run-time
dependency because (1) its ``oadev`` error bars are ``adev / sqrt(n)``, not chi-squared
intervals, and its chi-squared helpers (``edf_simple``, ``confidence_interval``) are scalar
functions to be called per averaging time with a noise type that ``oadev`` does not choose;
(2) it declares pytest and numpydoc as run-time requirements; (3) it cannot pool the static
sections of one session, which is what a calibration recording offers. The estimator is
twenty lines of numpy; the ``edf`` formulas are the ones allantools's ``edf_simple``
implements, from the same table.

Noise types (accelerometer reading = "frequency" in time-and-frequency terms)
-----------------------------------------------------------------------------
``alpha`` is the exponent of the reading's power spectral density, S_y(f) ~ f**alpha:
``0`` white noise (velocity random walk, slope -1/2), ``-1`` flicker (bias instability,
flat), ``-2`` random walk of the reading (for an accelerometer, acceleration random walk;
slope +1/2); ``2`` and ``1`` (white and flicker phase noise) are accepted for completeness.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..io.jsonio import whole_count
from ..random import RngLike, as_generator

__all__ = [
    "ONE_SIGMA",
    "NOISE_ALPHAS",
    "AllanDeviation",
    "averaging_factors",
    "chi2_interval",
    "edf_oadev",
    "overlapping_adev",
    "simulate_noise",
]


#: Probability inside +-1 standard deviation of a normal law, erf(1/sqrt 2) (Stable32's default).
ONE_SIGMA: float = math.erf(1.0 / math.sqrt(2.0))

#: Power-law exponents accepted as noise types (S_y ~ f**alpha), SP 1065 Table 5.
NOISE_ALPHAS: tuple[int, ...] = (2, 1, 0, -1, -2)

TauSpec = Literal["octave", "decade", "all"] | ArrayLike


def averaging_factors(
    n_samples: int, taus: TauSpec = "octave", *, rate_hz: float = 1.0
) -> NDArray[np.int64]:
    """Averaging factors m (tau = m / rate_hz) usable on ``n_samples`` readings.

    Parameters
    ----------
    n_samples : int
        Number of readings of the longest segment.
    taus : {"octave", "decade", "all"} or array_like
        ``"octave"``: m = 1, 2, 4, ...; ``"decade"``: ten per decade (1, 2, 3, 4, 5, 6, 8,
        10, 12, 15, ...), ``"all"``: every m; an array: averaging times in seconds, rounded
        to the nearest whole m.
    rate_hz : float
        Sampling rate (Hz), used only to convert an array of taus.

    Returns
    -------
    ndarray of int, shape (K,)
        Unique, increasing factors with ``1 <= m <= n_samples // 2`` (at least one second
        difference per factor; SP 1065 Eq. 11 with N = n_samples + 1 phase points).
    """
    m_max = n_samples // 2
    if m_max < 1:
        return np.zeros(0, dtype=np.int64)
    if isinstance(taus, str):
        if taus == "octave":
            m = 2 ** np.arange(int(math.floor(math.log2(m_max))) + 1)
        elif taus == "decade":
            grid = np.logspace(0.0, math.log10(m_max), int(10 * math.log10(m_max)) + 2)
            m = np.round(grid)
        elif taus == "all":
            m = np.arange(1, m_max + 1)
        else:
            raise ValueError(f"taus must be 'octave', 'decade', 'all' or an array, not {taus!r}")
    else:
        m = np.round(np.asarray(taus, dtype=np.float64).ravel() * rate_hz)
    m_int = np.unique(np.asarray(m, dtype=np.int64))
    return m_int[(m_int >= 1) & (m_int <= m_max)]


def edf_oadev(n_phase: ArrayLike, m: ArrayLike, alpha: ArrayLike) -> NDArray[np.float64]:
    """Equivalent degrees of freedom of the overlapping Allan variance.

    NIST SP 1065 Table 5 (Howe, Allan, Barnes 1981), as in allantools ``edf_simple``:

    - alpha = 2 (white PM): (N + 1)(N - 2m) / (2 (N - m))
    - alpha = 1 (flicker PM): exp(sqrt(ln((N - 1) / 2m) ln((2m + 1)(N - 1) / 4)))
    - alpha = 0 (white FM): (3(N - 1)/(2m) - 2(N - 2)/N) 4m^2 / (4m^2 + 5)
    - alpha = -1 (flicker FM): 2(N - 2)^2 / (2.3 N - 4.9) for m = 1, 5 N^2 / (4m (N + 3m)) else
    - alpha = -2 (random-walk FM): (N - 2)/(m (N - 3)^2) ((N - 1)^2 - 3m(N - 1) + 4m^2)

    Parameters
    ----------
    n_phase : array_like of int
        Number of phase points N (readings + 1) of the segment.
    m : array_like of int
        Averaging factor.
    alpha : array_like of int
        Noise type, one of :data:`NOISE_ALPHAS`; broadcast with ``m``.

    Returns
    -------
    ndarray
        The edf, broadcast shape of the inputs; 0 where ``N - 2m < 1`` (no second
        difference), otherwise at least 1.

    Notes
    -----
    SP 1065 prints the flicker-FM m = 1 case as 2(N-2)/(2.3N-4.9) in some editions and
    2(N-2)^2/(2.3N-4.9) in others; the latter (Howe et al. 1981) is used, since the former
    gives edf < 1 for every N. allantools uses the former: the test that compares with it
    says so.
    """
    big_n = np.asarray(n_phase, dtype=np.float64)
    mm = np.asarray(m, dtype=np.float64)
    a = np.asarray(alpha)
    if not np.isin(a, NOISE_ALPHAS).all():
        raise ValueError(f"noise alpha must be one of {NOISE_ALPHAS}, got {np.unique(a)}")
    big_n, mm, a = np.broadcast_arrays(big_n, mm, a)
    valid = big_n - 2.0 * mm >= 1.0
    n = np.where(valid, big_n, 4.0 * mm + 4.0)  # placeholder keeps the formulas finite
    with np.errstate(divide="ignore", invalid="ignore"):
        wpm = (n + 1.0) * (n - 2.0 * mm) / (2.0 * (n - mm))
        fpm = np.exp(
            np.sqrt(
                np.log(np.maximum((n - 1.0) / (2.0 * mm), 1.0))
                * np.log(np.maximum((2.0 * mm + 1.0) * (n - 1.0) / 4.0, 1.0))
            )
        )
        wfm = (3.0 * (n - 1.0) / (2.0 * mm) - 2.0 * (n - 2.0) / n) * (
            4.0 * mm**2 / (4.0 * mm**2 + 5.0)
        )
        ffm = np.where(
            mm == 1.0,
            2.0 * (n - 2.0) ** 2 / (2.3 * n - 4.9),
            5.0 * n**2 / (4.0 * mm * (n + 3.0 * mm)),
        )
        rwfm = (
            (n - 2.0)
            / (mm * (n - 3.0) ** 2)
            * ((n - 1.0) ** 2 - 3.0 * mm * (n - 1.0) + 4.0 * mm**2)
        )
    edf = np.select([a == 2, a == 1, a == 0, a == -1], [wpm, fpm, wfm, ffm], rwfm)
    edf = np.where(np.isfinite(edf), np.maximum(edf, 1.0), 1.0)
    return np.where(valid, edf, 0.0)


def chi2_interval(
    dev: ArrayLike, edf: ArrayLike, confidence: float = ONE_SIGMA
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Two-sided chi-squared interval of a deviation estimated with ``edf`` degrees of freedom.

    SP 1065 Eq. (45): ``dev^2 edf / chi2_{1-p/2} <= sigma^2 <= dev^2 edf / chi2_{p/2}``,
    with ``p = 1 - confidence``.

    Parameters
    ----------
    dev : array_like
        Estimated deviations (any unit).
    edf : array_like
        Equivalent degrees of freedom, > 0.
    confidence : float
        Probability inside the interval, in (0, 1).

    Returns
    -------
    (lo, hi) : tuple of ndarray
        Bounds of the deviation, same unit and broadcast shape as ``dev``.
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    d = np.asarray(dev, dtype=np.float64)
    nu = np.asarray(edf, dtype=np.float64)
    from scipy import stats  # here: scipy.stats takes 0.5 s to import

    tail = 0.5 * (1.0 - confidence)
    chi_lo = stats.chi2.ppf(tail, nu)
    chi_hi = stats.chi2.ppf(1.0 - tail, nu)
    return d * np.sqrt(nu / chi_hi), d * np.sqrt(nu / chi_lo)


@dataclass(frozen=True)
class AllanDeviation:
    """Overlapping Allan deviation of one axis, with its confidence interval.

    Attributes
    ----------
    tau_s : ndarray, shape (K,)
        Averaging times (s).
    adev : ndarray, shape (K,)
        Overlapping Allan deviation, in the unit of the readings.
    adev_lo, adev_hi : ndarray, shape (K,)
        Bounds of the chi-squared interval at probability ``confidence``.
    m : ndarray of int, shape (K,)
        Averaging factors (tau = m / rate_hz).
    n_terms : ndarray of int, shape (K,)
        Second differences summed (all segments together).
    edf : ndarray, shape (K,)
        Equivalent degrees of freedom (summed over independent segments).
    alpha : ndarray of int, shape (K,)
        Noise type assumed at each tau for ``edf`` (S_y ~ f**alpha).
    rate_hz : float
        Sampling rate (Hz).
    segment_lengths : tuple of int
        Readings in each pooled segment.
    confidence : float
        Probability inside ``[adev_lo, adev_hi]``.
    """

    tau_s: NDArray[np.float64]
    adev: NDArray[np.float64]
    adev_lo: NDArray[np.float64]
    adev_hi: NDArray[np.float64]
    m: NDArray[np.int64]
    n_terms: NDArray[np.int64]
    edf: NDArray[np.float64]
    alpha: NDArray[np.int64]
    rate_hz: float
    segment_lengths: tuple[int, ...]
    confidence: float

    @property
    def avar(self) -> NDArray[np.float64]:
        """Allan variance, shape (K,), in the unit of the readings squared."""
        return self.adev**2

    @property
    def duration_s(self) -> float:
        """Total recorded time (s) over all segments."""
        return float(sum(self.segment_lengths)) / self.rate_hz

    def with_noise(self, alpha: ArrayLike, confidence: float | None = None) -> AllanDeviation:
        """The same estimate with the edf and interval recomputed for noise type ``alpha``.

        Parameters
        ----------
        alpha : int or array_like of int, shape (K,)
            Noise type per tau (see :func:`edf_oadev`).
        confidence : float, optional
            New probability of the interval; default: unchanged.
        """
        conf = self.confidence if confidence is None else confidence
        a = np.broadcast_to(np.asarray(alpha, dtype=np.int64), self.m.shape).copy()
        edf = _pooled_edf(self.segment_lengths, self.m, a)
        lo, hi = chi2_interval(self.adev, edf, conf)
        return replace(self, edf=edf, alpha=a, adev_lo=lo, adev_hi=hi, confidence=conf)

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready dict (lists of floats)."""
        return {
            "tau_s": self.tau_s.tolist(),
            "adev": self.adev.tolist(),
            "adev_lo": self.adev_lo.tolist(),
            "adev_hi": self.adev_hi.tolist(),
            "m": self.m.tolist(),
            "n_terms": self.n_terms.tolist(),
            "edf": self.edf.tolist(),
            "alpha": self.alpha.tolist(),
            "rate_hz": self.rate_hz,
            "segment_lengths": list(self.segment_lengths),
            "confidence": self.confidence,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> AllanDeviation:
        """Inverse of :meth:`to_dict`."""

        def f64(key: str) -> NDArray[np.float64]:
            return np.asarray(data[key], dtype=np.float64)

        def i64(key: str) -> NDArray[np.int64]:
            return np.asarray(data[key], dtype=np.int64)

        return cls(
            tau_s=f64("tau_s"),
            adev=f64("adev"),
            adev_lo=f64("adev_lo"),
            adev_hi=f64("adev_hi"),
            m=i64("m"),
            n_terms=i64("n_terms"),
            edf=f64("edf"),
            alpha=i64("alpha"),
            rate_hz=float(data["rate_hz"]),
            segment_lengths=tuple(
                whole_count(n, "segment_lengths") for n in data["segment_lengths"]
            ),
            confidence=float(data["confidence"]),
        )


def _pooled_edf(
    lengths: Sequence[int], m: NDArray[np.int64], alpha: NDArray[np.int64]
) -> NDArray[np.float64]:
    """Sum of the per-segment edf (independent segments); shape of ``m``."""
    total = np.zeros(m.shape, dtype=np.float64)
    for n in lengths:
        total += edf_oadev(n + 1, m, alpha)
    return total


def _as_segments(readings: ArrayLike | Sequence[ArrayLike]) -> list[NDArray[np.float64]]:
    """One array per segment: an array or a flat list is one segment, a list of arrays many."""
    if isinstance(readings, (list, tuple)) and readings and all(np.ndim(r) == 1 for r in readings):
        return [np.asarray(r, dtype=np.float64) for r in readings]
    return [np.asarray(readings, dtype=np.float64)]


def overlapping_adev(
    readings: ArrayLike | Sequence[ArrayLike],
    rate_hz: float,
    *,
    taus: TauSpec = "octave",
    alpha: ArrayLike = 0,
    confidence: float = ONE_SIGMA,
) -> AllanDeviation:
    """Overlapping Allan deviation of readings taken at a fixed rate (SP 1065 Eq. 11).

    Parameters
    ----------
    readings : array_like, shape (n,), or a sequence of such arrays
        Readings of one axis in any unit (the result is in the same unit). A sequence is
        a set of independent segments of the same sensor (e.g. the static sections of a
        calibration session): their second differences are pooled, never taken across a
        gap, and their edf add.
    rate_hz : float
        Sampling rate (Hz); tau_0 = 1 / rate_hz.
    taus : {"octave", "decade", "all"} or array_like
        Averaging times, see :func:`averaging_factors` (limited by the longest segment).
    alpha : int or array_like of int
        Noise type used for the edf (S_y ~ f**alpha): 0 white noise by default; one per
        tau once known (e.g. from a fit, see :meth:`AllanDeviation.with_noise`).
    confidence : float
        Probability inside the returned interval (default one sigma, 0.683).

    Returns
    -------
    AllanDeviation

    Notes
    -----
    Each segment's mean is removed before integration: the Allan variance does not see a
    constant, and the running sum then stays small, so float64 keeps its precision on
    records of millions of samples. The loop runs over averaging times (tens), never over
    samples.

    Examples
    --------
    >>> import numpy as np
    >>> y = np.random.default_rng(1).normal(0.0, 1e-3, 100_000)  # white, 1 mg per sample
    >>> ad = overlapping_adev(y, 100.0)
    >>> round(float(ad.adev[0] * 1e3), 2)  # tau = 10 ms: sigma / sqrt(1)
    1.0
    """
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValueError(f"rate_hz must be a positive number, got {rate_hz}")
    segments = _as_segments(readings)
    for s in segments:
        if s.ndim != 1:
            raise ValueError(f"readings must be 1-D per segment, got shape {s.shape}")
        if not np.isfinite(s).all():
            raise ValueError("readings contain NaN or infinite values")
    lengths = tuple(int(s.size) for s in segments)
    m = averaging_factors(max(lengths, default=0), taus, rate_hz=rate_hz)
    if m.size == 0:
        raise ValueError(
            f"need at least 2 readings for an Allan deviation, got {max(lengths, default=0)}"
        )
    tau0 = 1.0 / rate_hz
    sum_sq = np.zeros(m.size, dtype=np.float64)
    n_terms = np.zeros(m.size, dtype=np.int64)
    for s in segments:
        x = np.concatenate(([0.0], np.cumsum(s - s.mean()))) * tau0  # phase, N = n + 1 points
        buf = np.empty(x.size)  # one buffer: no temporaries (each a fresh mmap) per tau
        for k, mk in enumerate(m.tolist()):  # Python ints: numpy-integer slicing is slow
            n_d = x.size - 2 * mk
            if n_d < 1:
                break
            d = buf[:n_d]
            np.multiply(x[mk:-mk], -2.0, out=d)
            d += x[2 * mk :]
            d += x[:n_d]
            sum_sq[k] += float(np.dot(d, d))  # np.dot: BLAS; 1-D matmul is ~40x slower here
            n_terms[k] += n_d
    tau = m.astype(np.float64) * tau0
    avar = sum_sq / (2.0 * tau**2 * n_terms)
    adev = np.sqrt(avar)
    a = np.broadcast_to(np.asarray(alpha, dtype=np.int64), m.shape).copy()
    edf = _pooled_edf(lengths, m, a)
    lo, hi = chi2_interval(adev, edf, confidence)
    return AllanDeviation(
        tau_s=tau,
        adev=adev,
        adev_lo=lo,
        adev_hi=hi,
        m=m,
        n_terms=n_terms,
        edf=edf,
        alpha=a,
        rate_hz=float(rate_hz),
        segment_lengths=lengths,
        confidence=float(confidence),
    )


def simulate_noise(
    n_samples: int,
    rate_hz: float,
    *,
    noise_density_per_rthz: float = 0.0,
    bias_instability: float = 0.0,
    random_walk_per_rts: float = 0.0,
    rng: RngLike = None,
) -> NDArray[np.float64]:
    """Readings of a static sensor with white noise, flicker (bias instability) and random walk.

    The three terms are those of IEEE Std 952-1997 Annex C, with the one-sided noise
    density of datasheets, so that the Allan variance of the result is

    .. math:: \\sigma^2(\\tau) = \\frac{ND^2}{2\\tau} + \\frac{2\\ln 2}{\\pi} B^2
              + \\frac{K^2 \\tau}{3}.

    - white: S_y(f) = ND^2 (one-sided), i.e. per-sample std ND sqrt(rate_hz / 2);
    - flicker: S_y(f) = B^2 / (pi f), synthesised by spectral shaping of white Gaussian
      noise (Kasdin 1995: X_k = W_k sqrt(S(f_k) / (2 tau_0)), zero mean); generated over four
      times the length and cut, so the result is not periodic; the Allan floor is
      sqrt(2 ln 2 / pi) B = 0.664 B for tau between a few samples and the record length;
    - random walk: the running sum of white steps of std K sqrt(tau_0) (exact in time).

    Parameters
    ----------
    n_samples : int
        Number of readings.
    rate_hz : float
        Sampling rate (Hz).
    noise_density_per_rthz : float
        ND, unit of the readings per sqrt(Hz), one-sided.
    bias_instability : float
        B, unit of the readings.
    random_walk_per_rts : float
        K, unit of the readings per sqrt(s).
    rng : RngLike
        Generator or seed.

    Returns
    -------
    ndarray, shape (n_samples,)
        Zero-mean readings (the unit of the coefficients).
    """
    if n_samples < 1:
        raise ValueError(f"n_samples must be >= 1, got {n_samples}")
    if min(noise_density_per_rthz, bias_instability, random_walk_per_rts) < 0.0:
        raise ValueError("noise coefficients must be >= 0")
    gen = as_generator(rng)
    tau0 = 1.0 / rate_hz
    y = gen.normal(0.0, noise_density_per_rthz * math.sqrt(rate_hz / 2.0), n_samples)
    if bias_instability > 0.0:
        n_long = 4 * n_samples
        spectrum = np.fft.rfft(gen.standard_normal(n_long))
        f = np.fft.rfftfreq(n_long, d=tau0)
        shape = np.zeros_like(f)
        shape[1:] = np.sqrt(bias_instability**2 / (math.pi * f[1:]) / (2.0 * tau0))
        y += np.fft.irfft(spectrum * shape, n_long)[:n_samples]
    if random_walk_per_rts > 0.0:
        y += np.cumsum(gen.normal(0.0, random_walk_per_rts * math.sqrt(tau0), n_samples))
    return y
