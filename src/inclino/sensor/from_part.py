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
from typing import Any

import numpy as np

from ..errors import InputError
from .catalog import Figure, PartSpec
from .model import BIAS_INSTABILITY_FACTOR, AdcChain, SensorModel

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

_MPS2_PER_G = 9.80665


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
    notes: list[str] = []
    kw: dict[str, Any] = {}
    fig = part.figure

    # --- range
    ranges_fig = fig("range_g")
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
        kw["range_g"] = chosen
        notes.append(
            f"full scale ±{chosen:g} g"
            + (f" of {ranges}" if len(ranges) > 1 else "")
            + (f" ({ranges_fig.source})" if ranges_fig else "")
        )
    else:
        notes.append("absent: range_g (no saturation modelled)")

    # --- digital chain
    if part.kind == "analog":
        mv = fig("sensitivity_mv_per_g")
        if mv is None:
            notes.append("absent: sensitivity_mv_per_g (no A/D converter modelled)")
        else:
            s_mv = _aligned(mv, index)
            v0f = fig("zero_g_voltage_v")
            vref = adc_vref_v
            if vref is None:
                vref = (
                    2.0 * float(v0f.value)  # type: ignore[arg-type]
                    if v0f is not None
                    else DEFAULT_ANALOG_SUPPLY_V
                )
            v0 = float(v0f.value) if v0f is not None else vref / 2.0  # type: ignore[arg-type]
            kw["adc"] = AdcChain(
                bits=adc_bits, vref_v=vref, sensitivity_mv_per_g=s_mv, zero_g_voltage_v=v0
            )
            notes.append(_describe("sensitivity_mv_per_g", mv))
            if adc_vref_v is not None:
                how = ""
            elif v0f is not None:
                how = " (ratiometric: 2 x the zero-g voltage)"
            else:
                how = f" (ratiometric, V_ref = V_s = {DEFAULT_ANALOG_SUPPLY_V:g} V assumed)"
            notes.append(
                f"A/D converter assumed: {adc_bits} bits, V_ref = {vref:g} V"
                + how
                + f", LSB = {vref / 2**adc_bits / (s_mv * 1e-3) * 1e3:.3g} mg"
            )
            if v0f is None:
                notes.append(f"absent: zero_g_voltage_v (V_ref / 2 = {v0:g} V assumed)")
    else:
        lsb = fig("sensitivity_lsb_per_g")
        bits = fig("resolution_bits")
        if lsb is not None:
            kw["lsb_per_g"] = _aligned(lsb, index)
            notes.append(_describe("sensitivity_lsb_per_g", lsb))
            if bits is not None and chosen is not None:
                b = int(_aligned(bits, index))
                if 2 ** (b - 1) / kw["lsb_per_g"] >= 0.99 * chosen:
                    kw["output_bits"] = b
        elif bits is not None and chosen is not None:
            kw["output_bits"] = int(_aligned(bits, index))
            notes.append(_describe("resolution_bits", bits) + f" over ±{chosen:g} g")
        else:
            notes.append("absent: output resolution (no quantisation modelled)")

    # --- bandwidth
    bw = DEFAULT_BANDWIDTH_HZ if bandwidth_hz is None else float(bandwidth_hz)
    bw_fig, odr_fig = fig("bandwidth_hz"), fig("odr_hz")
    lo, hi = 0.0, math.inf
    if bw_fig is not None and isinstance(bw_fig.value, tuple):
        lo, hi = float(bw_fig.value[0]), float(bw_fig.value[1])
    elif odr_fig is not None and isinstance(odr_fig.value, tuple):
        hi = float(odr_fig.value[1]) / 2.0
    if not lo <= bw <= hi:
        clipped = min(max(bw, lo), hi)
        notes.append(
            f"bandwidth {bw:g} Hz is outside the part's [{lo:g}, {hi:g}] Hz: {clipped:g} Hz used"
        )
        bw = clipped
    kw["bandwidth_hz"] = bw
    kw["enbw_factor"] = enbw_factor

    # --- per-axis terms
    def axis_term(key: str, field_name: str, factor: float, what: str) -> None:
        f = fig(key)
        if f is None:
            return
        vals, two = _axes3(f, part.axes)
        kw[field_name] = vals * factor
        notes.append(_describe(key, f) + (f" -> {what}" if what else "") + two)

    axis_term("zero_g_offset_mg", "bias_g", 1e-3, "bias (sign unknown)")
    axis_term("zero_g_offset_tc_mg_per_c", "bias_tc_g_per_c", 1e-3, "")
    axis_term("sensitivity_tolerance_pct", "scale_error", 1e-2, "")
    axis_term("sensitivity_tc_pct_per_c", "scale_tc_per_c", 1e-2, "")

    nl = fig("nonlinearity_pct_fs")
    nl_mg = fig("nonlinearity_mg")
    if nl_mg is not None:
        # An absolute figure per range, over +-span (default the full scale):
        # k2 = 2 NL / span^2 (a pure quadratic departs from its best line by k2 span^2 / 2).
        span_fig = fig("nonlinearity_span_g")
        span = (
            _aligned(span_fig, index)
            if span_fig is not None
            else (chosen if chosen is not None else 1.0)
        )
        nl_g = _aligned(nl_mg, index) * 1e-3
        kw["nonlinearity_g_per_g2"] = np.full(3, 2.0 * nl_g / span**2)
        notes.append(
            _describe("nonlinearity_mg", nl_mg)
            + f" -> k2 = 2 NL / span^2, NL = {nl_g * 1e3:g} mg over ±{span:g} g"
            + (f" (range ±{chosen:g} g)" if chosen is not None else "")
        )
    elif nl is not None:
        fs = chosen if chosen is not None else 1.0
        vals, two = _axes3(nl, part.axes)
        kw["nonlinearity_g_per_g2"] = 2.0 * vals * 1e-2 / fs
        notes.append(
            _describe("nonlinearity_pct_fs", nl) + f" -> k2 = 2 NL / FS, FS = {fs:g} g" + two
        )

    cross = fig("cross_axis_pct")
    mis = fig("misalignment_deg")
    rows = np.zeros(3)
    if cross is not None:
        v, two = _axes3(cross, part.axes)
        rows = np.maximum(rows, v * 1e-2)
        notes.append(_describe("cross_axis_pct", cross) + two)
    if mis is not None:
        v, two = _axes3(mis, part.axes)
        rows = np.maximum(rows, np.deg2rad(v))
        notes.append(_describe("misalignment_deg", mis) + two)
    if cross is not None or mis is not None:
        kw["misalignment"] = rows[:, None] * (1.0 - np.eye(3))

    nd = fig("noise_density_ug_per_rthz")
    rms = fig("noise_rms_mg")
    vrw = fig("velocity_random_walk_mps_per_rth")
    if nd is not None:
        vals, two = _axes3(nd, part.axes)
        kw["noise_density_g_per_rthz"] = vals * 1e-6
        notes.append(_describe("noise_density_ug_per_rthz", nd) + two)
    elif rms is not None:
        vals, two = _axes3(rms, part.axes)
        kw["noise_rms_g"] = vals * 1e-3
        notes.append(_describe("noise_rms_mg", rms) + " used at its own bandwidth" + two)
    elif vrw is not None:
        vals, two = _axes3(vrw, part.axes)
        # Allan sigma = N / sqrt(tau) (IEEE 952) = ND_one-sided / sqrt(2 tau).
        kw["noise_density_g_per_rthz"] = vals / 60.0 / _MPS2_PER_G * math.sqrt(2.0)
        notes.append(_describe("velocity_random_walk_mps_per_rth", vrw) + " as white noise" + two)

    bi = fig("bias_instability_ug")
    if bi is not None:
        vals, two = _axes3(bi, part.axes)
        kw["bias_instability_g"] = vals * 1e-6 / BIAS_INSTABILITY_FACTOR
        notes.append(
            _describe("bias_instability_ug", bi) + " (Allan floor; B = floor / 0.664)" + two
        )

    op = fig("operating_temperature_c")
    if op is not None and isinstance(op.value, tuple):
        if not op.value[0] <= temperature_c <= op.value[1]:
            notes.append(
                f"temperature {temperature_c:g} degC is outside the operating range "
                f"{list(op.value)} degC"
            )

    for key in part.missing():
        if key == "noise_density_ug_per_rthz" and vrw is not None:
            continue
        notes.append(f"absent: {key} (not in the datasheet: treated as 0)")
    notes.append(
        "absent: acceleration random walk K (Allan +1/2 slope; no datasheet gives it: treated as 0)"
    )
    if part.axes == 2:
        notes.append("two-axis part: modelled as a triad whose z axis copies the worse axis")

    return SensorModel(
        name=part.name,
        temperature_c=temperature_c,
        averaging_s=averaging_s,
        notes=tuple(notes),
        **kw,
    )
