"""The accelerometer and its A/D chain: from true specific force to what the MCU reads.

Reading equation (per axis i, temperature T, dT = T - T_ref; docs/sensor-model.md):

    y_i = (1 + s_i + s'_i dT) a_i + sum_{j != i} M_ij a_j + k2_i a_i^2 + b_i + b'_i dT
    reading_i = Q(sat(y_i + n_i))

- b (``bias_g``) and b' (``bias_tc_g_per_c``): zero-g offset and its temperature coefficient;
- s (``scale_error``, e.g. 0.01 = 1 %) and s' (``scale_tc_per_c``): sensitivity error;
- M (``misalignment``, 3x3, zero diagonal, dimensionless = rad for small angles): axis
  misalignment and cross-axis sensitivity, M_ij = output of axis i per g along j;
- k2 (``nonlinearity_g_per_g2``): quadratic nonlinearity;
- n: noise, white (``noise_density_g_per_rthz`` over ``bandwidth_hz`` with the filter's
  ENBW factor, or ``noise_rms_g``), plus bias instability B and acceleration random walk K;
- sat: saturation at +/- ``range_g``; Q: the output word (``lsb_per_g``, ``output_bits``)
  or the A/D converter of an analog part (``adc``), see :mod:`.quantization`.

Noise and averaging (one-sided noise density ND, IEEE Std 952-1997 Annex C for B and K):
one sample from a filter of equivalent noise bandwidth ENBW = enbw_factor * bandwidth has
sigma_1 = ND sqrt(ENBW), which is the white noise averaged over tau_1 = 1 / (2 ENBW).
Averaged over tau >= tau_1 the reading's noise is the Allan deviation

    sigma(tau)^2 = ND^2 / (2 tau) + (0.664 B)^2 + K^2 tau / 3,

(0.664 = sqrt(2 ln 2 / pi)): white noise falls as 1/sqrt(tau) down to the bias-instability
floor, and random walk raises it again.

As an :class:`~inclino.sensor.error_source.AccelErrorSource`: ``mean_reading`` is the expected
reading E[Q(sat(y + n))] (the quantised Gaussian's closed form: the staircase when the
noise is far below one LSB, y itself when it is far above), ``noise_covariance`` the
reading's variance (s^2 + LSB^2/12 when the noise dithers the quantiser, ~0 when it does
not), ``sample`` one reading. With ``averaging_s`` set, the reading is the mean of the
samples over that time: its mean is the same, its variance is scaled by sigma(tau)^2 /
sigma_1^2 and ``sample`` draws it from a normal law (central limit theorem).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..random import RngLike, as_generator
from ..units import BIAS_INSTABILITY_FACTOR
from .quantization import Quantizer

__all__ = [
    "AdcChain",
    "SensorModel",
    "SensorReading",
    "TERMS",
    "TERM_FIELDS",
]

Array = NDArray[np.float64]


#: The model's error terms, each the set of fields it lives in (``only``/``without``).
TERM_FIELDS: dict[str, tuple[str, ...]] = {
    "bias": ("bias_g",),
    "bias_tc": ("bias_tc_g_per_c",),
    "scale": ("scale_error",),
    "scale_tc": ("scale_tc_per_c",),
    "misalignment": ("misalignment",),
    "nonlinearity": ("nonlinearity_g_per_g2",),
    "noise": ("noise_density_g_per_rthz", "noise_rms_g"),
    "bias_instability": ("bias_instability_g",),
    "random_walk": ("random_walk_g_per_rts",),
    "quantization": ("lsb_per_g", "output_bits", "adc"),
    "saturation": ("range_g",),
}
TERMS: tuple[str, ...] = tuple(TERM_FIELDS)

_VECTOR_FIELDS = (
    "bias_g",
    "bias_tc_g_per_c",
    "scale_error",
    "scale_tc_per_c",
    "nonlinearity_g_per_g2",
    "bias_instability_g",
    "random_walk_g_per_rts",
)
_NONNEGATIVE = ("bias_instability_g", "random_walk_g_per_rts")


def _vec3(value: ArrayLike, name: str, *, nonnegative: bool = False) -> Array:
    v = np.array(value, dtype=np.float64)
    if v.ndim == 0:
        v = np.full(3, float(v))
    if v.shape != (3,):
        raise ValueError(f"{name} must be a scalar or 3 values (x, y, z), got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite, got {v.tolist()}")
    if nonnegative and np.any(v < 0):
        raise ValueError(f"{name} must be >= 0, got {v.tolist()}")
    v.setflags(write=False)
    return v


def _positive(value: float | None, name: str) -> float | None:
    if value is None:
        return None
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


@dataclass(frozen=True)
class AdcChain:
    """The A/D converter reading an analog part, and the MCU's conversion back to g.

    Parameters
    ----------
    bits : int
        Converter resolution N.
    vref_v : float, V
        Full-scale reference (codes 0 .. 2^N - 1 cover [0, V_ref)).
    sensitivity_mv_per_g : float, mV/g
        Nominal sensitivity S the MCU divides by (the part's error is ``scale_error``).
    zero_g_voltage_v : float, V
        Nominal zero-g output V0 the MCU subtracts (the part's error is ``bias_g``).
    """

    bits: int
    vref_v: float
    sensitivity_mv_per_g: float
    zero_g_voltage_v: float

    def __post_init__(self) -> None:
        if not (2 <= int(self.bits) <= 32):
            raise ValueError(f"A/D converter bits must be 2..32, got {self.bits}")
        for name in ("vref_v", "sensitivity_mv_per_g"):
            _positive(getattr(self, name), f"adc.{name}")
        if not (0.0 <= self.zero_g_voltage_v <= self.vref_v):
            raise ValueError(
                f"adc.zero_g_voltage_v = {self.zero_g_voltage_v} V lies outside the converter's"
                f" input [0, {self.vref_v}] V"
            )

    def quantizer(self) -> Quantizer:
        return Quantizer.adc(
            bits=int(self.bits),
            vref_v=self.vref_v,
            sensitivity_mv_per_g=self.sensitivity_mv_per_g,
            zero_g_voltage_v=self.zero_g_voltage_v,
        )


@dataclass(frozen=True)
class SensorReading:
    """What the MCU reads: acceleration in g_n (..., 3) and, with a quantiser, raw codes."""

    accel_g: Array
    counts: NDArray[np.int64] | None


@dataclass(frozen=True, eq=False)
class SensorModel:
    """A three-axis accelerometer with its digital chain (see the module docstring).

    Every term defaults to zero / absent, so ``SensorModel()`` is an ideal sensor.
    Per-axis parameters accept a scalar (all axes) or three values.

    Parameters
    ----------
    name : str
        Label (a catalog part's name, or a file's).
    bias_g : (3,), g_n
    bias_tc_g_per_c : (3,), g_n / degC
    scale_error : (3,), dimensionless (0.01 = 1 %)
    scale_tc_per_c : (3,), 1 / degC
    misalignment : (3, 3), dimensionless, zero diagonal
    nonlinearity_g_per_g2 : (3,), g_n / g_n^2
    noise_density_g_per_rthz : (3,) or None, g_n / sqrt(Hz), one-sided
    noise_rms_g : (3,) or None, g_n
        Per-sample white noise at ``bandwidth_hz``; takes precedence over the density for
        one sample (averaging uses the density, or rms / sqrt(ENBW)). :meth:`at` with a
        new bandwidth turns it into a density first, so that it follows the bandwidth.
    bandwidth_hz : float or None, Hz
        -3 dB bandwidth of the output filter.
    enbw_factor : float
        ENBW / bandwidth: pi/2 for a single pole (the default), 1 for a brick wall.
    bias_instability_g : (3,), g_n
        Flicker coefficient B (the Allan floor is 0.664 B).
    random_walk_g_per_rts : (3,), g_n / sqrt(s)
        Acceleration random walk K (Allan +1/2 slope: K sqrt(tau / 3)).
    range_g : float or None, g_n
        Full scale: the output saturates at +/- range_g.
    lsb_per_g : float or None, LSB / g_n
        Digital output scale.
    output_bits : int or None
        Digital output word; with ``range_g`` alone it gives lsb_per_g = 2^bits / (2 range).
    adc : AdcChain or None
        A/D converter of an analog part (exclusive with ``lsb_per_g``).
    averaging_s : float or None, s
        The MCU averages its samples over this time (None: one sample).
    temperature_c, reference_temperature_c : float, degC
        Operating temperature for the protocol methods, and the temperature where bias and
        scale error are ``bias_g`` and ``scale_error``.
    notes : tuple of str
        Provenance: how each term was obtained, and what was assumed.
    """

    name: str = "ideal"
    bias_g: Array = field(default_factory=lambda: np.zeros(3))
    bias_tc_g_per_c: Array = field(default_factory=lambda: np.zeros(3))
    scale_error: Array = field(default_factory=lambda: np.zeros(3))
    scale_tc_per_c: Array = field(default_factory=lambda: np.zeros(3))
    misalignment: Array = field(default_factory=lambda: np.zeros((3, 3)))
    nonlinearity_g_per_g2: Array = field(default_factory=lambda: np.zeros(3))
    noise_density_g_per_rthz: Array | None = None
    noise_rms_g: Array | None = None
    bandwidth_hz: float | None = None
    enbw_factor: float = math.pi / 2.0
    bias_instability_g: Array = field(default_factory=lambda: np.zeros(3))
    random_walk_g_per_rts: Array = field(default_factory=lambda: np.zeros(3))
    range_g: float | None = None
    lsb_per_g: float | None = None
    output_bits: int | None = None
    adc: AdcChain | None = None
    averaging_s: float | None = None
    temperature_c: float = 25.0
    reference_temperature_c: float = 25.0
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in _VECTOR_FIELDS:
            object.__setattr__(
                self, name, _vec3(getattr(self, name), name, nonnegative=name in _NONNEGATIVE)
            )
        for name in ("noise_density_g_per_rthz", "noise_rms_g"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _vec3(getattr(self, name), name, nonnegative=True))
        m = np.array(self.misalignment, dtype=np.float64)
        if m.shape != (3, 3) or not np.all(np.isfinite(m)):
            raise ValueError(f"misalignment must be a finite 3x3 matrix, got shape {m.shape}")
        if np.any(np.diag(m) != 0):
            raise ValueError("misalignment must have a zero diagonal (scale error is separate)")
        m.setflags(write=False)
        object.__setattr__(self, "misalignment", m)
        for name in ("bandwidth_hz", "range_g", "lsb_per_g", "averaging_s"):
            object.__setattr__(self, name, _positive(getattr(self, name), name))
        _positive(self.enbw_factor, "enbw_factor")
        if self.output_bits is not None:
            if not (2 <= int(self.output_bits) <= 32):
                raise ValueError(f"output_bits must be 2..32, got {self.output_bits}")
            object.__setattr__(self, "output_bits", int(self.output_bits))
        if self.adc is not None and (self.lsb_per_g is not None or self.output_bits is not None):
            raise ValueError("give either a digital output (lsb_per_g, output_bits) or an adc")
        for name in ("temperature_c", "reference_temperature_c"):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise ValueError(f"{name} must be finite")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))

    # ----------------------------------------------------------------- variants

    def at(self, **changes: Any) -> SensorModel:
        """A copy with fields changed (``temperature_c=85``, ``averaging_s=1.0`` ...).

        Noise precedence: ``noise_rms_g`` is the one-sample noise at the model's own
        bandwidth and takes precedence over the density for one sample. A new
        ``bandwidth_hz`` or ``enbw_factor`` (without a new ``noise_rms_g``) changes that
        one-sample noise, so the RMS gives way to a density, which the new ENBW scales: the
        model's own density where it has one (a characterised part has both), else the
        RMS's at the old ENBW, rms / sqrt(ENBW) (the density averaging already uses); a
        note says so. An RMS without a bandwidth cannot follow: ValueError.
        """
        moved = [
            k
            for k in ("bandwidth_hz", "enbw_factor")
            if k in changes and changes[k] != getattr(self, k)
        ]
        if self.noise_rms_g is not None and moved and "noise_rms_g" not in changes:
            rms = np.array(self.noise_rms_g)
            if self.noise_density_g_per_rthz is not None:
                how = "the model's noise density"
            elif self.enbw_hz is not None:
                changes.setdefault("noise_density_g_per_rthz", rms / math.sqrt(self.enbw_hz))
                how = f"its density at the old ENBW ({self.enbw_hz:.4g} Hz)"
            else:
                raise ValueError(
                    f"sensor {self.name!r}: its noise_rms_g has no bandwidth, so a new "
                    f"{' and '.join(moved)} cannot rescale it: give the model's bandwidth_hz "
                    "or a noise density (noise_density_g_per_rthz)"
                )
            changes["noise_rms_g"] = None
            changes["notes"] = tuple(changes.get("notes", self.notes)) + (
                f"noise_rms_g {rms.tolist()} g gave way to {how} at the new "
                + ", ".join(f"{k} = {changes[k]}" for k in moved)
                + " (one sample: ND sqrt(ENBW))",
            )
        return replace(self, **changes)

    def _cleared(self, names: set[str]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for term in names:
            if term not in TERM_FIELDS:
                raise ValueError(f"unknown sensor error term {term!r}; known: {', '.join(TERMS)}")
            for f in TERM_FIELDS[term]:
                if f == "misalignment":
                    out[f] = np.zeros((3, 3))
                elif f in _VECTOR_FIELDS:
                    out[f] = np.zeros(3)
                else:
                    out[f] = None
        return out

    def without(self, *terms: str) -> SensorModel:
        """A copy with the named terms (see :data:`TERMS`) removed."""
        return replace(self, **self._cleared(set(terms)))

    def only(self, *terms: str) -> SensorModel:
        """A copy with every term but the named ones removed."""
        keep = set(terms)
        unknown = keep - set(TERMS)
        if unknown:
            raise ValueError(f"unknown sensor error term(s) {sorted(unknown)}; known: {TERMS}")
        return replace(self, **self._cleared(set(TERMS) - keep))

    # ----------------------------------------------------------------- derived

    @property
    def quantizer(self) -> Quantizer | None:
        """The output quantiser, saturating at ``range_g`` too; None if there is none."""
        q: Quantizer | None = None
        if self.adc is not None:
            q = self.adc.quantizer()
        elif self.lsb_per_g is not None:
            bits = self.output_bits
            if bits is None:
                span = 2.0 * (self.range_g or 32.0) * self.lsb_per_g
                bits = min(32, max(2, int(math.ceil(math.log2(span)))))
            q = Quantizer.digital(lsb_per_g=self.lsb_per_g, bits=bits)
        elif self.output_bits is not None and self.range_g is not None:
            q = Quantizer.digital(
                lsb_per_g=2.0**self.output_bits / (2.0 * self.range_g), bits=self.output_bits
            )
        if q is None or self.range_g is None:
            return q
        lo, hi = q.codes(np.array([-self.range_g, self.range_g]))
        return replace(q, code_min=max(q.code_min, int(lo)), code_max=min(q.code_max, int(hi)))

    @property
    def lsb_g(self) -> float | None:
        """One LSB in g_n (None without a quantiser)."""
        q = self.quantizer
        return None if q is None else q.step_g

    @property
    def enbw_hz(self) -> float | None:
        """Equivalent noise bandwidth (Hz), enbw_factor * bandwidth_hz."""
        return None if self.bandwidth_hz is None else self.enbw_factor * self.bandwidth_hz

    @property
    def sample_averaging_s(self) -> float | None:
        """tau_1 = 1 / (2 ENBW): the averaging time equivalent to one filtered sample (s)."""
        enbw = self.enbw_hz
        return None if enbw is None else 1.0 / (2.0 * enbw)

    @property
    def white_noise_std_g(self) -> Array:
        """sigma_1 per axis (g_n): noise_rms_g, or ND sqrt(ENBW), or 0."""
        if self.noise_rms_g is not None:
            return np.array(self.noise_rms_g)
        if self.noise_density_g_per_rthz is not None:
            if self.enbw_hz is None:
                raise ValueError(
                    f"sensor {self.name!r}: a noise density needs a bandwidth (bandwidth_hz)"
                )
            return self.noise_density_g_per_rthz * math.sqrt(self.enbw_hz)
        return np.zeros(3)

    def white_noise_density_g_per_rthz(self) -> Array:
        """The one-sided white-noise density ND per axis, g_n/sqrt(Hz), shape (3,): the
        given density, else the RMS over the noise bandwidth, noise_rms_g / sqrt(ENBW),
        else 0. Raises ValueError for an RMS without a bandwidth."""
        if self.noise_density_g_per_rthz is not None:
            return np.array(self.noise_density_g_per_rthz)
        if self.noise_rms_g is None:
            return np.zeros(3)
        if self.enbw_hz is None:
            raise ValueError(
                f"sensor {self.name!r}: averaging an RMS noise needs its bandwidth (bandwidth_hz)"
            )
        return self.noise_rms_g / math.sqrt(self.enbw_hz)

    def allan_deviation_g(self, tau_s: ArrayLike) -> Array:
        """sigma(tau) per axis (g_n), shape (..., 3), for averaging times tau (s).

        sigma^2 = ND^2 / (2 tau) + (0.664 B)^2 + K^2 tau / 3 (IEEE 952 Annex C; ND one-sided),
        with tau no shorter than one sample's tau_1 (white part capped at sigma_1^2).
        """
        tau = np.asarray(tau_s, dtype=np.float64)[..., None]
        if np.any(~np.isfinite(tau) | (tau <= 0)):
            raise ValueError("averaging time must be finite and > 0 s")
        white1 = self.white_noise_std_g**2
        nd = self.white_noise_density_g_per_rthz() if np.any(white1 > 0) else np.zeros(3)
        white = np.minimum(white1, nd**2 / (2.0 * tau))
        flicker = (BIAS_INSTABILITY_FACTOR * self.bias_instability_g) ** 2
        walk = self.random_walk_g_per_rts**2 * tau / 3.0
        return np.sqrt(white + flicker + walk)

    def _slow_var(self, tau_s: float | None) -> Array:
        flicker = (BIAS_INSTABILITY_FACTOR * self.bias_instability_g) ** 2
        walk = self.random_walk_g_per_rts**2 * (tau_s or 0.0) / 3.0
        return np.array(flicker + walk)

    @property
    def sample_noise_std_g(self) -> Array:
        """Noise of one sample before the quantiser (g_n): white plus the slow terms at tau_1."""
        return np.sqrt(self.white_noise_std_g**2 + self._slow_var(self.sample_averaging_s))

    @property
    def reading_noise_std_g(self) -> Array:
        """Noise of one reading before quantisation (g_n): one sample, or sigma(averaging_s)."""
        if self.averaging_s is None:
            return self.sample_noise_std_g
        return self.allan_deviation_g(self.averaging_s)

    # ----------------------------------------------------------------- the chain

    def signal_g(self, accel_true_g: ArrayLike, temperature_c: ArrayLike | None = None) -> Array:
        """Deterministic analog signal y before saturation, noise and quantisation (g_n).

        Parameters
        ----------
        accel_true_g : array_like, (..., 3), g_n
        temperature_c : array_like or None, degC
            Broadcast against the leading axes; default ``self.temperature_c``.
        """
        a = np.asarray(accel_true_g, dtype=np.float64)
        if a.ndim == 0 or a.shape[-1] != 3:
            raise ValueError(f"acceleration must have shape (..., 3), got {a.shape}")
        t = self.temperature_c if temperature_c is None else temperature_c
        dt = (np.asarray(t, dtype=np.float64) - self.reference_temperature_c)[..., None]
        y = (1.0 + self.scale_error + self.scale_tc_per_c * dt) * a
        y = y + a @ self.misalignment.T
        y = y + self.nonlinearity_g_per_g2 * a * a
        return y + self.bias_g + self.bias_tc_g_per_c * dt

    def _moments(self, accel_true_g: ArrayLike) -> tuple[Array, Array]:
        y = self.signal_g(accel_true_g)
        s1 = self.sample_noise_std_g
        q = self.quantizer
        if q is not None:
            mean, var = q.moments(y, np.broadcast_to(s1, y.shape))
        else:
            mean = y if self.range_g is None else np.clip(y, -self.range_g, self.range_g)
            var = np.broadcast_to(s1**2, y.shape).copy()
        if self.averaging_s is not None:
            s_avg = self.allan_deviation_g(self.averaging_s)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(s1 > 0, s_avg**2 / np.where(s1 > 0, s1**2, 1.0), 0.0)
            var = var * ratio
        return mean, var

    def mean_reading(self, accel_true_g: NDArray[np.float64]) -> NDArray[np.float64]:
        """E[reading] (g_n), shape (..., 3): deterministic terms, saturation, E[Q(y + n)]."""
        return self._moments(accel_true_g)[0]

    def noise_covariance(self, accel_true_g: NDArray[np.float64]) -> NDArray[np.float64]:
        """Covariance of the reading (g_n^2), shape (..., 3, 3), diagonal (axes independent)."""
        var = self._moments(accel_true_g)[1]
        return var[..., :, None] * np.eye(3)

    def sample(self, accel_true_g: NDArray[np.float64], rng: RngLike = None) -> NDArray[np.float64]:
        """One reading per true vector (g_n), shape (..., 3).

        One sample: the chain itself, Q(sat(y + n)). With ``averaging_s``: a normal draw
        with the averaged reading's mean and covariance.
        """
        gen = as_generator(rng)
        if self.averaging_s is None:
            return self.measure(accel_true_g, rng=gen).accel_g
        mean, var = self._moments(accel_true_g)
        return mean + np.sqrt(var) * gen.standard_normal(mean.shape)

    def measure(
        self,
        true_accel_g: ArrayLike,
        *,
        temperature_c: ArrayLike | None = None,
        rng: RngLike = None,
    ) -> SensorReading:
        """One raw sample per true vector, as the MCU reads it (no averaging).

        Parameters
        ----------
        true_accel_g : array_like, (..., 3), g_n
            True specific force in body axes.
        temperature_c : array_like or None, degC
            Broadcast against the leading axes; default ``self.temperature_c``.
        rng : numpy.random.Generator, int or None

        Returns
        -------
        SensorReading
            ``accel_g`` (..., 3) in g_n after the MCU's conversion of the codes, and
            ``counts`` (..., 3) (ADC codes or output words) when there is a quantiser.
        """
        gen = as_generator(rng)
        y = self.signal_g(true_accel_g, temperature_c)
        s1 = self.sample_noise_std_g
        if np.any(s1 > 0):
            y = y + s1 * gen.standard_normal(y.shape)
        if self.range_g is not None:
            y = np.clip(y, -self.range_g, self.range_g)
        q = self.quantizer
        if q is None:
            return SensorReading(accel_g=y, counts=None)
        counts = q.codes(y)
        return SensorReading(accel_g=q.to_g(counts), counts=counts)

    # ----------------------------------------------------------------- serialisation

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (lists, floats, None left out) for JSON/TOML; see :meth:`from_dict`."""
        out: dict[str, Any] = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if v is None:
                continue
            if isinstance(v, np.ndarray):
                v = v.tolist()
            elif isinstance(v, AdcChain):
                v = {k.name: getattr(v, k.name) for k in fields(v)}
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> SensorModel:
        """Inverse of :meth:`to_dict`; unknown keys raise ValueError naming them."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown sensor-model field(s) {unknown}; known: {sorted(known)}")
        kw = dict(data)
        if isinstance(kw.get("adc"), dict):
            adc = kw["adc"]
            adc_known = {f.name for f in fields(AdcChain)}
            if set(adc) != adc_known:
                raise ValueError(
                    f"adc needs exactly the fields {sorted(adc_known)}, got {sorted(adc)}"
                )
            kw["adc"] = AdcChain(**adc)
        if "notes" in kw:
            kw["notes"] = tuple(kw["notes"])
        return cls(**kw)
