"""The fit section: the sensor's parameters fitted to each sweep, beside the injected ones."""

from __future__ import annotations

from typing import Any

from ..document import Section, Table
from ..study import Study

__all__ = ["render"]

_PARAGRAPH = (
    "The paper's experiment saw errors larger than its simulation and could not say "
    "why. Fitting the sensor's bias, scale error and misalignment (and the table's "
    "zero offsets) to the per-position readings can, where the protocol makes them "
    "visible: the pitch sweep at roll 0 cannot see a y bias, for example. Parameters "
    "that a protocol cannot identify are named and fixed, not guessed."
)


def render(study: Study) -> Section | None:
    """Fitted parameters and fit quality per protocol (none for a noiseless sensor)."""
    if study.fit is None:
        return None
    fits = {n: f.to_dict() for n, f in study.fit.fits.items()}
    injected = study.fit.injected
    names = list(next(iter(fits.values()))["parameters"])
    rows = []
    for k in names:
        row: list[Any] = [k, injected.get(k)]
        for d in fits.values():
            p = d["parameters"][k]
            row += [p["value"], p["std_error"], p["status"]]
        rows.append(tuple(row))
    cols = ["parameter", "injected"]
    for n in fits:
        cols += [f"{n}: fitted", f"{n}: std error", f"{n}: status"]
    qual = tuple(
        (n, d["reduced_chi2"], d["table_accuracy_deg"], ", ".join(d["not_identifiable"]) or "none")
        for n, d in fits.items()
    )
    return Section(
        "fit",
        "What the experiment can tell: the sensor's parameters fitted",
        (_PARAGRAPH,),
        (
            Table(
                "fit-parameters",
                "Fitted parameters against the injected ones",
                tuple(cols),
                tuple(rows),
                "Bias in g_n, scale error and misalignment dimensionless, table offsets in "
                "deg; 'injected' is the simulated sensor's own value (blank when unknown).",
            ),
            Table(
                "fit-quality",
                "Fit quality and identifiability",
                (
                    "protocol",
                    "reduced chi^2",
                    "table accuracy explaining it (deg)",
                    "not identifiable",
                ),
                qual,
            ),
        ),
        tuple(
            (
                f"fit ({n})",
                f"reduced chi^2 {d['reduced_chi2']:.2f}; not identifiable: "
                f"{', '.join(d['not_identifiable']) or 'none'}",
            )
            for n, d in fits.items()
        ),
    )
