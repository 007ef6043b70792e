"""inclino.io.rows: fill-value rows found, rows kept with every per-row column."""

from __future__ import annotations

import numpy as np

from inclino.io.recording import Recording
from inclino.io.rows import PER_ROW_COLUMNS, fill_rows, keep_rows


def test_fill_rows_are_exact_zeros_only() -> None:
    accel = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1e-12], [0.0, 0.0, 1.0], [-0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(fill_rows(accel), [True, False, False, True])


def test_keep_rows_keeps_every_per_row_column_alike() -> None:
    n = 5
    rec = Recording(
        accel=np.arange(3 * n, dtype=float).reshape(n, 3),
        unit="g",
        row=np.arange(2, 2 + n),
        t=np.arange(n) * 0.1,
        temperature_c=np.full(n, 25.0) + np.arange(n),
        extra={"label": np.array(list("abcde"))},
    )
    keep = np.array([True, False, True, True, False])
    out = keep_rows(rec, keep)
    np.testing.assert_array_equal(out.accel, rec.accel[keep])
    np.testing.assert_array_equal(out.row, [2, 4, 5])
    assert out.t is not None and out.temperature_c is not None
    np.testing.assert_allclose(out.t, [0.0, 0.2, 0.3])
    np.testing.assert_allclose(out.temperature_c, [25.0, 27.0, 28.0])
    np.testing.assert_array_equal(out.extra["label"], ["a", "c", "d"])
    assert out.position is None and out.unit == "g"
    assert set(PER_ROW_COLUMNS) >= {"t", "temperature_c", "position"}
