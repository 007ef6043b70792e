"""Self-contained HTML reports of an inclinometer study, with the data behind every item.

A report is made in two steps. :func:`build_study` computes every result from
:class:`StudyInputs` (the models' and workflows' public functions, in
:mod:`inclino.report.compute`) into a frozen :class:`Study`; :func:`render_study_report`
draws it: each section of :mod:`inclino.report.sections` renders its part of the study
into a :class:`Section` of :class:`Figure` and :class:`Table` items (pure data), computing
nothing. :func:`build_study_report` is both steps. :func:`render_html` makes one HTML page
with every figure inline (SVG, text as paths) and no network reference, responsive and
printable, every string escaped; :func:`write_report` writes it as ``report.html`` with
``report.json`` and ``data/*.csv`` (or ``.json``) beside it.

May import every lower layer (foundation, models, design, workflows); nothing but the
commands imports it.
"""

from __future__ import annotations

from .compose import build_study_report, render_study_report, with_run_time
from .document import Figure, Report, Section, Table, safe_name
from .html import render_html
from .images import figure_png_base64, figure_svg
from .inputs import StudyInputs
from .sections import SECTION_BUILDERS, SectionBuilder, build_sections, render_sections
from .study import SECTION_KEYS, Study, build_study
from .write import ReportFiles, write_report

__all__ = [
    "Figure",
    "Report",
    "ReportFiles",
    "SECTION_BUILDERS",
    "SECTION_KEYS",
    "Section",
    "SectionBuilder",
    "Study",
    "StudyInputs",
    "Table",
    "build_sections",
    "build_study",
    "build_study_report",
    "figure_png_base64",
    "figure_svg",
    "render_html",
    "render_sections",
    "render_study_report",
    "safe_name",
    "with_run_time",
    "write_report",
]
