"""The user's calibration section: its fields, its matrix M and bias b."""

from __future__ import annotations

import numpy as np

from ..document import Section, Table
from ..study import Study

__all__ = ["render"]


def render(study: Study) -> Section | None:
    """The calibration JSON given (none without one)."""
    cal = study.calibration
    path = study.inputs.calibration
    if cal is None or path is None:
        return None
    d = cal.to_dict()
    rows = tuple((k, str(v)) for k, v in d.items() if not isinstance(v, (dict, list)))
    mat = np.asarray(d["matrix"], dtype=np.float64)
    bias = np.asarray(d["bias"], dtype=np.float64)
    mrows = tuple((f"row {i + 1}", *map(float, mat[i]), float(bias[i])) for i in range(3))
    return Section(
        "calibration",
        "Your calibration",
        (f"Calibration {path.name}: a_cal = M (a_raw - b).",),
        (
            Table("calibration-summary", "Calibration: fields", ("field", "value"), rows),
            Table(
                "calibration-matrix",
                "Calibration: matrix M and bias b",
                ("", "M[:,1]", "M[:,2]", "M[:,3]", f"b ({d.get('unit_in')})"),
                mrows,
            ),
        ),
    )
