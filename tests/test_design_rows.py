"""inclino.design.rows: tilt error statistics as rows in degrees, in a named sign."""

from __future__ import annotations

import math

import numpy as np
import pytest

from inclino.assumptions import MEASURED_MINUS_TRUE, PAPER_SIGN
from inclino.design.propagation import TiltErrorStats
from inclino.design.rows import stats_rows


def _stats(*, paper_sign: bool, mc: bool = False) -> TiltErrorStats:
    mean = np.radians([[0.5], [-0.25]])
    std = np.radians([[0.1], [0.2]])
    return TiltErrorStats(
        pitch_mean_rad=mean,
        pitch_std_rad=std,
        roll_mean_rad=2 * mean,
        roll_std_rad=2 * std,
        pitch_roll_cov_rad2=np.zeros((2, 1)),
        method="paper" if paper_sign else "exact",
        paper_sign=paper_sign,
        n_samples=np.array([[100], [99]]) if mc else None,
        pitch_mean_se_rad=std / 10 if mc else None,
        pitch_std_se_rad=std / 20 if mc else None,
        roll_mean_se_rad=std / 10 if mc else None,
        roll_std_se_rad=std / 20 if mc else None,
    )


def test_rows_in_degrees_in_the_stats_own_sign() -> None:
    pitch, roll = np.array([[10.0], [20.0]]), np.array([[0.0], [5.0]])
    rows = stats_rows(pitch, roll, _stats(paper_sign=False))
    assert [(r["pitch_deg"], r["roll_deg"]) for r in rows] == [(10.0, 0.0), (20.0, 5.0)]
    assert rows[0]["pitch_error_mean_deg"] == pytest.approx(0.5)
    assert rows[1]["roll_error_mean_deg"] == pytest.approx(-0.5)
    assert rows[1]["pitch_error_std_deg"] == pytest.approx(0.2)
    assert all(r["error_sign"] == MEASURED_MINUS_TRUE for r in rows)
    assert "n" not in rows[0] and "pitch_error_mean_se_deg" not in rows[0]


def test_sign_flipped_both_ways_the_std_never() -> None:
    pitch, roll = np.array([[10.0], [20.0]]), np.zeros((2, 1))
    paper = _stats(paper_sign=True)
    mmt = stats_rows(pitch, roll, paper, paper_sign=False)
    assert mmt[0]["pitch_error_mean_deg"] == pytest.approx(-0.5)
    assert mmt[0]["pitch_error_std_deg"] == pytest.approx(0.1)
    assert mmt[0]["error_sign"] == MEASURED_MINUS_TRUE
    own = stats_rows(pitch, roll, paper)
    assert own[0]["pitch_error_mean_deg"] == pytest.approx(0.5)
    assert own[0]["error_sign"] == PAPER_SIGN
    back = stats_rows(pitch, roll, _stats(paper_sign=False), paper_sign=True)
    assert back[1]["roll_error_mean_deg"] == pytest.approx(0.5)


def test_monte_carlo_rows_carry_n_and_standard_errors() -> None:
    rows = stats_rows(np.zeros((2, 1)), np.zeros((2, 1)), _stats(paper_sign=False, mc=True))
    assert [r["n"] for r in rows] == [100, 99]
    assert rows[1]["pitch_error_mean_se_deg"] == pytest.approx(0.02)
    assert rows[1]["roll_error_std_se_deg"] == pytest.approx(0.01)
    assert all(isinstance(v, float) for k, v in rows[0].items() if k.endswith("_deg"))
    assert math.isfinite(rows[0]["pitch_error_std_se_deg"])
