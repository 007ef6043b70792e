"""``inclino requirements``: the largest sensor errors that still meet a tilt accuracy."""

from __future__ import annotations

import math

import click

from ..design.budget import Envelope
from ..design.selection import requirements
from ._options import emit_json
from ._sensor_options import envelope_options

__all__ = ["command"]


@click.command("requirements")
@envelope_options
@click.option(
    "--accuracy",
    "accuracy_deg",
    type=click.FloatRange(0, min_open=True),
    required=True,
    help="Target: pitch and roll error both within DEG.",
)
@click.option(
    "--bandwidth",
    "bandwidth_hz",
    type=click.FloatRange(0, min_open=True),
    default=None,
    help="Express the noise limit as a density at this bandwidth (Hz).",
)
@click.option(
    "--averaging",
    "averaging_s",
    type=click.FloatRange(0, min_open=True),
    default=None,
    help="... or for readings averaged over S seconds.",
)
@click.option(
    "--json",
    "as_json",
    is_flag=True,
    help="Print JSON: {bias_g, noise_g, scale_error, misalignment_rad, ...}.",
)
def command(
    pitch_range_deg: float,
    roll_range_deg: float,
    temperature_c: tuple[float, float],
    confidence: float,
    combine: str,
    pitch_formula: str,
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
    envelope = Envelope(
        pitch_max_rad=math.radians(pitch_range_deg),
        roll_max_rad=math.radians(roll_range_deg),
        temperature_min_c=temperature_c[0],
        temperature_max_c=temperature_c[1],
    )
    req = requirements(
        envelope,
        math.radians(accuracy_deg),
        confidence=confidence,
        combine=combine,  # type: ignore[arg-type]
        pitch_formula=pitch_formula,  # type: ignore[arg-type]
        bandwidth_hz=bandwidth_hz,
        averaging_s=averaging_s,
    )
    data = req.to_dict()
    if as_json:
        emit_json(data)
        return
    sh = req.shared
    click.echo(
        f"target {accuracy_deg:g} deg over |pitch| <= {pitch_range_deg:g} deg, "
        f"|roll| <= {roll_range_deg:g} deg; {combine} case, noise at {confidence:g}; "
        f"{pitch_formula} pitch"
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
    if temperature_c[0] != temperature_c[1]:
        click.echo(
            f"bias and scale limits are totals at every temperature of "
            f"{temperature_c[0]:g}..{temperature_c[1]:g} degC (initial error plus drift)"
        )
