"""The turntable experiment: protocols, the virtual turntable, the analysis against the model."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from inclino.errors import InputError
from inclino.experiment import (
    Turntable,
    analyze_recording,
    get_protocol,
    load_protocol,
    paper_pitch,
    paper_roll,
    position_stats,
    simulate_recording,
)
from inclino.experiment.figures import experiment_figures, write_experiment_figures
from inclino.io.recording import EXPERIMENT_COLUMNS, iter_recording, read_recording
from inclino.sensor.error_source import GaussianAccelError
from inclino.tilt import gravity_body

# --------------------------------------------------------------------------- protocols


def test_paper_protocols_are_the_papers() -> None:
    pp = paper_pitch()
    np.testing.assert_allclose(pp.pitch_deg, np.arange(-80, 81, 10))
    assert np.all(pp.roll_rad == 0) and len(pp) == 17
    pr = paper_roll(samples=7)
    assert len(pr) == 5 * 37
    assert sorted(set(np.round(pr.pitch_deg, 9))) == [0, 10, 20, 40, 60]
    np.testing.assert_allclose(pr.roll_deg[:37], np.arange(0, 361, 10))
    assert np.all(pr.dwell_samples == 7)
    assert paper_pitch(seconds=2.5, sample_rate_hz=100).dwell_samples[0] == 250


def test_user_protocol_file(tmp_path: Path) -> None:
    p = tmp_path / "mine.csv"
    p.write_text(
        "# sample_rate_hz: 50\n# dwell_s: 2\npitch_deg,roll_deg,dwell_samples\n"
        "0,0\n45,90,30\n-45,270,\n"
    )
    proto = load_protocol(p)
    np.testing.assert_allclose(proto.pitch_deg, [0, 45, -45])
    assert proto.dwell_samples.tolist() == [100, 30, 100]
    assert proto.sample_rate_hz == 50 and proto.name == "mine"
    assert get_protocol(p, samples=5).dwell_samples.tolist() == [5, 5, 5]
    p.write_text("pitch_deg,roll_deg\n0,0\n95,0\n")
    with pytest.raises(InputError, match=r"mine\.csv: line 3, column pitch_deg: 95"):
        load_protocol(p)
    p.write_text("pitch,roll_deg\n0,0\n")
    with pytest.raises(InputError, match="missing column pitch_deg"):
        load_protocol(p)
    with pytest.raises(InputError, match="no such protocol file"):
        get_protocol(tmp_path / "absent.csv")


# --------------------------------------------------------------------------- turntable


def test_noiseless_turntable_reads_gravity_exactly(tmp_path: Path) -> None:
    proto = paper_roll(samples=3)
    out = tmp_path / "r.parquet"
    run = simulate_recording(proto, GaussianAccelError.from_std(0.0, 0.0), out, rng=1)
    rec = read_recording(out, columns=EXPERIMENT_COLUMNS)
    assert run.rows == rec.n == 3 * len(proto)
    expected = gravity_body(np.deg2rad(rec.ref_pitch_deg), np.deg2rad(rec.ref_roll_deg))
    np.testing.assert_allclose(rec.accel_g(), expected, atol=1e-15)
    assert rec.metadata["protocol"] == "paper-roll"


def test_recording_does_not_depend_on_the_chunk_size(tmp_path: Path) -> None:
    proto = paper_pitch(samples=50)
    err = GaussianAccelError.paper()
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    simulate_recording(proto, err, a, rng=5, chunk_samples=7)
    simulate_recording(proto, err, b, rng=5, chunk_samples=100_000)
    assert a.read_text() == b.read_text()


def test_table_accuracy_spreads_the_position_means(tmp_path: Path) -> None:
    """A perfect sensor on a table with 1-sigma accuracy tau: the pitch error of each
    position is the table's pitch setting error, N(0, tau^2), exactly."""
    tau_deg = 0.05
    proto = paper_roll(samples=2)
    out = tmp_path / "t.parquet"
    run = simulate_recording(
        proto,
        GaussianAccelError.from_std(0.0, 0.0),
        out,
        table=Turntable.from_degrees(tau_deg),
        rng=11,
    )
    analysis = analyze_recording(out)
    k = len(proto)
    np.testing.assert_allclose(
        analysis.stats.pitch_error_mean_rad, run.true_pitch_rad - proto.pitch_rad, atol=1e-12
    )
    spread = np.rad2deg(np.std(analysis.stats.pitch_error_mean_rad, ddof=1))
    # sample std of k normals: relative SE 1 / sqrt(2 (k - 1)); 4 SE
    assert abs(spread / tau_deg - 1) < 4 / math.sqrt(2 * (k - 1))
    assert analysis.metadata["table_accuracy_deg"] == repr(tau_deg)


