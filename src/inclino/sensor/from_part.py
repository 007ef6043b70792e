"""A catalog part (datasheet figures) turned into a :class:`~.model.SensorModel`.

How each figure becomes a model term (docs/sensor-model.md has the table and the reasons):

- ``range_g``: the smallest selectable full scale >= ``min_range_g`` (1.5 g: a tilt sensor
  sees 1 g plus its bias), unless ``range_g`` is given; figures aligned with ``range_g``
  (LSB/g, mV/g, bits) are taken at that range.
- digital output: ``sensitivity_lsb_per_g`` gives the LSB; without it ``resolution_bits``
  over the range gives 2^bits / (2 range). Analog part: an A/D converter of ``adc_bits``
  (12 by default: the designer's choice, stated in the notes) with V_ref = ``adc_vref_v``
  (default twice the zero-g voltage: ratiometric, V_ref = V_s; 3 V when the datasheet gives
  no zero-g voltage), nominal mV/g and zero-g voltage (default half the reference).
- ``zero_g_offset_mg`` -> ``bias_g``, ``zero_g_offset_tc_mg_per_c`` -> ``bias_tc_g_per_c``,
  ``sensitivity_tolerance_pct`` -> ``scale_error``, ``sensitivity_tc_pct_per_c`` ->
  ``scale_tc_per_c``: datasheets give magnitudes (±x), so the model holds +x and the budget
  takes the worst sign of every term on every axis.
- ``cross_axis_pct`` (which includes the die's misalignment on most datasheets) and
  ``misalignment_deg``: the larger of the two on every off-diagonal entry of the 3x3 matrix.
- ``nonlinearity_pct_fs`` (deviation from the best straight line over +/-FS) -> a quadratic
  k2 = 2 NL / FS: the pure quadratic k2 a^2 deviates from its best straight line over
  [-FS, FS] by k2 FS^2 / 2. ``nonlinearity_mg`` (an absolute figure per range, over
  +/-``nonlinearity_span_g``, default the full scale; it takes precedence) -> k2 = 2 NL / span^2
  at the chosen range.
- noise: ``noise_density_ug_per_rthz`` over the bandwidth (ENBW = pi/2 x bandwidth, a single
  pole) or, without it, ``noise_rms_mg`` at the datasheet's own bandwidth; without either,
  ``velocity_random_walk_mps_per_rth`` read as white noise.
- ``bias_instability_ug`` is the Allan floor: B = floor / 0.664.
- the bandwidth: ``bandwidth_hz`` (default 50 Hz) clipped into the part's ``bandwidth_hz``
  interval, or below half its highest ``odr_hz``.

Typical or worst case: each figure is used at the value the catalog holds, of the kind the
datasheet gives (``max`` where it has one, else ``typ``); the notes record the kind of each.
A figure the datasheet does not give is absent: the term is 0 in the model and the notes
say so ("absent: ... treated as 0"), so a budget built on the model is incomplete in a
stated way, never filled with a guess. A two-axis part is modelled as a triad whose third
axis copies the worse of the two (noted).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError
from ..units import BIAS_INSTABILITY_FACTOR, G_N_MPS2
from .catalog import Figure, PartSpec
from .model import AdcChain, SensorModel

__all__ = [
    "DEFAULT_ADC_BITS",
    "DEFAULT_ANALOG_SUPPLY_V",
    "DEFAULT_BANDWIDTH_HZ",
    "MIN_RANGE_G",
    "sensor_from_part",
]

#: A/D converter assumed for an analog part unless given (a common MCU converter).
DEFAULT_ADC_BITS: int = 12
#: Supply (= A/D reference, ratiometric) of an analog part whose zero-g voltage is absent (V).
DEFAULT_ANALOG_SUPPLY_V: float = 3.0
#: Output bandwidth assumed unless given (Hz).
DEFAULT_BANDWIDTH_HZ: float = 50.0
#: Smallest full scale chosen for tilt sensing (g_n).
MIN_RANGE_G: float = 1.5


def _axes3(fig: Figure, axes: int) -> tuple[np.ndarray, str]:
    vals = np.asarray(fig.per_axis(axes), dtype=np.float64)
    if axes == 3:
        return vals, ""
    return np.append(vals, vals.max()), " (two-axis part: z copies the worse axis)"


def _aligned(fig: Figure, index: int | None) -> float:
    if isinstance(fig.value, tuple):
        if index is None or index >= len(fig.value):
            return float(fig.value[0])
        return float(fig.value[index])
    return float(fig.value)


def _describe(key: str, fig: Figure) -> str:
    value = list(fig.value) if isinstance(fig.value, tuple) else fig.value
    cond = f", {fig.condition}" if fig.condition else ""
    return f"{key} = {value} {fig.unit} ({fig.kind}{cond}; {fig.source})"


@dataclass
class _Terms:
    """The model's keyword arguments and notes, filled term group by term group."""

    kw: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def sensor_from_part(
    part: PartSpec,
    *,
    bandwidth_hz: float | None = None,
    temperature_c: float = 25.0,
    averaging_s: float | None = None,
    range_g: float | None = None,
    min_range_g: float = MIN_RANGE_G,
    adc_bits: int = DEFAULT_ADC_BITS,
    adc_vref_v: float | None = None,
    enbw_factor: float = math.pi / 2.0,
) -> SensorModel:
    """The sensor model of a catalog part (see the module docstring for each term).

    Parameters
    ----------
    part : PartSpec
    bandwidth_hz : float or None, Hz
        Requested output bandwidth (default :data:`DEFAULT_BANDWIDTH_HZ`), clipped into
        what the part offers.
    temperature_c : float, degC
        Operating temperature of the model (drift from 25 degC).
    averaging_s : float or None, s
        Averaging time of the MCU.
    range_g : float or None, g_n
        Full scale to use; default the smallest >= ``min_range_g``.
    adc_bits, adc_vref_v :
        The A/D converter of an analog part.
    enbw_factor : float
        ENBW / bandwidth of the output filter.

    Returns
    -------
    SensorModel
        With ``notes`` naming every figure used (value, kind, source) and every gap.
    """
    t = _Terms()
    chosen, index = _range(part, range_g, min_range_g, t)
    if part.kind == "analog":
        _adc(part, index, adc_bits, adc_vref_v, t)
    else:
        _output_word(part, index, chosen, t)
    _bandwidth(part, bandwidth_hz, enbw_factor, t)
    _bias_and_scale(part, t)
    _nonlinearity(part, index, chosen, t)
    _misalignment(part, t)
    _noise(part, t)
    _bias_instability(part, t)
    _gaps(part, temperature_c, t)
    return SensorModel(
        name=part.name,
        temperature_c=temperature_c,
        averaging_s=averaging_s,
        notes=tuple(t.notes),
        **t.kw,
    )


