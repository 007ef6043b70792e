"""Write a report: ``report.html``, ``report.json`` and the data behind every item in ``data/``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..io.atomic import write_text_atomic
from .document import Figure, Report, Table, check_names, dump_json, safe_name
from .html import render_html

__all__ = ["ReportFiles", "check_report_folder", "write_report"]


def check_report_folder(out_dir: Path, *, force: bool) -> None:
    """Refuse (InputError) a folder that already holds a report, unless ``force``."""
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: is a file; give a folder for the report")
    if not force and any((out_dir / n).exists() for n in ("report.html", "report.json")):
        raise InputError(
            f"{out_dir}: already holds a report; use --force to replace it (or "
            "choose another --out)"
        )


@dataclass(frozen=True)
class ReportFiles:
    """Where a written report went.

    Attributes
    ----------
    html : Path
        The self-contained page.
    outline : Path
        ``report.json``: inputs, summary, skipped sections, item names, data files.
    data : tuple of Path
        One CSV (or JSON) per figure and table, under ``data/``.
    """

    html: Path
    outline: Path
    data: tuple[Path, ...]


def write_report(report: Report, out_dir: Path, *, force: bool = True) -> ReportFiles:
    """Write ``report`` into ``out_dir`` (created if needed); return the paths.

    Files: ``report.html``, ``report.json``, and ``data/<item>.csv`` (figures also
    ``data/<item>.json`` where they carry JSON data), each written atomically
    (:mod:`inclino.io.atomic`). Existing files of the same names are replaced (with
    ``force=False``, a folder that already holds a report is refused); other files are
    left alone.
    """
    check_report_folder(out_dir, force=force)
    check_names(report)
    out_dir.mkdir(parents=True, exist_ok=True)
    data_dir = out_dir / "data"
    data_dir.mkdir(exist_ok=True)
    written: list[Path] = []
    for sec in report.sections:
        for item in sec.items:
            stem = safe_name(item.name)
            if isinstance(item, Table):
                item.to_csv(data_dir / f"{stem}.csv")
                written.append(data_dir / f"{stem}.csv")
            elif isinstance(item, Figure):
                if item.data is not None:
                    item.data.to_csv(data_dir / f"{stem}.csv")
                    written.append(data_dir / f"{stem}.csv")
                if item.data_json is not None:
                    dump_json(item.data_json, data_dir / f"{stem}.json")
                    written.append(data_dir / f"{stem}.json")
    html = out_dir / "report.html"
    write_text_atomic(html, render_html(report), force=True)
    outline = out_dir / "report.json"
    d = report.to_dict()
    d["files"] = {"html": html.name, "data": [f"data/{p.name}" for p in written]}
    dump_json(d, outline)
    return ReportFiles(html=html, outline=outline, data=tuple(written))