# --------------------------------------------------------------------------- analysis

HAND = """\
# unit: g
position,ref_pitch_deg,ref_roll_deg,ax,ay,az
0,0,0,0,0,1
0,0,0,0.01,0,1
0,0,0,-0.01,0,1
1,30,90,-0.5,0.8660254037844386,0
1,30,90,-0.5,0.8660254037844386,0
1,30,90,-0.5,oops,0
2,10,0,-0.17,0,0.98
1,31,90,-0.5,0.8660254037844386,0
"""


def test_hand_written_recording_has_known_answers(tmp_path: Path) -> None:
    p = tmp_path / "hand.csv"
    p.write_text(HAND)
    a = analyze_recording(p)
    s = a.stats
    assert s.position.tolist() == [0, 1]
    assert s.n.tolist() == [3, 2]
    d = math.atan(0.01)
    np.testing.assert_allclose(s.pitch_error_mean_rad, [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(s.pitch_error_std_rad, [d, 0.0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(s.roll_error_mean_rad, [0.0, 0.0], atol=1e-15)
    half = sps.t.ppf(0.975, 2) * d / math.sqrt(3)  # Student, n = 3
    np.testing.assert_allclose(s.pitch_mean_ci_rad[0], [-half, half], rtol=1e-12)
    lo = d * math.sqrt(2 / sps.chi2.ppf(0.975, 2))
    hi = d * math.sqrt(2 / sps.chi2.ppf(0.025, 2))
    np.testing.assert_allclose(s.pitch_std_ci_rad[0], [lo, hi], rtol=1e-12)
    np.testing.assert_allclose(s.accel_mean_g[1], [-0.5, math.sqrt(3) / 2, 0.0], atol=1e-15)
    assert a.skipped.counts == {"non_numeric": 1, "too_few_samples": 1, "ref_mismatch": 1}
    assert a.skipped.first["non_numeric"] == "line 8, column ay: 'oops'"
    assert "position 2 has 1 sample(s)" in a.skipped.first["too_few_samples"]
    assert a.skipped.first["ref_mismatch"].startswith("line 10: position 1")
    rows = a.rows()
    assert set(rows[0]) >= {
        "position",
        "ref_pitch_deg",
        "ref_roll_deg",
        "n",
        "pitch_error_mean_deg",
        "pitch_error_std_deg",
        "roll_error_mean_deg",
        "roll_error_std_deg",
    }
    assert rows[1]["ref_roll_deg"] == 90.0


def test_analysis_needs_the_experiment_columns(tmp_path: Path) -> None:
    p = tmp_path / "static.csv"
    p.write_text("ax,ay,az\n0,0,1\n0,0,1\n")
    with pytest.raises(InputError, match="missing columns position, ref_pitch_deg, ref_roll_deg"):
        analyze_recording(p)


def test_streaming_gives_the_same_statistics(tmp_path: Path) -> None:
    out = tmp_path / "r.csv"
    simulate_recording(paper_pitch(samples=40), GaussianAccelError.paper(), out, rng=2)
    small, _, _ = position_stats(iter_recording(out, chunk_rows=13, columns=EXPERIMENT_COLUMNS))
    big, _, _ = position_stats(iter_recording(out, columns=EXPERIMENT_COLUMNS))
    for name in (
        "pitch_error_mean_rad",
        "pitch_error_std_rad",
        "roll_error_mean_rad",
        "roll_error_std_rad",
        "accel_mean_g",
        "accel_cov_g2",
    ):
        np.testing.assert_allclose(getattr(small, name), getattr(big, name), rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("protocol", ["paper-pitch", "paper-roll"])
@pytest.mark.parametrize("pitch_formula", ["atan2", "asin"])
def test_simulated_paper_experiment_reproduces_the_model(
    tmp_path: Path, protocol: str, pitch_formula: str
) -> None:
    """Done-when: the paper's protocols through the paper's sensor, analysed, agree with
    the exact model within their confidence intervals. Under the model the sum of z^2 of
    the means is chi2(k), and the count of consistent positions is about binomial."""
    err = GaussianAccelError.paper()
    out = tmp_path / "r.parquet"
    simulate_recording(
        get_protocol(protocol, samples=200), err, out, rng=2024, pitch_formula=pitch_formula
    )  # type: ignore[arg-type]
    a = analyze_recording(out, error=err)
    assert a.pitch_formula == pitch_formula  # taken from the recording's metadata
    c = a.comparison
    assert c is not None
    assert c.chi2_pitch_p > 1e-3 and c.chi2_roll_p > 1e-3
    k = c.consistent.size
    p_ok = (1 - c.alpha) ** 4  # lower bound: the 4 tests are positively correlated
    assert c.n_consistent >= sps.binom.ppf(1e-4, k, p_ok)
    # and the mean errors are the paper's size: 0.6875 deg at pitch 0 in the paper's sign
    i0 = int(np.argmin(np.abs(a.stats.ref_pitch_rad) + np.abs(a.stats.ref_roll_rad)))
    assert abs(np.rad2deg(c.predicted.pitch_mean_rad[i0]) + 0.6875) < 0.01


def test_a_wrong_model_is_found_inconsistent(tmp_path: Path) -> None:
    out = tmp_path / "r.parquet"
    simulate_recording(paper_pitch(samples=200), GaussianAccelError.paper(), out, rng=3)
    wrong = GaussianAccelError.from_std(0.010, 0.001)
    c = analyze_recording(out, error=wrong).comparison
    assert c is not None
    assert c.chi2_pitch_p < 1e-6
    noisy = GaussianAccelError.from_std(0.012, 0.0013)
    c2 = analyze_recording(out, error=noisy).comparison
    assert c2 is not None and c2.n_consistent < 0.5 * c2.consistent.size


def test_table_accuracy_enters_the_test_of_the_means(tmp_path: Path) -> None:
    err = GaussianAccelError.paper()
    out = tmp_path / "r.parquet"
    simulate_recording(paper_roll(samples=100), err, out, table=Turntable.from_degrees(0.05), rng=8)
    with_tau = analyze_recording(out, error=err).comparison  # tau from the metadata
    without = analyze_recording(out, error=err, table_accuracy_deg=0.0).comparison
    assert with_tau is not None and without is not None
    assert with_tau.chi2_pitch_p > 1e-3
    assert without.chi2_pitch_p < 1e-6


def test_counts_recording_is_analysed_in_g(tmp_path: Path) -> None:
    p = tmp_path / "c.csv"
    lines = [
        "# unit: counts",
        "# counts_per_g: 1000",
        "# zero_g_counts: 2000",
        "position,ref_pitch_deg,ref_roll_deg,ax,ay,az",
    ]
    lines += ["0,0,0,2000,2000,3000"] * 2 + ["1,-30,0,2500,2000,2866.0254037844386"] * 2
    lines += ["2,-90,0,3000,2000,2000"] * 2  # roll unobservable: skipped, and said so
    p.write_text("\n".join(lines) + "\n")
    a = analyze_recording(p)
    np.testing.assert_allclose(a.stats.pitch_error_mean_rad, [0.0, 0.0], atol=1e-12)
    assert a.skipped.counts == {"angle_undefined": 2}
    assert a.skipped.first["angle_undefined"].startswith("line 9: flags")


def test_figures_follow_the_positions(tmp_path: Path) -> None:
    out = tmp_path / "r.parquet"
    simulate_recording(paper_roll(samples=5), GaussianAccelError.paper(), out, rng=1)
    a = analyze_recording(out, error=GaussianAccelError.paper())
    figs = experiment_figures(a)
    assert [f.name for f in figs] == ["fig7", "fig8", "fig9"]  # roll 0 at 5 pitches too
    assert [c.label for c in figs[1].curves] == [f"pitch {p}" for p in (0, 10, 20, 40, 60)]
    written = write_experiment_figures(a, tmp_path / "figs")
    assert {p.name for p in written} == {
        "fig7.png",
        "fig7.csv",
        "fig8.png",
        "fig8.csv",
        "fig9.png",
        "fig9.csv",
    }
    assert all(p.stat().st_size > 0 for p in written)


def test_interleaved_positions_match_a_direct_computation(tmp_path: Path) -> None:
    """Rows of different positions in any order, read in small chunks: the statistics
    are those of numpy on each position's samples."""
    rng = np.random.default_rng(12)
    k, n = 6, 400
    ref_p = rng.uniform(-70, 70, k)
    ref_r = rng.uniform(0, 360, k)
    pos = rng.permutation(np.repeat(np.arange(k), n))
    a = gravity_body(np.deg2rad(ref_p[pos]), np.deg2rad(ref_r[pos]))
    a = a + 0.01 + rng.normal(0, 0.003, a.shape)
    p = tmp_path / "mixed.csv"
    from inclino.io.recording import RecordingWriter

    with RecordingWriter(
        p, columns=("position", "ref_pitch_deg", "ref_roll_deg", "ax", "ay", "az")
    ) as w:
        w.write(
            {
                "position": pos,
                "ref_pitch_deg": ref_p[pos],
                "ref_roll_deg": ref_r[pos],
                "ax": a[:, 0],
                "ay": a[:, 1],
                "az": a[:, 2],
            }
        )
    s = analyze_recording(p, chunk_rows=37).stats
    from inclino.tilt import tilt, wrap_angle

    t = tilt(a)
    ep = t.pitch_rad - np.deg2rad(ref_p[pos])
    er = wrap_angle(t.roll_rad - np.deg2rad(ref_r[pos]))
    for j in range(k):
        m = pos == j
        np.testing.assert_allclose(s.pitch_error_mean_rad[j], ep[m].mean(), rtol=1e-10)
        np.testing.assert_allclose(s.pitch_error_std_rad[j], ep[m].std(ddof=1), rtol=1e-9)
        np.testing.assert_allclose(s.roll_error_mean_rad[j], er[m].mean(), rtol=1e-10)
        np.testing.assert_allclose(s.roll_error_std_rad[j], er[m].std(ddof=1), rtol=1e-9)
        np.testing.assert_allclose(s.accel_cov_g2[j], np.cov(a[m].T), rtol=1e-9)
        np.testing.assert_allclose(
            s.pitch_roll_cov_rad2[j], np.cov(ep[m], er[m])[0, 1], rtol=1e-8, atol=1e-15
        )


def test_confidence_intervals_cover_at_their_level(tmp_path: Path) -> None:
    """Seeded Monte Carlo: over k positions the 95 % intervals of the mean and of the
    standard deviation contain the model's value in a fraction 0.95 +/- 4 sqrt(0.95 0.05 / k)
    (binomial). The exact model is the truth here to well below one standard error."""
    from inclino.protocol import protocol_from_degrees

    k = 1500
    rng = np.random.default_rng(99)
    proto = protocol_from_degrees("many", rng.uniform(-60, 60, k), rng.uniform(0, 360, k), 20)
    err = GaussianAccelError.paper()
    out = tmp_path / "many.parquet"
    simulate_recording(proto, err, out, rng=100)
    a = analyze_recording(out, error=err)
    s, pred = a.stats, a.comparison.predicted  # type: ignore[union-attr]
    tol = 4 * math.sqrt(0.95 * 0.05 / k)
    for ci, truth in (
        (s.pitch_mean_ci_rad, pred.pitch_mean_rad),
        (s.roll_mean_ci_rad, pred.roll_mean_rad),
        (s.pitch_std_ci_rad, pred.pitch_std_rad),
        (s.roll_std_ci_rad, pred.roll_std_rad),
    ):
        covered = np.mean((ci[:, 0] <= truth) & (truth <= ci[:, 1]))
        assert abs(covered - 0.95) < tol, covered
