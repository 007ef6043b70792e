"""Overlapping Allan deviation: against allantools on the same data, edf, intervals, coverage."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from inclino.noise.allan import (
    ONE_SIGMA,
    averaging_factors,
    chi2_interval,
    edf_oadev,
    overlapping_adev,
)


def _reference_series() -> np.ndarray:
    """Deterministic series (no RNG, so the recorded reference values stay valid)."""
    n = np.arange(1000)
    return ((n * 0.6180339887498949) % 1.0) - 0.5 + 1e-3 * n + 0.3 * np.sin(0.05 * n)


# allantools 2024.6: allantools.oadev(_reference_series(), rate=10.0, data_type="freq",
# taus="octave") -> taus, devs, errs, ns (recorded here; allantools is not a dependency).
ALLANTOOLS_OCTAVE_TAU_S = [0.1, 0.2, 0.4, 0.8, 1.6, 3.2, 6.4, 12.8, 25.6]
ALLANTOOLS_OCTAVE_ADEV = [
    0.3437261288329543,
    0.1771714254202413,
    0.1235472551632226,
    0.07427061693823916,
    0.1183293164788541,
    0.1973679593523783,
    0.1960112822654795,
    0.09047081539152815,
    0.1809354775234961,
]
ALLANTOOLS_OCTAVE_N = [999, 997, 993, 985, 969, 937, 873, 745, 489]
# taus=[0.3, 0.7, 1.5, 5.0, 20.0]
ALLANTOOLS_LIST_ADEV = [
    0.1191668800540181,
    0.08427693429516679,
    0.1132970476874525,
    0.2238422708041817,
    0.1549458902558351,
]
ALLANTOOLS_LIST_N = [995, 987, 971, 901, 601]
# allantools.ci.confidence_interval(1.0, edf_simple(1001, m, 0), ONE_SIGMA_CI), m = 1, 8, 64
ALLANTOOLS_WFM_CI = [
    (0.9736856673526365, 1.028569945117029),
    (0.9514530041539963, 1.056826094764113),
    (0.8768002315586604, 1.195769605174367),
]


def test_oadev_matches_allantools_octave() -> None:
    ad = overlapping_adev(_reference_series(), 10.0, taus="octave")
    np.testing.assert_allclose(ad.tau_s, ALLANTOOLS_OCTAVE_TAU_S, rtol=1e-12)
    np.testing.assert_allclose(ad.adev, ALLANTOOLS_OCTAVE_ADEV, rtol=1e-12)
    np.testing.assert_array_equal(ad.n_terms, ALLANTOOLS_OCTAVE_N)


def test_oadev_matches_allantools_tau_list() -> None:
    ad = overlapping_adev(_reference_series(), 10.0, taus=[0.3, 0.7, 1.5, 5.0, 20.0])
    np.testing.assert_allclose(ad.tau_s, [0.3, 0.7, 1.5, 5.0, 20.0], rtol=1e-12)
    np.testing.assert_allclose(ad.adev, ALLANTOOLS_LIST_ADEV, rtol=1e-12)
    np.testing.assert_array_equal(ad.n_terms, ALLANTOOLS_LIST_N)


def test_interval_matches_allantools_white_fm() -> None:
    m = np.array([1, 8, 64])
    lo, hi = chi2_interval(np.ones(3), edf_oadev(1001, m, 0), ONE_SIGMA)
    np.testing.assert_allclose(np.c_[lo, hi], ALLANTOOLS_WFM_CI, rtol=1e-12)


NBS14 = Path(__file__).parent / "data" / "nbs14"
#: NIST SP 1065's published overlapping Allan deviations of its NBS14 data sets (7 digits):
#: the 9-point set at tau = 1, 2 s and the 1000-point set at tau = 1, 10, 100 s
#: (tests/data/nbs14/README.md).
NBS14_9_OADEV = [91.22945, 85.95287]
NBS14_1000_OADEV = [2.922319e-01, 9.159953e-02, 3.241343e-02]


def _nbs14(name: str) -> np.ndarray:
    return np.loadtxt(NBS14 / name, comments="#")


def test_nbs14_1000_point_data_is_the_handbooks_generator() -> None:
    n = _nbs14("nbs14_1000.txt").astype(np.int64)
    assert n.size == 1000 and n[0] == 1234567890
    np.testing.assert_array_equal(n[1:4], [395529916, 1209410747, 633705974])
    np.testing.assert_array_equal(n[1:], (16807 * n[:-1]) % 2147483647)


@pytest.mark.parametrize(
    ("name", "scale", "taus", "published"),
    [
        ("nbs14_9.txt", 1.0, [1.0, 2.0], NBS14_9_OADEV),
        ("nbs14_1000.txt", 1.0 / 2147483647, [1.0, 10.0, 100.0], NBS14_1000_OADEV),
    ],
)
def test_oadev_matches_sp1065_nbs14(name, scale, taus, published) -> None:
    """The published values have 7 significant digits: equal within half a unit of the
    last one (relative 5e-7 of the leading digit, so 1e-6 of the value at most)."""
    y = _nbs14(name) * scale
    ad = overlapping_adev(y, 1.0, taus=taus)
    np.testing.assert_allclose(ad.tau_s, taus, rtol=1e-12)
    np.testing.assert_allclose(ad.adev, published, rtol=1e-6)


def test_edf_sp1065_table5_values() -> None:
    # Hand evaluation of SP 1065 Table 5 at N = 1001.
    n = 1001.0
    assert edf_oadev(n, 16, 0) == pytest.approx((3 * 1000 / 32 - 2 * 999 / n) * 1024 / 1029)
    assert edf_oadev(n, 16, -1) == pytest.approx(5 * n**2 / (64 * (n + 48)))
    assert edf_oadev(n, 1, -1) == pytest.approx(2 * 999**2 / (2.3 * n - 4.9))
    assert edf_oadev(n, 16, -2) == pytest.approx(999 / (16 * 998**2) * (1000**2 - 48 * 1000 + 1024))
    assert edf_oadev(n, 16, 2) == pytest.approx((n + 1) * (n - 32) / (2 * (n - 16)))
    # No second difference: no degree of freedom.
    assert edf_oadev(11, 6, 0) == 0.0
    with pytest.raises(ValueError, match="alpha"):
        edf_oadev(n, 2, 3)


def test_averaging_factors() -> None:
    np.testing.assert_array_equal(averaging_factors(1000), [1, 2, 4, 8, 16, 32, 64, 128, 256])
    np.testing.assert_array_equal(averaging_factors(9, "all"), [1, 2, 3, 4])
    dec = averaging_factors(10_000, "decade")
    assert dec[0] == 1 and dec[-1] == 5000 and np.all(np.diff(dec) > 0)
    assert averaging_factors(1).size == 0
    with pytest.raises(ValueError):
        averaging_factors(100, "weekly")  # type: ignore[arg-type]


def test_white_noise_level_and_segment_pooling() -> None:
    rng = np.random.default_rng(7)
    sigma = 2e-3
    y = rng.normal(0.0, sigma, 200_000)
    ad = overlapping_adev(y, 100.0)
    # White noise: ADEV(m tau0) = sigma / sqrt(m); the interval is the check's tolerance
    # (3-sigma wide: 3x the one-sigma half width).
    expect = sigma / np.sqrt(ad.m)
    half = 0.5 * (ad.adev_hi - ad.adev_lo)
    assert np.all(np.abs(ad.adev - expect) < 3.0 * half)
    # Two identical segments pooled: same deviation, twice the degrees of freedom.
    seg = y[:5000]
    one = overlapping_adev(seg, 100.0)
    two = overlapping_adev([seg, seg], 100.0)
    np.testing.assert_allclose(two.adev, one.adev, rtol=1e-12)
    np.testing.assert_allclose(two.edf, 2 * one.edf, rtol=1e-12)
    np.testing.assert_array_equal(two.n_terms, 2 * one.n_terms)
    # A constant offset per segment does not change anything.
    shifted = overlapping_adev([seg + 1.0, seg - 3.0], 100.0)
    np.testing.assert_allclose(shifted.adev, one.adev, rtol=1e-9)
    # Pooling never takes a difference across the gap between two segments.
    a, b = y[:3000], y[3000:6000] + 50.0
    pooled = overlapping_adev([a, b], 100.0)
    joined = overlapping_adev(np.concatenate([a, b]), 100.0)
    assert pooled.adev[-1] < 0.01 * joined.adev[-1]


def test_interval_coverage_white_noise() -> None:
    """Seeded Monte Carlo: the one-sigma interval holds the true value 68.3% of the time."""
    rng = np.random.default_rng(2024)
    trials, n, m_index = 400, 1024, 4  # m = 16
    inside = 0
    for _ in range(trials):
        ad = overlapping_adev(rng.normal(0.0, 1.0, n), 1.0)
        truth = 1.0 / math.sqrt(ad.m[m_index])
        inside += int(ad.adev_lo[m_index] <= truth <= ad.adev_hi[m_index])
    p = ONE_SIGMA
    tol = 4.0 * math.sqrt(p * (1 - p) / trials)  # 4 binomial standard errors
    assert abs(inside / trials - p) < tol


def test_with_noise_recomputes_interval() -> None:
    y = np.random.default_rng(3).normal(size=4096)
    ad = overlapping_adev(y, 1.0)
    ff = ad.with_noise(-1, confidence=0.95)
    np.testing.assert_array_equal(ff.adev, ad.adev)
    np.testing.assert_allclose(ff.edf, edf_oadev(4097, ad.m, -1))
    lo, hi = chi2_interval(ad.adev, ff.edf, 0.95)
    np.testing.assert_allclose(ff.adev_lo, lo)
    np.testing.assert_allclose(ff.adev_hi, hi)
    assert ff.confidence == 0.95
    # The interval is the chi-squared quantile, SP 1065 Eq. (45).
    k = 3
    nu = ff.edf[k]
    assert ff.adev_hi[k] == pytest.approx(ad.adev[k] * math.sqrt(nu / stats.chi2.ppf(0.025, nu)))


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="rate_hz"):
        overlapping_adev(np.zeros(10), 0.0)
    with pytest.raises(ValueError, match="at least 2"):
        overlapping_adev(np.zeros(1), 1.0)
    with pytest.raises(ValueError, match="NaN"):
        overlapping_adev(np.array([0.0, np.nan, 1.0]), 1.0)
    with pytest.raises(ValueError, match="1-D"):
        overlapping_adev(np.zeros((4, 3)), 1.0)


from hypothesis import given, settings
from hypothesis import strategies as st


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(4, 400),
    scale=st.floats(1e-6, 1e3),
    offset=st.floats(-10.0, 10.0),
    rate_hz=st.floats(0.1, 1e4),
)
def test_property_scale_offset_and_rate(
    seed: int, n: int, scale: float, offset: float, rate_hz: float
) -> None:
    """ADEV is linear in the scale of the readings, blind to a constant, and m-for-m the same
    at any rate (tau scales as 1 / rate)."""
    y = np.random.default_rng(seed).normal(size=n)
    ref = overlapping_adev(y, 1.0)
    ad = overlapping_adev(scale * y + offset, rate_hz)
    np.testing.assert_allclose(ad.adev, scale * ref.adev, rtol=1e-8, atol=1e-12 * scale)
    np.testing.assert_allclose(ad.tau_s * rate_hz, ref.tau_s, rtol=1e-12)
    np.testing.assert_array_equal(ad.n_terms, n + 1 - 2 * ad.m)
    assert np.all(ad.adev_lo <= ad.adev) and np.all(ad.adev <= ad.adev_hi)