def _range(
    part: PartSpec, range_g: float | None, min_range_g: float, t: _Terms
) -> tuple[float | None, int | None]:
    """The full scale (g_n) used and its index among the part's ranges (None: not one of
    them, or the part gives none): ``range_g`` if given, else the smallest >= min_range_g."""
    ranges_fig = part.figure("range_g")
    ranges: list[float] = []
    if ranges_fig is not None:
        rv = ranges_fig.value
        ranges = [float(r) for r in rv] if isinstance(rv, tuple) else [float(rv)]
    index: int | None = None
    chosen: float | None
    if range_g is not None:
        if ranges and not any(math.isclose(range_g, r) for r in ranges):
            raise InputError(
                f"{part.name}: range {range_g:g} g is not one of its full scales "
                f"{', '.join(f'{r:g}' for r in ranges)} g"
            )
        chosen = float(range_g)
        index = next((i for i, r in enumerate(ranges) if math.isclose(range_g, r)), None)
    elif ranges:
        fit = [i for i, r in enumerate(ranges) if r >= min_range_g]
        index = fit[0] if fit else len(ranges) - 1
        chosen = ranges[index]
    else:
        chosen = None
    if chosen is not None:
        t.kw["range_g"] = chosen
        t.notes.append(
            f"full scale ±{chosen:g} g"
            + (f" of {ranges}" if len(ranges) > 1 else "")
            + (f" ({ranges_fig.source})" if ranges_fig else "")
        )
    else:
        t.notes.append("absent: range_g (no saturation modelled)")
    return chosen, index


def _adc(
    part: PartSpec, index: int | None, adc_bits: int, adc_vref_v: float | None, t: _Terms
) -> None:
    """An analog part's A/D converter: mV/g at the range, V_ref (given, else ratiometric:
    twice the zero-g voltage, or the default supply) and the zero-g voltage."""
    mv = part.figure("sensitivity_mv_per_g")
    if mv is None:
        t.notes.append("absent: sensitivity_mv_per_g (no A/D converter modelled)")
        return
    s_mv = _aligned(mv, index)
    v0f = part.figure("zero_g_voltage_v")
    vref = adc_vref_v
    if vref is None:
        vref = (
            2.0 * float(v0f.value)  # type: ignore[arg-type]
            if v0f is not None
            else DEFAULT_ANALOG_SUPPLY_V
        )
    v0 = float(v0f.value) if v0f is not None else vref / 2.0  # type: ignore[arg-type]
    t.kw["adc"] = AdcChain(
        bits=adc_bits, vref_v=vref, sensitivity_mv_per_g=s_mv, zero_g_voltage_v=v0
    )
    t.notes.append(_describe("sensitivity_mv_per_g", mv))
    if adc_vref_v is not None:
        how = ""
    elif v0f is not None:
        how = " (ratiometric: 2 x the zero-g voltage)"
    else:
        how = f" (ratiometric, V_ref = V_s = {DEFAULT_ANALOG_SUPPLY_V:g} V assumed)"
    t.notes.append(
        f"A/D converter assumed: {adc_bits} bits, V_ref = {vref:g} V"
        + how
        + f", LSB = {vref / 2**adc_bits / (s_mv * 1e-3) * 1e3:.3g} mg"
    )
    if v0f is None:
        t.notes.append(f"absent: zero_g_voltage_v (V_ref / 2 = {v0:g} V assumed)")


