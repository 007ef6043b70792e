"""``inclino budget``: one sensor's error budget over an envelope, as a table and a figure."""

from __future__ import annotations

import math
from pathlib import Path

import click

from ..assumptions import Assumptions
from ..design.budget import Envelope, error_budget, plot_budget
from ..io.atomic import atomic_path, check_output
from ..sensor.io import load_sensor
from ._options import emit_json, format_table
from ._sensor_options import envelope_options

__all__ = ["command"]

_COLUMNS = (
    ("term", "term", ""),
    ("kind", "kind", ""),
    ("pitch_error_deg", "pitch (deg)", ".4f"),
    ("roll_error_deg", "roll (deg)", ".4f"),
)


@click.command("budget")
@click.option(
    "--sensor",
    required=True,
    metavar="NAME|FILE.toml",
    help="A catalog part's name or a sensor-model file.",
)
@envelope_options
@click.option(
    "--bandwidth",
    "bandwidth_hz",
    type=click.FloatRange(0, 1e9, min_open=True),
    default=None,
    help="Output bandwidth (Hz).",
)
@click.option(
    "--averaging",
    "averaging_s",
    type=click.FloatRange(0, 1e9, min_open=True),
    default=None,
    help="The MCU averages its samples over S seconds.",
)
@click.option(
    "--adc-bits",
    type=click.IntRange(2, 32),
    default=None,
    help="Catalog analog part: bits of the A/D converter (default 12).",
)
@click.option(
    "--figure",
    "figure_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write the budget's figure (PNG, SVG or PDF by suffix).",
)
@click.option(
    "--notes",
    "show_notes",
    is_flag=True,
    help="Also list how every figure of the part became a model term.",
)
@click.option("--force", is_flag=True, help="Replace --figure if it exists.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
def command(
    sensor: str,
    pitch_range_deg: float,
    roll_range_deg: float,
    temperature_c: tuple[float, float],
    confidence: float,
    combine: str,
    pitch_formula: str,
    bandwidth_hz: float | None,
    averaging_s: float | None,
    adc_bits: int | None,
    figure_path: Path | None,
    show_notes: bool,
    force: bool,
    as_json: bool,
) -> None:
    """Each error term's largest contribution to pitch and roll error over the envelope,
    and their sum (worst case) and root-sum-square, the noise at k sigma."""
    if figure_path is not None:  # before any work
        check_output(figure_path, force=force, inputs=(sensor,))
    options = {"bandwidth_hz": bandwidth_hz, "averaging_s": averaging_s, "adc_bits": adc_bits}
    model = load_sensor(sensor, **{k: v for k, v in options.items() if v is not None})
    envelope = Envelope(
        pitch_max_rad=math.radians(pitch_range_deg),
        roll_max_rad=math.radians(roll_range_deg),
        temperature_min_c=temperature_c[0],
        temperature_max_c=temperature_c[1],
    )
    budget = error_budget(model, envelope, confidence=confidence, pitch_formula=pitch_formula)  # type: ignore[arg-type]
    if figure_path is not None:
        with atomic_path(figure_path, force=force, inputs=(sensor,)) as tmp:
            plot_budget(budget, str(tmp))
    data = budget.to_dict()
    assumed = Assumptions.of_model(
        model,
        method=f"error budget, {combine} case, noise at k = {budget.k:.2f}",
        pitch_formula=pitch_formula,
        error_sign="magnitude (every term at its worst sign; measured - true)",
        temperature_c=temperature_c,
        extra=(
            (
                "envelope",
                f"|pitch| <= {pitch_range_deg:g} deg, |roll| <= {roll_range_deg:g} deg",
            ),
        ),
    )
    data["assumptions"] = assumed.to_dict()
    if show_notes or as_json:
        data["model_notes"] = list(model.notes)
    if as_json:
        emit_json(data)
        return
    rows = list(data["terms"])
    rows.append(
        {
            "term": "worst case",
            "kind": "sum",
            "pitch_error_deg": data["pitch_worst_deg"],
            "roll_error_deg": data["roll_worst_deg"],
        }
    )
    rows.append(
        {
            "term": "RSS",
            "kind": "rss",
            "pitch_error_deg": data["pitch_rss_deg"],
            "roll_error_deg": data["roll_rss_deg"],
        }
    )
    click.echo(
        f"{model.name}: |pitch| <= {pitch_range_deg:g} deg, |roll| <= {roll_range_deg:g}"
        f" deg, {temperature_c[0]:g}..{temperature_c[1]:g} degC, noise at k = "
        f"{budget.k:.2f}, {pitch_formula} pitch; dominant: {budget.dominant()}"
    )
    for line in assumed.lines():
        click.echo(line)
    click.echo(format_table(rows, _COLUMNS))
    notes = model.notes if show_notes else budget.notes
    for n in notes:
        click.echo(f"  note: {n}")
    if figure_path is not None:
        click.echo(f"figure: {figure_path}")
