"""The computing half of a study report: each module builds one part of a
:class:`~inclino.report.study.Study` (a frozen, typed result) by calling the public
functions of the models, design and workflow packages. Nothing here draws: no module of
this package imports matplotlib, and every random draw and fit of a report is made here.

Modules: :mod:`.sensor` (error models at rest, the catalog part), :mod:`.paper` (Figs 3-6),
:mod:`.noise` (Allan deviation), :mod:`.recording` (the user's recording),
:mod:`.experiment` (virtual turntable, fit, calibration and compensation),
:mod:`.selection` (the catalog against the target, the user's part).
"""
