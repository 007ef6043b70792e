"""Noise and drift of a real sensor from a static recording, and the averaging it calls for.

Model (IEEE Std 952-1997 Annex C, with the datasheets' one-sided noise density ND):

.. math::

    \\sigma^2(\\tau) = \\underbrace{\\frac{ND^2}{2\\tau}}_{\\text{white, slope }-1/2}
    + \\underbrace{\\left(0.664\\,B\\right)^2}_{\\text{bias instability, flat}}
    + \\underbrace{\\frac{K^2\\tau}{3}}_{\\text{random walk, slope }+1/2},
    \\qquad 0.664 = \\sqrt{2\\ln 2/\\pi}.

ND is in g/sqrt(Hz) (one-sided: a white reading of ENBW has std ND sqrt(ENBW); the IEEE
"velocity random walk" N = sigma(1 s) is ND / sqrt 2), B in g, K in g/sqrt(s). This is the
convention of :meth:`inclino.sensor.SensorModel.allan_deviation_g`, so the fitted terms go
into a sensor model unchanged.

Fit (per axis)
--------------
1. The overlapping Allan deviation (:func:`inclino.noise.allan.overlapping_adev`), pooled over
   the static segments.
2. A weighted non-negative least-squares fit of the three-term Allan variance, each point
   weighted by its chi-squared variance 2 sigma^4 / edf, the edf taken for the noise type
   that dominates there in the previous iteration (white, flicker or random walk).
3. Each term is then *read* where the data say most about it: among the taus where it is
   at least half of the model and the estimate has at least 2 degrees of freedom (the last
   one or two taus of a record have about one: plotted, never read), the tau where the
   interval of (avar - other two terms) / shape expected from the model is narrowest (the
   model, not the noisy estimate, chooses, so no lucky point is selected). Its value is
   the Allan variance there minus the other two terms of the fit, divided by the term's
   shape: for white noise at a short tau this is the -1/2 line; for bias instability at
   the flat minimum it is sigma_min / 0.664 less the white and random-walk parts; for
   random walk the +1/2 line. The chi-squared interval of that one estimate (SP 1065
   Eq. 45) is the term's confidence interval.
4. A term is *resolved* when such a tau exists and the interval excludes zero. Otherwise
   the recording cannot tell it: its value is the fit's (possibly 0) and only an upper
   bound is given, sigma_hi^2(tau) / shape(tau) at the tau where that bound is expected
   tightest, the other terms not subtracted (conservative).

The intervals treat the other two terms as known; they are right when the term read
dominates where it is read (checked by the tests' coverage simulation).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..calibration.static import detect_static, sliding_variance_magnitude
from ..errors import InputError
from ..io.jsonio import whole_count
from ..tilt import PitchFormula, RollFormula, gravity_body, pitch_derivatives, roll_derivatives
from .allan import AllanDeviation, TauSpec, chi2_interval, overlapping_adev

__all__ = [
    "AXES",
    "BIAS_INSTABILITY_FACTOR",
    "TERM_NAMES",
    "AllanModel",
    "AveragingCurve",
    "AveragingTarget",
    "AxisCharacterization",
    "Characterization",
    "TemperatureFit",
    "TermEstimate",
    "averaging_curve",
    "averaging_time_for",
    "characterize",
    "fit_noise_terms",
    "fit_temperature",
    "filter_onset_tau_s",
    "find_static_segments",
    "MAX_STATIC_TURN_DEG",
    "MIN_STATIC_S",
    "MIN_STATIC_SAMPLES",
    "StaticSegments",
]

#: sqrt(2 ln 2 / pi): the Allan floor of flicker bias instability B is 0.664 B (IEEE 952 C.4).
BIAS_INSTABILITY_FACTOR: float = math.sqrt(2.0 * math.log(2.0) / math.pi)
AXES: tuple[str, str, str] = ("x", "y", "z")
#: The terms in model order: white (slope -1/2), flicker (flat), random walk (slope +1/2).
TERM_NAMES: tuple[str, str, str] = ("noise_density", "bias_instability", "random_walk")
_ALPHA_OF_TERM = np.array([0, -1, -2])
#: Share of the Allan variance a term must have where it is read to count as resolved.
RESOLVED_SHARE: float = 0.5
#: A term is never read where the Allan variance has fewer degrees of freedom than this.
MIN_READ_EDF: float = 2.0
#: Identifies a characterisation's JSON (``Characterization.to_dict``), and its version.
CHARACTERIZATION_FORMAT: str = "inclino-characterization"
CHARACTERIZATION_FORMAT_VERSION: int = 1
#: Temperature span (degC) below which no temperature sensitivity is fitted.
MIN_TEMPERATURE_SPAN_C: float = 1.0


def _basis(tau_s: NDArray[np.float64]) -> NDArray[np.float64]:
    """Shapes of the three Allan-variance terms, shape (K, 3): 1/(2 tau), 0.664^2, tau/3.

    The coefficients against this basis are ND^2, B^2 and K^2.
    """
    t = np.asarray(tau_s, dtype=np.float64)
    return np.stack([0.5 / t, np.full_like(t, BIAS_INSTABILITY_FACTOR**2), t / 3.0], axis=-1)


@dataclass(frozen=True)
class TermEstimate:
    """One noise term of one axis, with its confidence interval.

    Attributes
    ----------
    name : str
        ``"noise_density"`` (g/sqrt(Hz), one-sided), ``"bias_instability"`` (g) or
        ``"random_walk"`` (g/sqrt(s)).
    value : float
        The estimate (the fit's value when not resolved; may then be 0).
    lo, hi : float
        Interval at probability ``confidence``; when not resolved, lo = 0 and hi is an
        upper bound.
    tau_s : float
        Where the term was read (s).
    share : float
        The term's part of the fitted Allan variance at ``tau_s``, in [0, 1].
    resolved : bool
        True when the recording determines the term (see the module docstring).
    confidence : float
        Probability of the interval.
    """

    name: str
    value: float
    lo: float
    hi: float
    tau_s: float
    share: float
    resolved: bool
    confidence: float

    def contains(self, x: float) -> bool:
        """True when ``x`` lies in [lo, hi]."""
        return self.lo <= x <= self.hi

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "value": self.value,
            "lo": self.lo,
            "hi": self.hi,
            "tau_s": self.tau_s,
            "share": self.share,
            "resolved": self.resolved,
            "confidence": self.confidence,
        }

    @classmethod
    def from_dict(cls, name: str, data: dict[str, Any]) -> TermEstimate:
        """Inverse of :meth:`to_dict`."""
        return cls(
            name,
            float(data["value"]),
            float(data["lo"]),
            float(data["hi"]),
            float(data["tau_s"]),
            float(data["share"]),
            bool(data["resolved"]),
            float(data["confidence"]),
        )


@dataclass(frozen=True)
class TemperatureFit:
    """Linear temperature sensitivity of one axis: reading = c0 + slope (T - T_ref).

    Attributes
    ----------
    slope_g_per_c : float
        Least-squares slope (g/degC).
    slope_se_g_per_c : float
        Its standard error assuming independent residuals (optimistic when the residual
        noise is correlated, e.g. by flicker).
    reference_c : float
        Mean temperature of the recording (degC).
    span_c : float
        Max - min temperature (degC).
    """

    slope_g_per_c: float
    slope_se_g_per_c: float
    reference_c: float
    span_c: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "slope_g_per_c": self.slope_g_per_c,
            "slope_se_g_per_c": self.slope_se_g_per_c,
            "reference_c": self.reference_c,
            "span_c": self.span_c,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TemperatureFit:
        """Inverse of :meth:`to_dict`."""
        return cls(
            float(data["slope_g_per_c"]),
            float(data["slope_se_g_per_c"]),
            float(data["reference_c"]),
            float(data["span_c"]),
        )


@dataclass(frozen=True)
class AxisCharacterization:
    """Allan deviation and fitted noise terms of one axis.

    Attributes
    ----------
    axis : str
        ``"x"``, ``"y"`` or ``"z"``.
    adev : AllanDeviation
        In g; its interval uses, at each tau, the noise type the fit finds dominant there.
    noise_density : TermEstimate
        ND, g/sqrt(Hz), one-sided.
    bias_instability : TermEstimate
        B, g (Allan floor 0.664 B).
    random_walk : TermEstimate
        K, g/sqrt(s).
    fit_coefficients : ndarray, shape (3,)
        The least-squares ND^2, B^2, K^2 (step 2 of the module docstring).
    fit_tau_range_s : tuple of float
        Range of tau used by the fit (s).
    adev_min_g, tau_at_min_s : float
        The classic reading: the curve's minimum (g) and where it is (s);
        adev_min_g / 0.664 is the textbook bias instability.
    sample_std_g : float
        sigma at one sample, the Allan deviation at tau_0 (g).
    mean_g : float
        Mean reading (g), for information (a static recording cannot separate bias from
        attitude).
    temperature : TemperatureFit or None
        Present when the temperature varied; the Allan deviation is then computed on the
        readings with the linear temperature effect removed.
    """

    axis: str
    adev: AllanDeviation
    noise_density: TermEstimate
    bias_instability: TermEstimate
    random_walk: TermEstimate
    fit_coefficients: NDArray[np.float64]
    fit_tau_range_s: tuple[float, float]
    adev_min_g: float
    tau_at_min_s: float
    sample_std_g: float
    mean_g: float
    temperature: TemperatureFit | None = None

    @property
    def terms(self) -> tuple[TermEstimate, TermEstimate, TermEstimate]:
        """The three terms in model order."""
        return (self.noise_density, self.bias_instability, self.random_walk)

    def coefficients(
        self, *, unresolved: Literal["estimate", "bound"] = "estimate"
    ) -> NDArray[np.float64]:
        """(ND, B, K) as reported, or with each unresolved term at its upper bound."""
        return np.array(
            [t.value if (t.resolved or unresolved == "estimate") else t.hi for t in self.terms]
        )

    def model_adev_g(
        self, tau_s: ArrayLike, *, unresolved: Literal["estimate", "bound"] = "estimate"
    ) -> NDArray[np.float64]:
        """The fitted Allan deviation (g) at ``tau_s`` (s), from the reported terms."""
        c = self.coefficients(unresolved=unresolved)
        return np.sqrt(_basis(np.asarray(tau_s, dtype=np.float64)) @ (c**2))

    def term_adev_g(self, tau_s: ArrayLike) -> NDArray[np.float64]:
        """Each term's own Allan deviation line (g), shape (..., 3), for the figure."""
        c = self.coefficients()
        return np.sqrt(_basis(np.asarray(tau_s, dtype=np.float64)) * c**2)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (terms, classic readings, the Allan deviation itself)."""
        return {
            "axis": self.axis,
            "noise_density_g_per_rthz": self.noise_density.to_dict(),
            "bias_instability_g": self.bias_instability.to_dict(),
            "random_walk_g_per_rts": self.random_walk.to_dict(),
            "fit_coefficients": self.fit_coefficients.tolist(),
            "fit_tau_range_s": list(self.fit_tau_range_s),
            "adev_min_g": self.adev_min_g,
            "tau_at_min_s": self.tau_at_min_s,
            "sample_std_g": self.sample_std_g,
            "mean_g": self.mean_g,
            "temperature": None if self.temperature is None else self.temperature.to_dict(),
            "adev": self.adev.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> AxisCharacterization:
        """Inverse of :meth:`to_dict`."""
        temp = data.get("temperature")
        return cls(
            axis=str(data["axis"]),
            adev=AllanDeviation.from_dict(data["adev"]),
            noise_density=TermEstimate.from_dict("noise_density", data["noise_density_g_per_rthz"]),
            bias_instability=TermEstimate.from_dict("bias_instability", data["bias_instability_g"]),
            random_walk=TermEstimate.from_dict("random_walk", data["random_walk_g_per_rts"]),
            fit_coefficients=np.asarray(data["fit_coefficients"], dtype=np.float64),
            fit_tau_range_s=(float(data["fit_tau_range_s"][0]), float(data["fit_tau_range_s"][1])),
            adev_min_g=float(data["adev_min_g"]),
            tau_at_min_s=float(data["tau_at_min_s"]),
            sample_std_g=_num(data["sample_std_g"]),
            mean_g=float(data["mean_g"]),
            temperature=None if temp is None else TemperatureFit.from_dict(temp),
        )


def _num(x: Any) -> float:
    """A float from JSON, where null stands for a non-finite value."""
    return float("nan") if x is None else float(x)


def _dominant_alpha(coef: NDArray[np.float64], basis: NDArray[np.float64]) -> NDArray[np.int64]:
    parts = basis * coef
    return np.asarray(_ALPHA_OF_TERM[np.argmax(parts, axis=-1)], dtype=np.int64)


def _wnnls(
    basis: NDArray[np.float64], avar: NDArray[np.float64], sigma: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Non-negative least squares of avar ~ basis @ c with per-point std ``sigma``."""
    from scipy.optimize import nnls  # here: scipy is slow to import

    a = basis / sigma[:, None]
    scale = np.linalg.norm(a, axis=0)
    scale[scale == 0] = 1.0
    c, _ = nnls(a / scale, avar / sigma)
    return np.asarray(c / scale, dtype=np.float64)


def fit_noise_terms(
    adev: AllanDeviation,
    *,
    confidence: float = 0.95,
    tau_range_s: tuple[float, float] | None = None,
    axis: str = "x",
    mean_g: float = 0.0,
    temperature: TemperatureFit | None = None,
    iterations: int = 4,
) -> AxisCharacterization:
    """Fit white noise, bias instability and random walk to one axis's Allan deviation.

    Parameters
    ----------
    adev : AllanDeviation
        Of readings in g (see :func:`inclino.noise.allan.overlapping_adev`).
    confidence : float
        Probability of each term's interval.
    tau_range_s : (float, float) or None
        Only these averaging times (s) enter the fit (e.g. to leave out the shortest,
        shaped by the sensor's own filter); default all.
    axis, mean_g, temperature
        Carried into the result.
    iterations : int
        Reweighting passes of the least-squares fit.

    Returns
    -------
    AxisCharacterization
    """
    tau = adev.tau_s
    sel = adev.edf > 0
    if tau_range_s is not None:
        lo_t, hi_t = tau_range_s
        sel &= (tau >= lo_t * (1 - 1e-9)) & (tau <= hi_t * (1 + 1e-9))
    if np.count_nonzero(sel) < 3:
        raise InputError(
            f"axis {axis}: only {np.count_nonzero(sel)} averaging times to fit three noise "
            "terms; record longer or widen the tau range"
        )
    t = tau[sel]
    v = adev.avar[sel]
    if np.any(v <= 0.0):
        raise InputError(
            f"axis {axis}: the Allan deviation is exactly 0 at tau = "
            f"{float(t[np.argmax(v <= 0.0)]):g} s: the readings repeat exactly (a block copied "
            "again, or a quantisation step coarser than the noise), so their noise cannot be "
            "characterised; record the sensor itself, with its noise above one LSB"
        )
    basis = _basis(t)
    alpha_all = np.zeros(tau.shape, dtype=np.int64)
    model = np.maximum(v, np.finfo(float).tiny)
    coef = np.zeros(3)
    ad_fit = adev
    for _ in range(max(1, iterations)):
        ad_fit = adev.with_noise(alpha_all)
        edf = ad_fit.edf[sel]
        coef = _wnnls(basis, v, model * np.sqrt(2.0 / edf))
        model = np.maximum(basis @ coef, np.finfo(float).tiny)
        alpha_all = _dominant_alpha(coef, _basis(tau))
    ad_fit = adev.with_noise(alpha_all)
    edf = ad_fit.edf[sel]
    parts = basis * coef
    share = parts / model[:, None]
    avar_lo, avar_hi = (b**2 for b in chi2_interval(np.sqrt(v), edf, confidence))
    q_lo, q_hi = (b**2 for b in chi2_interval(np.ones_like(v), edf, confidence))

    terms = []
    for k, name in enumerate(TERM_NAMES):
        # Where the coefficient is best determined: the narrowest interval of
        # (avar - others) / shape expected from the model (not from the noisy estimate, so
        # the choice does not select a lucky point), among the taus where the term
        # dominates (if any) and that have >= MIN_READ_EDF degrees of freedom.
        usable = edf >= MIN_READ_EDF
        if not usable.any():
            usable = edf > 0
        dominant = usable & (share[:, k] >= RESOLVED_SHARE)
        if dominant.any():
            i = int(np.argmin(np.where(dominant, model * (q_hi - q_lo) / basis[:, k], np.inf)))
            others = model[i] - parts[i, k]
            value2 = (v[i] - others) / basis[i, k]
            lo2 = (avar_lo[i] - others) / basis[i, k]
            hi2 = (avar_hi[i] - others) / basis[i, k]
            if lo2 > 0.0:
                terms.append(
                    TermEstimate(
                        name,
                        math.sqrt(max(value2, 0.0)),
                        math.sqrt(lo2),
                        math.sqrt(hi2),
                        float(t[i]),
                        float(share[i, k]),
                        True,
                        confidence,
                    )
                )
                continue
        # Not resolved: an upper bound where it is expected tightest, without subtracting
        # the other terms (conservative).
        j = int(np.argmin(np.where(usable, model * q_hi / basis[:, k], np.inf)))
        est = TermEstimate(
            name,
            math.sqrt(coef[k]),
            0.0,
            math.sqrt(avar_hi[j] / basis[j, k]),
            float(t[j]),
            float(share[j, k]),
            False,
            confidence,
        )
        terms.append(est)
    i_min = int(np.argmin(adev.adev))
    return AxisCharacterization(
        axis=axis,
        adev=ad_fit,
        noise_density=terms[0],
        bias_instability=terms[1],
        random_walk=terms[2],
        fit_coefficients=coef,
        fit_tau_range_s=(float(t[0]), float(t[-1])),
        adev_min_g=float(adev.adev[i_min]),
        tau_at_min_s=float(tau[i_min]),
        sample_std_g=float(adev.adev[0]) if adev.m[0] == 1 else float("nan"),
        mean_g=mean_g,
        temperature=temperature,
    )


def filter_onset_tau_s(adev: AllanDeviation, *, slope: float = -0.4) -> float:
    """Shortest averaging time (s) above the sensor's own output filter, for the fit.

    A sensor whose bandwidth is below the Nyquist frequency gives correlated samples: at
    the shortest taus the Allan deviation falls more slowly than the white-noise slope
    -1/2 (a single pole of bandwidth f_c bends it below tau ~ 1 / (2 pi f_c)). Rule: if
    the first local slope d log sigma / d log tau is already <= ``slope``, the samples are
    white and the fit starts at tau_0; otherwise it starts at twice the first tau where
    the local slope reaches ``slope`` (one octave into the -1/2 region). When the slope
    never gets there (no white region at all), the fit starts at tau_0.
    """
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero deviation: log 0 = -inf
        local = np.diff(np.log(adev.adev)) / np.diff(np.log(adev.tau_s))
    local = np.where(np.isfinite(local), local, 0.0)  # no slope where the deviation is 0
    if local.size == 0 or local[0] <= slope:
        return float(adev.tau_s[0])
    steep = np.flatnonzero(local <= slope)
    if steep.size == 0:
        return float(adev.tau_s[0])
    return float(min(2.0 * adev.tau_s[steep[0]], adev.tau_s[-1]))


def fit_temperature(readings_g: ArrayLike, temperature_c: ArrayLike) -> TemperatureFit:
    """Least-squares slope of a reading against temperature.

    Parameters
    ----------
    readings_g : array_like, shape (n,)
        One axis (g).
    temperature_c : array_like, shape (n,)
        Sensor temperature (degC).

    Returns
    -------
    TemperatureFit
        slope = cov(y, T) / var(T); se = s_resid / sqrt(sum (T - mean T)^2).
    """
    y = np.asarray(readings_g, dtype=np.float64)
    temp = np.asarray(temperature_c, dtype=np.float64)
    dt = temp - temp.mean()
    sxx = float(dt @ dt)
    if sxx == 0.0:
        raise ValueError("temperature does not vary: no sensitivity can be fitted")
    slope = float(dt @ (y - y.mean())) / sxx
    resid = y - y.mean() - slope * dt
    dof = max(y.size - 2, 1)
    se = math.sqrt(float(resid @ resid) / dof / sxx)
    return TemperatureFit(slope, se, float(temp.mean()), float(temp.max() - temp.min()))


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
        """A :class:`inclino.sensor.SensorModel` with this recording's noise terms.

        Parameters
        ----------
        base : SensorModel or None
            A catalog part's model (datasheet terms: range, scale, misalignment, output
            word ...). Resolved terms replace its noise terms; a term the recording cannot
            tell keeps the part's value when the part has one, else takes the recording's
            upper bound (conservative). None: an otherwise ideal sensor.
        name : str or None
            The model's name (default: the base's, else "characterized").

        Returns
        -------
        SensorModel
            ``noise_density_g_per_rthz``, ``noise_rms_g`` (one sample, the Allan deviation
            at tau_0), ``bias_instability_g``, ``random_walk_g_per_rts``,
            ``bias_tc_g_per_c`` where the temperature varied, and ``notes`` saying where
            each came from. Without a base, ``bandwidth_hz`` is the effective one,
            (sigma_1 / ND)^2 / enbw_factor, so that the model's one-sample noise and its
            averaging agree with the recording.
        """
        from ..sensor.model import SensorModel

        model = base if base is not None else SensorModel(name=name or "characterized")
        notes = list(model.notes)
        changes: dict[str, Any] = {}
        fields_of = {
            "noise_density": "noise_density_g_per_rthz",
            "bias_instability": "bias_instability_g",
            "random_walk": "random_walk_g_per_rts",
        }
        for term_name, field_name in fields_of.items():
            values = np.zeros(3)
            part_values = getattr(model, field_name)
            how = []
            for i, est in enumerate(self.term(term_name)):
                if est.resolved:
                    values[i] = est.value
                    how.append(f"{AXES[i]} measured")
                elif part_values is not None and float(np.asarray(part_values)[i]) > 0.0:
                    values[i] = float(np.asarray(part_values)[i])
                    how.append(f"{AXES[i]} datasheet (recording cannot tell: <= {est.hi:.3g})")
                else:
                    values[i] = est.hi
                    how.append(f"{AXES[i]} upper bound (recording cannot tell)")
            changes[field_name] = values
            notes.append(f"{field_name}: " + ", ".join(how))
        sigma1 = np.array([a.sample_std_g for a in self.axes])
        if np.all(np.isfinite(sigma1)):
            changes["noise_rms_g"] = sigma1
            notes.append(f"noise_rms_g: Allan deviation at one sample ({1.0 / self.rate_hz:.4g} s)")
        if base is None or base.bandwidth_hz is None:
            nd = changes["noise_density_g_per_rthz"]
            if np.all(nd > 0) and np.all(np.isfinite(sigma1)):
                enbw = float(np.mean((sigma1 / nd) ** 2))
                changes["bandwidth_hz"] = enbw / model.enbw_factor
                notes.append(
                    "bandwidth_hz: effective, (sigma_1 / ND)^2 / enbw_factor, from the recording"
                )
        temps = [a.temperature for a in self.axes]
        if all(t is not None for t in temps):
            changes["bias_tc_g_per_c"] = np.array([t.slope_g_per_c for t in temps])  # type: ignore[union-attr]
            changes["reference_temperature_c"] = float(temps[0].reference_c)  # type: ignore[union-attr]
            notes.append(
                "bias_tc_g_per_c: least-squares slope over the recording's temperature span"
            )
        notes.append(
            f"noise terms from a static recording: {self.source or 'readings'}, "
            f"{self.duration_s:.4g} s in {len(self.segment_lengths)} segment(s) at {self.rate_hz:g} Hz"
        )
        if name is not None:
            changes["name"] = name
        changes["notes"] = tuple(notes)
        return model.at(**changes)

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


# --------------------------------------------------------------------------------------
# Averaging: tilt error against averaging time
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AllanModel:
    """Per-axis Allan variance sigma_i^2(tau) = ND_i^2 / (2 tau) + (0.664 B_i)^2 + K_i^2 tau / 3.

    Attributes
    ----------
    noise_density_g_per_rthz, bias_instability_g, random_walk_g_per_rts : ndarray, shape (3,)
        ND (one-sided), B, K per axis.
    """

    noise_density_g_per_rthz: NDArray[np.float64]
    bias_instability_g: NDArray[np.float64]
    random_walk_g_per_rts: NDArray[np.float64]

    @classmethod
    def from_characterization(
        cls, char: Characterization, *, unresolved: Literal["estimate", "bound"] = "bound"
    ) -> AllanModel:
        """From fitted terms; an unresolved term at its upper bound (default) or estimate."""
        c = np.array([a.coefficients(unresolved=unresolved) for a in char.axes])
        return cls(c[:, 0], c[:, 1], c[:, 2])

    @classmethod
    def from_sensor(cls, model: Any) -> AllanModel:
        """From a :class:`inclino.sensor.SensorModel` (its density, B and K)."""
        nd = model.noise_density_g_per_rthz
        if nd is None:
            nd = model._density()
        return cls(
            np.asarray(nd, dtype=np.float64),
            np.asarray(model.bias_instability_g, dtype=np.float64),
            np.asarray(model.random_walk_g_per_rts, dtype=np.float64),
        )

    @property
    def coefficients(self) -> NDArray[np.float64]:
        """Allan-variance coefficients, shape (3 axes, 3 terms): against 1/tau, 1, tau (g^2 s^-p)."""
        return np.stack(
            [
                self.noise_density_g_per_rthz**2 / 2.0,
                (BIAS_INSTABILITY_FACTOR * self.bias_instability_g) ** 2,
                self.random_walk_g_per_rts**2 / 3.0,
            ],
            axis=-1,
        )

    def adev_g(self, tau_s: ArrayLike) -> NDArray[np.float64]:
        """sigma_i(tau) (g), shape (..., 3)."""
        t = np.asarray(tau_s, dtype=np.float64)[..., None]
        c = self.coefficients
        return np.sqrt(c[:, 0] / t + c[:, 1] + c[:, 2] * t)


def _angle_coefficients(
    model: AllanModel,
    pitch_rad: float,
    roll_rad: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
) -> NDArray[np.float64]:
    """(A, B, C) of sigma_angle^2 = A / tau + B + C tau for pitch and roll, shape (2, 3).

    Linear propagation of independent axis noise: sigma_theta^2 = sum_i (d theta / d a_i)^2
    sigma_i^2 (the paper's Eqs 9-10 generalised to any attitude and formula).
    """
    a = gravity_body(pitch_rad, roll_rad)
    _, gp, _ = pitch_derivatives(a, formula=pitch_formula)
    _, gr, _ = roll_derivatives(a, formula=roll_formula)
    jac2 = np.stack([np.asarray(gp) ** 2, np.asarray(gr) ** 2])  # (2, 3) rad^2 / g^2
    return np.asarray(jac2 @ model.coefficients, dtype=np.float64)


@dataclass(frozen=True)
class AveragingCurve:
    """Random tilt error against averaging time at one attitude.

    Attributes
    ----------
    tau_s : ndarray, shape (K,)
        Averaging times (s).
    pitch_std_rad, roll_std_rad : ndarray, shape (K,)
        Standard deviation of the averaged pitch and roll (rad), i.e. the Allan deviation
        of the angle: the scatter of one tau-average about the next.
    pitch_rad, roll_rad : float
        The attitude.
    optimal_tau_s : ndarray, shape (2,)
        Averaging time minimising the pitch and the roll error, sqrt(A / C) (inf when the
        random walk is zero: the error then falls to the floor forever).
    best_std_rad : ndarray, shape (2,)
        The minimum: sqrt(B + 2 sqrt(A C)).
    floor_std_rad : ndarray, shape (2,)
        The bias-instability floor sqrt(B) no averaging goes below.
    """

    tau_s: NDArray[np.float64]
    pitch_std_rad: NDArray[np.float64]
    roll_std_rad: NDArray[np.float64]
    pitch_rad: float
    roll_rad: float
    optimal_tau_s: NDArray[np.float64]
    best_std_rad: NDArray[np.float64]
    floor_std_rad: NDArray[np.float64]


def averaging_curve(
    model: AllanModel,
    tau_s: ArrayLike,
    *,
    pitch_rad: float = 0.0,
    roll_rad: float = 0.0,
    pitch_formula: PitchFormula = "atan2",
    roll_formula: RollFormula = "atan2",
) -> AveragingCurve:
    """Pitch and roll error against averaging time, with the optimum.

    Parameters
    ----------
    model : AllanModel
        Per-axis noise terms.
    tau_s : array_like, shape (K,)
        Averaging times (s), > 0.
    pitch_rad, roll_rad : float
        Attitude (rad).
    pitch_formula, roll_formula
        Tilt formulas (see :func:`inclino.tilt.tilt`).

    Returns
    -------
    AveragingCurve

    Notes
    -----
    Only the random terms average; a constant bias does not, and is not in this curve.
    sigma_angle^2(tau) = A / tau + B + C tau, minimum at tau* = sqrt(A / C) where it is
    B + 2 sqrt(A C).
    """
    t = np.asarray(tau_s, dtype=np.float64).ravel()
    if np.any(~np.isfinite(t) | (t <= 0)):
        raise ValueError("averaging times must be finite and > 0 s")
    coef = _angle_coefficients(model, pitch_rad, roll_rad, pitch_formula, roll_formula)
    var = coef[:, 0:1] / t + coef[:, 1:2] + coef[:, 2:3] * t
    a, b, c = coef[:, 0], coef[:, 1], coef[:, 2]
    with np.errstate(divide="ignore", over="ignore"):
        tau_opt = np.where(c > 0, np.sqrt(a / np.where(c > 0, c, 1.0)), np.inf)
    best = np.sqrt(b + 2.0 * np.sqrt(a * c))
    return AveragingCurve(
        tau_s=t,
        pitch_std_rad=np.sqrt(var[0]),
        roll_std_rad=np.sqrt(var[1]),
        pitch_rad=float(pitch_rad),
        roll_rad=float(roll_rad),
        optimal_tau_s=tau_opt,
        best_std_rad=best,
        floor_std_rad=np.sqrt(b),
    )


@dataclass(frozen=True)
class AveragingTarget:
    """The averaging time that brings pitch and roll error to a target.

    Attributes
    ----------
    target_rad : float
        Target (rad) for k_sigma standard deviations.
    k_sigma : float
        The target is k_sigma * std.
    tau_s : ndarray, shape (2,)
        Shortest averaging time reaching the target for pitch and roll (s); nan where
        unreachable.
    reachable : ndarray of bool, shape (2,)
    best_rad : ndarray, shape (2,)
        The best achievable k_sigma * std (rad), at the optimal time.
    limit : tuple of str
        Per angle: ``"reached"``, ``"bias instability floor"`` (the floor itself is above
        the target) or ``"random walk"`` (the floor is below the target but the random
        walk turns the curve up before it gets there).
    """

    target_rad: float
    k_sigma: float
    tau_s: NDArray[np.float64]
    reachable: NDArray[np.bool_]
    best_rad: NDArray[np.float64]
    limit: tuple[str, str]

    @property
    def both_tau_s(self) -> float:
        """Averaging time meeting the target on pitch and roll at once (nan if not both)."""
        return float(np.max(self.tau_s)) if bool(np.all(self.reachable)) else float("nan")


def averaging_time_for(
    model: AllanModel,
    target_rad: float,
    *,
    k_sigma: float = 1.0,
    pitch_rad: float = 0.0,
    roll_rad: float = 0.0,
    pitch_formula: PitchFormula = "atan2",
    roll_formula: RollFormula = "atan2",
) -> AveragingTarget:
    """Shortest averaging time with k_sigma * std(angle) <= target, or why none exists.

    Solves C tau^2 + (B - s^2) tau + A = 0 with s = target / k_sigma (smallest positive
    root); no root when s^2 < B + 2 sqrt(A C).

    Parameters
    ----------
    model : AllanModel
    target_rad : float
        Target error (rad), > 0.
    k_sigma : float
        Coverage factor (1: one standard deviation).
    pitch_rad, roll_rad, pitch_formula, roll_formula
        As :func:`averaging_curve`.

    Returns
    -------
    AveragingTarget
    """
    if not (target_rad > 0 and math.isfinite(target_rad)):
        raise ValueError(f"target must be > 0, got {target_rad}")
    if not k_sigma > 0:
        raise ValueError(f"k_sigma must be > 0, got {k_sigma}")
    coef = _angle_coefficients(model, pitch_rad, roll_rad, pitch_formula, roll_formula)
    s2 = (target_rad / k_sigma) ** 2
    taus = np.full(2, np.nan)
    ok = np.zeros(2, dtype=bool)
    limit: list[str] = []
    for j in range(2):
        a, b, c = (float(x) for x in coef[j])
        best2 = b + 2.0 * math.sqrt(a * c)
        if s2 <= b:
            limit.append("bias instability floor")
        elif s2 < best2:
            limit.append("random walk")
        else:
            ok[j] = True
            limit.append("reached")
            if a == 0.0:
                taus[j] = 0.0
            elif c == 0.0:
                taus[j] = a / (s2 - b)
            else:
                disc = max((s2 - b) ** 2 - 4.0 * a * c, 0.0)
                taus[j] = 2.0 * a / ((s2 - b) + math.sqrt(disc))  # the smaller root, stably
    best = k_sigma * np.sqrt(coef[:, 1] + 2.0 * np.sqrt(coef[:, 0] * coef[:, 2]))
    return AveragingTarget(float(target_rad), float(k_sigma), taus, ok, best, (limit[0], limit[1]))
