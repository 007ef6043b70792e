"""``inclino requirements``: the largest sensor errors that still meet a tilt accuracy."""

from __future__ import annotations

import math

import click

from ..design.selection import requirements
from ._options import emit_json, json_option
from ._sensor_options import EnvelopeArgs, accuracy_option, envelope_options, output_rate_options

__all__ = ["command"]


@click.command("requirements")
@envelope_options
@accuracy_option
@output_rate_options(
    bandwidth_help="Express the noise limit as a density at this bandwidth (Hz).",
    averaging_help="... or for readings averaged over S seconds.",
)
@json_option("Print JSON: {bias_g, noise_g, scale_error, misalignment_rad, ...}.")
def command(
    envelope: EnvelopeArgs,
    accuracy_deg: float,
    bandwidth_hz: float | None,
    averaging_s: float | None,
    as_json: bool,
) -> None:
    """The largest bias, noise, scale error and misalignment (the same on every axis) that
    still meet the target over the envelope: each alone, and each with an equal share of
    the target when all four are present (1/4 of it for the worst case, 1/2 for RSS).

    Noise is the standard deviation of one reading (after the MCU's averaging), taken at
    the confidence's k sigma. Bias and scale limits are totals: the initial error plus its
    drift anywhere in the --temperature range.
    """
    req = requirements(
        envelope.envelope(),
        math.radians(accuracy_deg),
        confidence=envelope.confidence,
        combine=envelope.combine,  # type: ignore[arg-type]
        pitch_formula=envelope.pitch_formula,  # type: ignore[arg-type]
        bandwidth_hz=bandwidth_hz,
        averaging_s=averaging_s,
    )
    data = req.to_dict()
    if as_json:
        emit_json(data)
        return
    sh = req.shared
    click.echo(
        f"target {accuracy_deg:g} deg over {envelope.describe()}; {envelope.combine} case, "
        f"noise at {envelope.confidence:g}; {envelope.pitch_formula} pitch"
    )
    click.echo(f"{'term':<14}{'alone':>14}{'all four':>14}")
    click.echo(f"{'bias':<14}{req.bias_g * 1e3:>11.3f} mg{sh['bias_g'] * 1e3:>11.3f} mg")
    click.echo(f"{'noise (1 sd)':<14}{req.noise_g * 1e3:>11.3f} mg{sh['noise_g'] * 1e3:>11.3f} mg")
    click.echo(
        f"{'scale error':<14}{req.scale_error * 100:>12.3f} %{sh['scale_error'] * 100:>12.3f} %"
    )
    click.echo(
        f"{'misalignment':<14}{math.degrees(req.misalignment_rad):>10.4f} deg"
        f"{math.degrees(sh['misalignment_rad']):>10.4f} deg"
    )
    if req.noise_density_ug_per_rthz is not None:
        click.echo(f"noise alone as a density: {req.noise_density_ug_per_rthz:.1f} ug/sqrt(Hz)")
    click.echo(f"all four together predict {sh['combined_error_deg']:.4f} deg")
    t_min, t_max = envelope.temperature_c
    if t_min != t_max:
        click.echo(
            f"bias and scale limits are totals at every temperature of "
            f"{t_min:g}..{t_max:g} degC (initial error plus drift)"
        )
