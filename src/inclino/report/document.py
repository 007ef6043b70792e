"""What a report holds: sections of text, figures and tables, each with the data behind it.

Pure data (frozen dataclasses); :mod:`inclino.report.html` renders it, and
:mod:`inclino.report.write` writes it with the CSV/JSON files beside it. Every string here
is plain text supplied by a user or a computation: the renderer escapes all of it.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from ..io.atomic import atomic_output, write_text_atomic
from ..io.jsonio import dumps

__all__ = [
    "CsvData",
    "Item",
    "Figure",
    "Report",
    "Section",
    "Table",
    "safe_name",
]

_NAME_RE = re.compile(r"[^A-Za-z0-9._-]+")


def safe_name(name: str) -> str:
    """A file-name-safe, HTML-id-safe form of ``name`` (letters, digits, ``._-``)."""
    out = _NAME_RE.sub("-", name).strip("-.")
    return out or "item"


@runtime_checkable
class CsvData(Protocol):
    """Anything that can write itself as CSV (e.g. :class:`inclino.paper.FigureData`)."""

    def to_csv(self, path: Path) -> None: ...


def _cell(value: Any) -> str:
    """The text of one table cell: numbers to 4 significant digits, NaN as an em dash."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "\u2014"
        if value == 0.0:
            return "0"
        if abs(value) >= 1e5 or abs(value) < 1e-3:
            return f"{value:.4g}"
        return f"{value:.4g}" if abs(value) < 1 else f"{value:.5g}"
    if value is None:
        return ""
    return str(value)


@dataclass(frozen=True)
class Table:
    """A table: ``columns`` names and ``rows`` of cells (numbers or text).

    Attributes
    ----------
    name : str
        File stem of the CSV written beside the report (made file-safe).
    title : str
    columns : tuple of str
        Header, units in the names (e.g. ``"pitch (deg)"``).
    rows : tuple of tuple
        Cells: int, float (shown to 4-5 significant digits, written in full to CSV),
        bool, str or None.
    caption : str
        One paragraph under the table.
    """

    name: str
    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    caption: str = ""

    def __post_init__(self) -> None:
        for i, row in enumerate(self.rows):
            if len(row) != len(self.columns):
                raise ValueError(
                    f"table {self.name!r}: row {i} has {len(row)} cells, "
                    f"expected {len(self.columns)}"
                )

    def text_rows(self) -> list[list[str]]:
        """Rows as display text."""
        return [[_cell(c) for c in row] for row in self.rows]

    def to_csv(self, path: Path) -> None:
        """Write the header and rows (floats in full precision, ``repr``)."""
        with atomic_output(path, "w", force=True, newline="") as fh:  # never half-written
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(self.columns)
            for row in self.rows:
                w.writerow(
                    ["" if c is None else (repr(c) if isinstance(c, float) else c) for c in row]
                )


@dataclass(frozen=True)
class Figure:
    """A figure: an image and the data it was drawn from.

    Attributes
    ----------
    name : str
        File stem of the data file(s) written beside the report.
    title : str
    svg : str or None
        Inline SVG markup (from :func:`inclino.report.images.figure_svg`), or
    png_base64 : str or None
        a base64 PNG (one of the two is required).
    data : CsvData or None
        Written as ``<name>.csv``.
    data_json : mapping or None
        Written as ``<name>.json`` (for data that is not a table).
    caption : str
    """

    name: str
    title: str
    svg: str | None = None
    png_base64: str | None = None
    data: CsvData | None = None
    data_json: Mapping[str, Any] | None = None
    caption: str = ""

    def __post_init__(self) -> None:
        if (self.svg is None) == (self.png_base64 is None):
            raise ValueError(f"figure {self.name!r}: give exactly one of svg and png_base64")


Item = Figure | Table


@dataclass(frozen=True)
class Section:
    """One section: a title, paragraphs of plain text, then figures and tables in order.

    ``highlights`` are (label, value) pairs of headline results, gathered into the report's
    summary; ``lead`` are plain sentences, each with the setting it holds for, gathered
    into the report's first screen (the answer before the detail).
    """

    key: str
    title: str
    paragraphs: tuple[str, ...] = ()
    items: tuple[Item, ...] = ()
    highlights: tuple[tuple[str, str], ...] = ()
    lead: tuple[str, ...] = ()


@dataclass(frozen=True)
class Report:
    """A whole report.

    Attributes
    ----------
    title, subtitle : str
    sections : tuple of Section
    inputs : tuple of (str, str)
        What the report was made from (shown at the top, written to ``report.json``).
    skipped : tuple of (str, str)
        Sections not made, with the reason (none from :func:`build_study_report`).
    summary : tuple of (str, str)
        Headline results (shown at the top).
    version : str
        inclino's version.
    lead : tuple of str
        The answer in plain sentences, shown first (before the inputs and the summary).
    """

    title: str
    sections: tuple[Section, ...]
    subtitle: str = ""
    inputs: tuple[tuple[str, str], ...] = ()
    skipped: tuple[tuple[str, str], ...] = ()
    summary: tuple[tuple[str, str], ...] = ()
    version: str = ""
    lead: tuple[str, ...] = ()

    def figures(self) -> list[Figure]:
        """Every figure, in order."""
        return [it for s in self.sections for it in s.items if isinstance(it, Figure)]

    def tables(self) -> list[Table]:
        """Every table, in order."""
        return [it for s in self.sections for it in s.items if isinstance(it, Table)]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready outline: inputs, summary, skipped, and each section's item names."""
        return {
            "title": self.title,
            "subtitle": self.subtitle,
            "version": self.version,
            "inputs": dict(self.inputs),
            "answer": list(self.lead),
            "summary": dict(self.summary),
            "skipped": dict(self.skipped),
            "sections": [
                {
                    "key": s.key,
                    "title": s.title,
                    "figures": [it.name for it in s.items if isinstance(it, Figure)],
                    "tables": [it.name for it in s.items if isinstance(it, Table)],
                }
                for s in self.sections
            ],
        }


def _unique(names: Sequence[str]) -> None:
    seen: set[str] = set()
    for n in names:
        if n in seen:
            raise ValueError(f"two report items are named {n!r}: names must be unique")
        seen.add(n)


def check_names(report: Report) -> None:
    """Raise ValueError when two items share a (file-safe) name."""
    _unique([safe_name(it.name) for s in report.sections for it in s.items])


def dump_json(data: Mapping[str, Any], path: Path) -> None:
    """Write ``data`` as indented JSON (NaN written as null)."""

    write_text_atomic(path, dumps(data) + "\n", force=True)