def _output_word(part: PartSpec, index: int | None, chosen: float | None, t: _Terms) -> None:
    """A digital part's output word: LSB/g at the range (with the word's bits when they
    span the range), else the resolution bits over the range."""
    lsb = part.figure("sensitivity_lsb_per_g")
    bits = part.figure("resolution_bits")
    if lsb is not None:
        t.kw["lsb_per_g"] = _aligned(lsb, index)
        t.notes.append(_describe("sensitivity_lsb_per_g", lsb))
        if bits is not None and chosen is not None:
            b = int(_aligned(bits, index))
            if 2 ** (b - 1) / t.kw["lsb_per_g"] >= 0.99 * chosen:
                t.kw["output_bits"] = b
    elif bits is not None and chosen is not None:
        t.kw["output_bits"] = int(_aligned(bits, index))
        t.notes.append(_describe("resolution_bits", bits) + f" over ±{chosen:g} g")
    else:
        t.notes.append("absent: output resolution (no quantisation modelled)")


def _bandwidth(part: PartSpec, bandwidth_hz: float | None, enbw_factor: float, t: _Terms) -> None:
    """The requested bandwidth (Hz) clipped into the part's interval, or below half its
    highest output data rate."""
    bw = DEFAULT_BANDWIDTH_HZ if bandwidth_hz is None else float(bandwidth_hz)
    bw_fig, odr_fig = part.figure("bandwidth_hz"), part.figure("odr_hz")
    lo, hi = 0.0, math.inf
    if bw_fig is not None and isinstance(bw_fig.value, tuple):
        lo, hi = float(bw_fig.value[0]), float(bw_fig.value[1])
    elif odr_fig is not None and isinstance(odr_fig.value, tuple):
        hi = float(odr_fig.value[1]) / 2.0
    if not lo <= bw <= hi:
        clipped = min(max(bw, lo), hi)
        t.notes.append(
            f"bandwidth {bw:g} Hz is outside the part's [{lo:g}, {hi:g}] Hz: {clipped:g} Hz used"
        )
        bw = clipped
    t.kw["bandwidth_hz"] = bw
    t.kw["enbw_factor"] = enbw_factor


def _axis_term(
    part: PartSpec, key: str, field_name: str, factor: float, what: str, t: _Terms
) -> None:
    """One per-axis figure, scaled by ``factor`` into the model's field."""
    f = part.figure(key)
    if f is None:
        return
    vals, two = _axes3(f, part.axes)
    t.kw[field_name] = vals * factor
    t.notes.append(_describe(key, f) + (f" -> {what}" if what else "") + two)


def _bias_and_scale(part: PartSpec, t: _Terms) -> None:
    """Zero-g offset and its drift (mg -> g), sensitivity tolerance and its drift (% -> 1)."""
    _axis_term(part, "zero_g_offset_mg", "bias_g", 1e-3, "bias (sign unknown)", t)
    _axis_term(part, "zero_g_offset_tc_mg_per_c", "bias_tc_g_per_c", 1e-3, "", t)
    _axis_term(part, "sensitivity_tolerance_pct", "scale_error", 1e-2, "", t)
    _axis_term(part, "sensitivity_tc_pct_per_c", "scale_tc_per_c", 1e-2, "", t)


