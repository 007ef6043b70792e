"""The sensor section: the error models at rest and the catalog part's datasheet figures."""

from __future__ import annotations

from ...sensor.catalog import PartSpec
from ...units import G_N_MPS2
from ..compute.sensor import ErrorAtRest
from ..document import Figure, Section, Table
from ..study import Study

__all__ = ["render"]

_AT_REST_COLUMNS = ("axis", "mean error (mg)", "noise std (mg)")


def _rows(terms: tuple[ErrorAtRest, ...]) -> tuple[tuple[str, float, float], ...]:
    return tuple((t.axis, t.mean_error_mg, t.noise_std_mg) for t in terms)


def _part_table(part: PartSpec) -> Table:
    rows = []
    for key, fig in part.figures.items():
        value = (
            ", ".join(f"{v:g}" for v in fig.value)
            if isinstance(fig.value, tuple)
            else f"{fig.value:g}"
        )
        rows.append(
            (
                key,
                value,
                fig.unit,
                fig.kind,
                fig.condition or "",
                f"{fig.source} [{fig.source_kind}]",
            )
        )
    missing = part.missing()
    return Table(
        "part-figures",
        f"{part.name}: datasheet figures with their sources",
        ("figure", "value", "unit", "kind", "condition", "source"),
        tuple(rows),
        (
            "Figures the error budget needs that the catalog lacks for this part: "
            + ", ".join(missing)
            + "."
        )
        if missing
        else "The catalog has every figure the error budget needs for this part.",
    )


def render(study: Study) -> Section | None:
    """The error model's and the experiment's sensor's error at rest; the part's figures."""
    s = study.sensor
    if s is None:
        return None
    inp = study.inputs
    items: list[Figure | Table] = []
    paragraphs = [
        f"Error model of the paper's simulation (Figs 3-6): {inp.error_label}.",
        "Its mean error (bias) and noise at rest, level, as the paper's model sees them "
        "(angle error = measured - true, except where a figure says it follows the paper).",
    ]
    items.append(
        Table(
            "sensor-error",
            "Accelerometer error at rest, level",
            _AT_REST_COLUMNS,
            _rows(s.error_at_rest),
            f"mg = 1e-3 g_n ({G_N_MPS2:g} m/s^2). From the error source's mean_reading and "
            "noise_covariance at a = (0, 0, 1 g).",
        )
    )
    if s.sensor_at_rest is not None:
        paragraphs.append(
            f"Sensor of the turntable experiment and its calibration: "
            f"{inp.sensor_label or 'a sensor model'}."
        )
        items.append(
            Table(
                "test-sensor-error",
                "The experiment's sensor at rest, level",
                _AT_REST_COLUMNS,
                _rows(s.sensor_at_rest),
                "Mean error includes every deterministic term of the model at a = (0, 0, 1 g) "
                "(bias, scale error, misalignment, quantisation).",
            )
        )
        if s.sensor_notes:
            items.append(
                Table(
                    "test-sensor-notes",
                    "How the sensor model was made",
                    ("note",),
                    tuple((n,) for n in s.sensor_notes),
                    "From the catalog part's figures: what each term is and "
                    "where it comes from; absent figures are named.",
                )
            )
    if s.part is not None:
        part = s.part
        paragraphs.append(
            f"{part.name} ({part.maker}, {part.kind}, {part.interface}); datasheet: "
            f"{part.datasheet.title}, {part.datasheet.revision}."
            + (f" {part.notes}" if part.notes else "")
        )
        items.append(_part_table(part))
    return Section("sensor", "The sensor", tuple(paragraphs), tuple(items))
