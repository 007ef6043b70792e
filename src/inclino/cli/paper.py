"""``inclino paper``: the paper's Figs 3-6 with ``exact`` and Monte Carlo beside them."""

from __future__ import annotations

from pathlib import Path

import click

from ..io.atomic import atomic_folder
from ..paper import write_paper_figures
from ._options import force_option, relocated

__all__ = ["command"]


@click.command("paper")
@click.option(
    "--out",
    "out_dir",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("build/paper"),
    show_default=True,
    help="Output directory.",
)
@click.option(
    "--samples",
    type=click.IntRange(min=2),
    default=20_000,
    show_default=True,
    help="Monte Carlo draws per attitude.",
)
@click.option(
    "--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Monte Carlo seed."
)
@force_option
def command(out_dir: Path, samples: int, seed: int, force: bool) -> None:
    """Reproduce the paper's simulation (Figs 3-6) as PNG, SVG and the CSV behind each."""
    with atomic_folder(out_dir, force=force) as tmp:  # checked before any work
        written = write_paper_figures(
            tmp,
            samples=samples,
            rng=seed,
            progress=lambda msg: click.echo(f"  {msg} ...", err=True),
            force=True,
        )
    written = relocated(written, tmp, out_dir)
    click.echo(
        "reproduces the paper: N(0.012 g, 0.001 g) per axis, asin pitch (Eq. 3); Figs 3 and 5 "
        "in the paper's sign (true - measured), the CSVs' columns likewise; the asin/atan2 "
        "figure on a log axis"
    )
    click.echo(f"wrote {len(written)} files to {out_dir}/")
    for p in written:
        if p.suffix == ".png":
            click.echo(f"  {p}")