def _nonlinearity(part: PartSpec, index: int | None, chosen: float | None, t: _Terms) -> None:
    """The quadratic k2 (g / g^2): 2 NL / span^2 from ``nonlinearity_mg`` (precedence), else
    2 NL / FS from ``nonlinearity_pct_fs`` (module docstring)."""
    nl = part.figure("nonlinearity_pct_fs")
    nl_mg = part.figure("nonlinearity_mg")
    if nl_mg is not None:
        # An absolute figure per range, over +-span (default the full scale):
        # k2 = 2 NL / span^2 (a pure quadratic departs from its best line by k2 span^2 / 2).
        span_fig = part.figure("nonlinearity_span_g")
        span = (
            _aligned(span_fig, index)
            if span_fig is not None
            else (chosen if chosen is not None else 1.0)
        )
        nl_g = _aligned(nl_mg, index) * 1e-3
        t.kw["nonlinearity_g_per_g2"] = np.full(3, 2.0 * nl_g / span**2)
        t.notes.append(
            _describe("nonlinearity_mg", nl_mg)
            + f" -> k2 = 2 NL / span^2, NL = {nl_g * 1e3:g} mg over ±{span:g} g"
            + (f" (range ±{chosen:g} g)" if chosen is not None else "")
        )
    elif nl is not None:
        fs = chosen if chosen is not None else 1.0
        vals, two = _axes3(nl, part.axes)
        t.kw["nonlinearity_g_per_g2"] = 2.0 * vals * 1e-2 / fs
        t.notes.append(
            _describe("nonlinearity_pct_fs", nl) + f" -> k2 = 2 NL / FS, FS = {fs:g} g" + two
        )


def _misalignment(part: PartSpec, t: _Terms) -> None:
    """The larger of cross-axis sensitivity (%) and misalignment (deg, as rad) of each axis,
    on every off-diagonal entry of its row."""
    cross = part.figure("cross_axis_pct")
    mis = part.figure("misalignment_deg")
    rows = np.zeros(3)
    if cross is not None:
        v, two = _axes3(cross, part.axes)
        rows = np.maximum(rows, v * 1e-2)
        t.notes.append(_describe("cross_axis_pct", cross) + two)
    if mis is not None:
        v, two = _axes3(mis, part.axes)
        rows = np.maximum(rows, np.deg2rad(v))
        t.notes.append(_describe("misalignment_deg", mis) + two)
    if cross is not None or mis is not None:
        t.kw["misalignment"] = rows[:, None] * (1.0 - np.eye(3))


def _noise(part: PartSpec, t: _Terms) -> None:
    """White noise: the density (ug/sqrt(Hz)), else the RMS at the datasheet's bandwidth
    (mg), else the velocity random walk read as white noise (m/s/sqrt(h))."""
    nd = part.figure("noise_density_ug_per_rthz")
    rms = part.figure("noise_rms_mg")
    vrw = part.figure("velocity_random_walk_mps_per_rth")
    if nd is not None:
        vals, two = _axes3(nd, part.axes)
        t.kw["noise_density_g_per_rthz"] = vals * 1e-6
        t.notes.append(_describe("noise_density_ug_per_rthz", nd) + two)
    elif rms is not None:
        vals, two = _axes3(rms, part.axes)
        t.kw["noise_rms_g"] = vals * 1e-3
        t.notes.append(_describe("noise_rms_mg", rms) + " used at its own bandwidth" + two)
    elif vrw is not None:
        vals, two = _axes3(vrw, part.axes)
        # Allan sigma = N / sqrt(tau) (IEEE 952) = ND_one-sided / sqrt(2 tau).
        t.kw["noise_density_g_per_rthz"] = vals / 60.0 / G_N_MPS2 * math.sqrt(2.0)
        t.notes.append(_describe("velocity_random_walk_mps_per_rth", vrw) + " as white noise" + two)


def _bias_instability(part: PartSpec, t: _Terms) -> None:
    """B = Allan floor / BIAS_INSTABILITY_FACTOR (the datasheet gives the floor, ug)."""
    bi = part.figure("bias_instability_ug")
    if bi is not None:
        vals, two = _axes3(bi, part.axes)
        t.kw["bias_instability_g"] = vals * 1e-6 / BIAS_INSTABILITY_FACTOR
        t.notes.append(
            _describe("bias_instability_ug", bi) + " (Allan floor; B = floor / 0.664)" + two
        )


def _gaps(part: PartSpec, temperature_c: float, t: _Terms) -> None:
    """The notes on what the model lacks: a temperature outside the operating range, every
    figure the datasheet does not give (a term of 0), the random walk, a two-axis part."""
    op = part.figure("operating_temperature_c")
    if op is not None and isinstance(op.value, tuple):
        if not op.value[0] <= temperature_c <= op.value[1]:
            t.notes.append(
                f"temperature {temperature_c:g} degC is outside the operating range "
                f"{list(op.value)} degC"
            )
    vrw = part.figure("velocity_random_walk_mps_per_rth")
    for key in part.missing():
        if key == "noise_density_ug_per_rthz" and vrw is not None:
            continue
        t.notes.append(f"absent: {key} (not in the datasheet: treated as 0)")
    t.notes.append(
        "absent: acceleration random walk K (Allan +1/2 slope; no datasheet gives it: treated as 0)"
    )
    if part.axes == 2:
        t.notes.append("two-axis part: modelled as a triad whose z axis copies the worse axis")
