"""``inclino catalog``: the parts of the catalog, what each lacks, and one part's sources."""

from __future__ import annotations

from typing import Any

import click

from ..sensor.catalog import BUDGET_FIGURES, FIGURE_KEYS, Catalog, Figure, PartSpec, load_catalog
from ._options import emit_json

__all__ = ["command", "part_summary"]

_TERM_OF_KEY = {keys[0]: term for term, keys in BUDGET_FIGURES.items()}

_LIST_COLUMNS = (
    ("name", "part"),
    ("maker", "maker"),
    ("kind", "kind"),
    ("axes", "axes"),
    ("range", "range (±g)"),
    ("noise", "noise (µg/√Hz)"),
    ("lacks", "lacks (budget figures not found)"),
)

_FILE_OPTION = click.option(
    "--file",
    "catalog_path",
    type=click.Path(dir_okay=False),
    default=None,
    help="Read this catalog file instead of the packaged one (e.g. to check a new part).",
)
_JSON_OPTION = click.option("--json", "as_json", is_flag=True, help="Print JSON for scripts.")


def _table(rows: list[dict[str, Any]], columns: tuple[tuple[str, str], ...]) -> str:
    """Plain-text table, text left-aligned (part names, sources), "-" for an absent cell."""
    cells = [[h for _, h in columns]]
    cells += [["-" if r.get(k) in (None, "") else str(r[k]) for k, _ in columns] for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(columns))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _fmt_value(value: float | tuple[float, ...], key: str = "") -> str:
    """``a..b`` for a [min, max] interval, ``x/y/z`` for per-axis or per-range lists."""
    if isinstance(value, tuple):
        sep = ".." if key in FIGURE_KEYS and FIGURE_KEYS[key].shape == "interval" else "/"
        return sep.join(f"{v:g}" for v in value)
    return f"{value:g}"


def part_summary(part: PartSpec) -> dict[str, Any]:
    """One row of ``inclino catalog --json``: identity, datasheet and what the part lacks."""
    return {
        "name": part.name,
        "maker": part.maker,
        "kind": part.kind,
        "interface": part.interface,
        "axes": part.axes,
        "datasheet": part.datasheet.to_dict(),
        "figures": sorted(part.figures),
        "missing": list(part.missing()),
    }


def _row(part: PartSpec) -> dict[str, Any]:
    rng = part.figure("range_g")
    nd = part.figure("noise_density_ug_per_rthz")
    lacks = [_TERM_OF_KEY.get(k, k) for k in part.missing()]
    return {
        "name": part.name,
        "maker": part.maker,
        "kind": part.kind,
        "axes": part.axes,
        "range": _fmt_value(rng.value) if rng else None,
        "noise": _fmt_value(nd.value) if nd else None,
        "lacks": ", ".join(lacks) if lacks else "(complete)",
    }


def _load(path: str | None) -> Catalog:
    return load_catalog(path)


@click.group("catalog", invoke_without_command=True)
@_JSON_OPTION
@_FILE_OPTION
@click.pass_context
def command(ctx: click.Context, as_json: bool, catalog_path: str | None) -> None:
    """List the catalog's accelerometer parts and the budget figures each lacks.

    A figure the datasheet does not give is absent, never guessed; "lacks" names the
    error-budget terms (noise, offset, offset_tc, sensitivity_tolerance, sensitivity_tc,
    cross_axis, nonlinearity, resolution) with no figure. `inclino catalog show NAME`
    prints one part with the source of every number.
    """
    ctx.ensure_object(dict)
    ctx.obj["catalog_path"] = catalog_path
    if ctx.invoked_subcommand is not None:
        return
    catalog = _load(catalog_path)
    if as_json:
        emit_json([part_summary(p) for p in catalog.values()])
        return
    click.echo(_table([_row(p) for p in catalog.values()], _LIST_COLUMNS))
    click.echo(f"\n{len(catalog)} parts; `inclino catalog show NAME` for one part's sources.")


def _figure_line(key: str, fig: Figure) -> dict[str, Any]:
    where = fig.source if fig.source_kind == "datasheet" else f"[{fig.source_kind}] {fig.source}"
    return {
        "key": key,
        "value": _fmt_value(fig.value, key),
        "unit": fig.unit,
        "kind": fig.kind,
        "condition": fig.condition or "",
        "source": where,
    }


@command.command("show")
@click.argument("name")
@_JSON_OPTION
@_FILE_OPTION
@click.pass_context
def show(ctx: click.Context, name: str, as_json: bool, catalog_path: str | None) -> None:
    """Show one part (NAME: case and punctuation ignored) with the source of every figure."""
    path = catalog_path or (ctx.obj or {}).get("catalog_path")
    part = _load(path).get(name)
    if as_json:
        emit_json(part.to_dict())
        return
    ds = part.datasheet
    click.echo(f"{part.name}  ({part.maker}, {part.kind}, {part.axes} axes, {part.interface})")
    click.echo(f"datasheet: {ds.title}, {ds.revision}")
    if part.notes:
        click.echo(f"notes: {part.notes}")
    lines = [_figure_line(k, f) for k, f in part.figures.items()]
    cols = (
        ("key", "figure"),
        ("value", "value"),
        ("unit", "unit"),
        ("kind", "kind"),
        ("condition", "condition"),
        ("source", "source"),
    )
    click.echo("")
    click.echo(_table(lines, cols))
    notes = [(k, f.note) for k, f in part.figures.items() if f.note]
    if notes:
        click.echo("\nfigure notes:")
        for k, note in notes:
            click.echo(f"  {k}: {note}")
    lacks = part.missing()
    click.echo(
        "\nlacks (not in the documents consulted): "
        + (", ".join(f"{_TERM_OF_KEY[k]} ({k})" for k in lacks) if lacks else "nothing")
    )
