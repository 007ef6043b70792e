"""``inclino demo``: the paper's whole study on the embedded default, as one HTML report."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import click

from ..demo import DEMO_SAMPLES, DemoResult, run_demo
from ..io.atomic import atomic_folder
from ..report.write import ReportFiles
from ._options import force_option, relocated

__all__ = ["command", "print_summary"]


def print_summary(result: DemoResult, *, what: str = "demo") -> None:
    """What was done and where it went, on stdout."""
    click.echo(f"{what}: {len(result.sections)} sections in {result.elapsed_s:.1f} s")
    for title in result.sections:
        click.echo(f"  made     {title}")
    for label, value in result.summary:
        click.echo(f"  {label}: {value}")
    click.echo(f"data: {len(result.files.data)} files in {result.files.html.parent / 'data'}/")
    click.echo(f"report: {result.files.html}")


@click.command("demo")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("build/demo"),
    show_default=True,
    help="Output directory.",
)
@click.option(
    "--samples",
    type=click.IntRange(min=100),
    default=DEMO_SAMPLES,
    show_default=True,
    help="Monte Carlo draws per attitude.",
)
@click.option(
    "--seed",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Seed of every random step.",
)
@force_option
def command(out_dir: Path, samples: int, seed: int, force: bool) -> None:
    """The paper's study end to end (ADXL325, the paper's settings) as one HTML report.

    Writes OUT/report.html (self-contained: open it in any browser, offline), OUT/report.json
    and the CSV/JSON behind every figure and table in OUT/data/. Progress goes to stderr.
    """
    with atomic_folder(out_dir, force=force) as tmp:  # checked before any work
        result = run_demo(
            tmp,
            samples=samples,
            rng=seed,
            progress=lambda msg: click.echo(f"  {msg} ...", err=True),
        )
    f = result.files
    html, outline, *data = relocated([f.html, f.outline, *f.data], tmp, out_dir)
    print_summary(replace(result, files=ReportFiles(html=html, outline=outline, data=tuple(data))))
