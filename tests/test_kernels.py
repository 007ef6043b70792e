"""The compiled kernels (inclino._kernels_ext) against correctly rounded references.

Stated tolerances (issue 18):
- tilt, float64: pitch and roll within 4 ulp of the correctly rounded value of the formula
  at the exact input (mpmath, 80 digits; for asin, of the rounded quotient -a_x / g), over
  the whole sphere and at the flags' edges;
  flags and NaN cases identical to the numpy reference (inclino.tilt._tilt_reference);
- tilt, float32: within 2 ulp of that value rounded to float32;
- calibration: within 4 eps of sum_j |M_ij (a_j - b_j)| of numpy's product (the
  summation order differs);
- window sums: within n eps of sum |x| of numpy's sum (the order differs);
- Monte Carlo: means and standard deviations within their standard errors of the numpy
  reference (a z-score per statistic; at most 5, and an rms between 0.7 and 1.3, over
  hundreds of statistics); bit-identical for any number of threads and on every
  instruction set;
- Philox4x32-10: the known-answer vectors of the Random123 distribution.
Every test runs on each instruction set this CPU has (baseline, AVX2, AVX-512).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator

import numpy as np
import pytest
from tilt_reference import CASES, LIMIT, edge_vectors, mp, reference, sphere, ulps

from inclino import GaussianAccelError, TiltFlag, _kernels, propagate, tilt
from inclino.design.propagation.monte_carlo import monte_carlo_reference

mpmath = pytest.importorskip("mpmath")
ext = pytest.importorskip("inclino._kernels_ext")

tilt_module = sys.modules["inclino.tilt"]
ISAS = ext.available_isas()


@pytest.fixture(params=ISAS)
def isa(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """The compiled kernels on one instruction set."""
    monkeypatch.setenv("INCLINO_KERNELS", request.param)
    _kernels.reset()
    assert _kernels.ext() is ext and ext.isa() == request.param
    yield request.param
    _kernels.reset()


@pytest.mark.parametrize("dtype, max_ulp", [(np.float64, 4.0), (np.float32, 2.0)])
@pytest.mark.parametrize("pitch_formula, roll_formula, g", CASES)
def test_tilt_is_correctly_rounded_within_the_stated_ulps(
    isa: str, dtype: type, max_ulp: float, pitch_formula: str, roll_formula: str, g: float
) -> None:
    a, mu, exact_p, exact_r = reference(dtype, pitch_formula, roll_formula, g)
    kw = dict(pitch_formula=pitch_formula, roll_formula=roll_formula, gravity_g=g, mu=mu)
    with np.errstate(all="ignore"):
        res = tilt(a, **kw)
        ref = tilt_module._tilt_reference(a, near_singular_pitch_rad=LIMIT, **kw)
    assert res.pitch_rad.dtype == dtype and res.roll_rad.dtype == dtype
    np.testing.assert_array_equal(res.flags, ref.flags)
    np.testing.assert_array_equal(np.isnan(res.pitch_rad), np.isnan(ref.pitch_rad))
    np.testing.assert_array_equal(np.isnan(res.roll_rad), np.isnan(ref.roll_rad))
    for got, exact in ((res.pitch_rad, exact_p), (res.roll_rad, exact_r)):
        ok = ~np.isnan(got)
        assert not np.any(np.isnan(exact[ok]))
        u = ulps(got[ok], exact[ok], dtype)
        assert u.max() <= max_ulp, (u.max(), a[ok][np.argmax(u)])
        # signed zeros as the reference's (atan2(-0, x) = -0, roll +-pi by the sign of a_y)
        np.testing.assert_array_equal(np.signbit(got[ok]), np.signbit(exact[ok].astype(dtype)))


def _float32_pairs(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(y, x) float32 pairs for the float32 atan2: independent magnitudes 1e-15 to 1e15
    (quotients from 1e-30 to 1e30, as far as a tilt's |a|^2 stays in float32's range), and
    quotients near 1, tan(pi/8) and 0, all four quadrants."""
    k = n // 4
    mag = lambda m: rng.choice([-1.0, 1.0], m) * 10.0 ** rng.uniform(-15, 15, m)  # noqa: E731
    y1, x1 = mag(k), mag(k)
    x2 = rng.choice([-1.0, 1.0], k) * 10.0 ** rng.uniform(-3, 3, k)
    q = rng.choice([1.0, math.tan(math.pi / 8), 1e-3], k) * (1 + rng.uniform(-0.02, 0.02, k))
    y2 = x2 * q * rng.choice([-1.0, 1.0], k)
    y2[::2], x2[::2] = x2[::2], y2[::2].copy()  # and the swapped side (|y| > |x|)
    y3, x3 = rng.uniform(-1, 1, (2, n - 2 * k))
    y = np.concatenate([y1, y2, y3]).astype(np.float32)
    x = np.concatenate([x1, x2, x3]).astype(np.float32)
    return y, x


def _roll_atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The kernels' float32 atan2(y, x), as the roll of the vector (0, y, x)."""
    a = np.stack([np.zeros_like(y), y, x], axis=1)
    roll = tilt(a, roll_formula="atan2").roll_rad
    assert roll.dtype == np.float32 and not np.any(np.isnan(roll))
    return roll


def test_float32_atan2_within_2_ulp_of_mpmath_on_random_pairs(isa: str) -> None:
    """The float32 atan2 of the float32 tilt (kernels_impl.h, atan2f_p) against mpmath's
    atan2 at 30 digits, on 60 000 random pairs of all quadrants and quotients from 1e-30
    to 1e30; then on 2 000 000 more against numpy's float64 atan2 (1e-16 relative, which
    moves a float32 ulp count by 1e-8)."""
    y, x = _float32_pairs(60_000, np.random.default_rng(180))
    got = _roll_atan2(y, x)
    with mpmath.workdps(30):
        exact = np.array([float(mpmath.atan2(mp(b), mp(c))) for b, c in zip(y, x, strict=True)])
    u = ulps(got, exact, np.float32)
    assert u.max() <= 2.0, (u.max(), y[np.argmax(u)], x[np.argmax(u)])
    y, x = _float32_pairs(2_000_000, np.random.default_rng(181))
    u = ulps(_roll_atan2(y, x), np.arctan2(y.astype(np.float64), x), np.float32)
    assert u.max() <= 2.0, (u.max(), y[np.argmax(u)], x[np.argmax(u)])


def test_tilt_bits_do_not_depend_on_the_other_vectors_of_a_run(isa: str) -> None:
    """The first pass computes a run's angles with a float32 atan2 for finite, non-zero
    arguments (kernels_impl.h, atan2f_finite), valid where every vector of the run is
    proven ordinary; a run that holds one special vector is computed again with the atan2
    for any input (atan2f_p). The two give the same bits on ordinary vectors."""
    rng = np.random.default_rng(182)
    v = rng.normal(size=(20_000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v = v[np.abs(v[:, 0]) < 0.95]  # |pitch| < 72 deg: no flag, in the asin's domain
    special = np.zeros(len(v), bool)
    special[::300] = True  # one in every run of 512 vectors, and in the padded tail
    for dtype in (np.float32, np.float64):
        a = v.astype(dtype)
        b = a.copy()
        b[special] = np.array([[np.nan, 0, 1], [0, 0, 0], [np.inf, 1, 1]], dtype)[
            np.arange(special.sum()) % 3
        ]
        for pf, rf in (("atan2", "atan2"), ("atan2", "regularized"), ("asin", "atan2")):
            kw = dict(pitch_formula=pf, roll_formula=rf)
            clean = tilt(a, **kw)
            with np.errstate(all="ignore"):
                mixed = tilt(b, **kw)
            assert not np.any(clean.flags) and np.all(mixed.flags[special])
            for name in ("pitch_rad", "roll_rad"):
                np.testing.assert_array_equal(
                    getattr(mixed, name)[~special].view(f"u{a.itemsize}"),
                    getattr(clean, name)[~special].view(f"u{a.itemsize}"),
                )
            np.testing.assert_array_equal(mixed.flags[~special], clean.flags[~special])


def test_the_flags_edges_are_covered() -> None:
    """The edge inputs reach every flag the tilt sets, on both sides of the near limit."""
    for dtype in (np.float64, np.float32):
        with np.errstate(all="ignore"):
            f = tilt_module._tilt_reference(
                edge_vectors(dtype), pitch_formula="asin", roll_formula="atan2", gravity_g=1.0,
                mu=0.01, near_singular_pitch_rad=LIMIT,
            ).flags  # fmt: skip
        for flag in (TiltFlag.ZERO_VECTOR, TiltFlag.ASIN_DOMAIN, TiltFlag.ROLL_UNOBSERVABLE):
            assert np.any(f & flag)
        near = (f[-122:] & TiltFlag.NEAR_SINGULAR) != 0
        assert 0 < near.sum() < near.size


def test_tilt_compiled_on_blocks_threads_and_reused_outputs(isa: str) -> None:
    """Many blocks on 1 and 3 threads, into fresh and reused outputs: the same bits."""
    a = sphere(200_003, np.float64, np.random.default_rng(3))
    one = tilt(a, workers=1)
    many = tilt(a, workers=3)
    reused = tilt(a[:7], workers=1)  # shapes are checked, then written
    out = tilt(a, workers=2, out=tilt(np.zeros_like(a)))
    for r in (many, out):
        for name in ("pitch_rad", "roll_rad", "flags"):
            np.testing.assert_array_equal(getattr(r, name), getattr(one, name))
    np.testing.assert_array_equal(reused.pitch_rad, one.pitch_rad[:7])
    grid = a.reshape(-1, 1, 3)[:1000].reshape(10, 100, 3)
    np.testing.assert_array_equal(tilt(grid).pitch_rad, one.pitch_rad[:1000].reshape(10, 100))


def test_near_threshold_decides_as_the_reference() -> None:
    """The float32 threshold is the smallest float32 at or above cos(limit) (numpy
    compares float32 with a float64 scalar in float64)."""
    c = math.cos(LIMIT)
    t = np.float32(tilt_module._near_threshold(LIMIT, np.dtype(np.float32)))
    x = np.float32(c)
    for v in (np.nextafter(x, np.float32(0)), x, np.nextafter(x, np.float32(1))):
        assert (v < t) == (float(v) < c)


# ----------------------------------------------------------------------------------------


def test_philox_known_answers() -> None:
    """Random123's kat_vectors for philox4x32_10."""
    assert ext.philox(0, 0, 0, 0, 0, 0) == (0x6627E8D5, 0xE169C58D, 0xBC57AC4C, 0x9B00DBD8)
    m = 0xFFFFFFFF
    assert ext.philox(m, m, m, m, m, m) == (0x408F276D, 0x41C83B0E, 0xA20BC7C6, 0x6D5451FD)
    assert ext.philox(0x243F6A88, 0x85A308D3, 0x13198A2E, 0x03707344, 0xA4093822, 0x299F31D0) == (
        0xD16CFE09,
        0x94FDCCEB,
        0x5001E420,
        0x24126EA1,
    )


def _grid(pitch_deg: float = 85.0) -> tuple[np.ndarray, np.ndarray]:
    th = np.deg2rad(np.linspace(-pitch_deg, pitch_deg, 9))
    ga = np.deg2rad(np.linspace(-175.0, 180.0, 11))
    t, g = np.broadcast_arrays(th[:, None], ga[None, :])
    return t, g


CORRELATED = GaussianAccelError(
    bias_g=[0.01, -0.02, 0.005],
    covariance_g2=[[1e-4, 2e-5, 0.0], [2e-5, 4e-4, 1e-5], [0.0, 1e-5, 9e-4]],
)


@pytest.mark.parametrize(
    "error, pitch_formula, roll_formula",
    [
        (GaussianAccelError.paper(), "atan2", "atan2"),
        (CORRELATED, "atan2", "atan2"),
        (CORRELATED, "asin", "atan2"),
        (CORRELATED, "atan2", "regularized"),
    ],
)
def test_monte_carlo_within_standard_errors_of_the_numpy_reference(
    isa: str, error: GaussianAccelError, pitch_formula: str, roll_formula: str
) -> None:
    # the asin formula within +-60 deg: beyond, the bias takes |a_x| past g and the draws
    # leave the formula's domain
    t, g = _grid(60.0 if pitch_formula == "asin" else 85.0)
    n = 4000
    fast = propagate(
        t, g, error, method="monte-carlo", samples=n, rng=11,
        pitch_formula=pitch_formula, roll_formula=roll_formula,
    )  # fmt: skip
    ref = monte_carlo_reference(t, g, error, 1.0, pitch_formula, roll_formula, n, 12, None)
    assert np.all(fast.n_samples == n)
    z = []
    for k in ("pitch_mean_rad", "roll_mean_rad", "pitch_std_rad", "roll_std_rad"):
        se = np.hypot(getattr(fast, k[:-4] + "_se_rad"), getattr(ref, k[:-4] + "_se_rad"))
        z.append((getattr(fast, k) - getattr(ref, k)) / se)
    zz = np.concatenate([x.ravel() for x in z])
    assert np.all(np.isfinite(zz))
    assert np.max(np.abs(zz)) < 5.0
    assert 0.7 < np.sqrt(np.mean(zz**2)) < 1.3


def test_monte_carlo_bits_do_not_depend_on_threads(isa: str) -> None:
    t, g = _grid()
    runs = [
        propagate(t, g, CORRELATED, method="monte-carlo", samples=777, rng=4, workers=w)
        for w in (1, 2, 5)
    ]
    for r in runs[1:]:
        for k in (
            "pitch_mean_rad",
            "roll_mean_rad",
            "pitch_std_rad",
            "roll_std_rad",
            "pitch_roll_cov_rad2",
        ):
            np.testing.assert_array_equal(getattr(r, k), getattr(runs[0], k))
    other = propagate(t, g, CORRELATED, method="monte-carlo", samples=777, rng=5)
    assert not np.array_equal(other.pitch_mean_rad, runs[0].pitch_mean_rad)


def test_monte_carlo_draws_are_the_same_on_every_instruction_set(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The same Philox draws everywhere: the instruction sets differ only by the last bits of
    their vector math (float32 atan2 of each error, a few ulp of 6e-8 relative), which move
    an estimate by a few millionths of its standard error: bounded here by 1e-4 of it."""
    t, g = _grid()
    runs = []
    for name in ISAS:
        monkeypatch.setenv("INCLINO_KERNELS", name)
        _kernels.reset()
        runs.append(propagate(t, g, CORRELATED, method="monte-carlo", samples=777, rng=4))
    _kernels.reset()
    for r in runs[1:]:
        for k in ("pitch_mean_rad", "roll_mean_rad", "pitch_std_rad", "roll_std_rad"):
            d = np.abs(getattr(r, k) - getattr(runs[0], k))
            assert np.all(d <= 1e-4 * getattr(runs[0], k[:-4] + "_se_rad"))


# ----------------------------------------------------------------------------------------


def test_calibration_apply_compiled(isa: str) -> None:
    from inclino.calibration import CalibrationResult

    rng = np.random.default_rng(2)
    m = np.eye(3) + rng.normal(0, 0.01, (3, 3))
    b = rng.normal(0, 0.02, 3)
    cal = CalibrationResult(
        bias=b, matrix=m, unit_in="g", unit_out="g", method="test", gravity_out=1.0,
        residual_rms=0.0, parameter_covariance=np.zeros((12, 12)),
    )  # fmt: skip
    a = rng.normal(0, 1, (50_000, 3))
    got = cal.apply(a, unit="g")
    d = a - b
    want = d @ m.T
    bound = 4 * np.finfo(np.float64).eps * (np.abs(d) @ np.abs(m).T)
    assert np.all(np.abs(got - want) <= bound)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("window", [1, 7, 1000])
def test_window_sums(isa: str, dtype: type, window: int) -> None:
    rng = np.random.default_rng(window)
    x = rng.normal(0.3, 1.0, (100_001, 3)).astype(dtype)
    got = _kernels.window_sums(x, window)
    starts = np.arange(0, x.shape[0], window)
    want = np.add.reduceat(x.astype(np.float64), starts, axis=0)
    assert got.shape == want.shape == (starts.size, 3)
    bound = window * np.finfo(np.float64).eps * np.add.reduceat(np.abs(x), starts, axis=0)
    assert np.all(np.abs(got - want) <= bound)
    np.testing.assert_allclose(_kernels.window_sums(x[:, 1].copy(), window), got[:, 1])


# ----------------------------------------------------------------------------------------


def test_kernels_choice(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("INCLINO_KERNELS", "numpy")
    _kernels.reset()
    assert _kernels.ext() is None and _kernels.describe() == "numpy"
    monkeypatch.setenv("INCLINO_KERNELS", "fastest")
    _kernels.reset()
    with pytest.raises(ValueError, match="INCLINO_KERNELS"):
        _kernels.ext()
    monkeypatch.delenv("INCLINO_KERNELS")
    _kernels.reset()
    assert _kernels.describe().startswith(f"compiled ({ISAS[-1]}")
    _kernels.reset()


def test_missing_extension_falls_back_to_numpy_and_says_so(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setitem(sys.modules, "inclino._kernels_ext", None)  # import fails
    monkeypatch.delenv("INCLINO_KERNELS", raising=False)
    _kernels.reset()
    a = sphere(10, np.float64, np.random.default_rng(1))
    with pytest.warns(RuntimeWarning, match="compiled kernels are not built"):
        res = tilt(a)
    assert _kernels.ext() is None
    ref = tilt_module._tilt_reference(
        a, pitch_formula="atan2", roll_formula="atan2", gravity_g=1.0, mu=0.01,
        near_singular_pitch_rad=LIMIT,
    )  # fmt: skip
    np.testing.assert_array_equal(res.pitch_rad, ref.pitch_rad)
    monkeypatch.setenv("INCLINO_KERNELS", "compiled")
    _kernels.reset()
    with pytest.raises(ImportError, match="not built"):
        _kernels.ext()
    _kernels.reset()


def test_prefetch_keeps_order_values_and_errors() -> None:
    from inclino._parallel import prefetch

    assert list(prefetch(iter(range(100)), depth=2)) == list(range(100))

    def failing() -> Iterator[int]:
        yield 1
        raise ValueError("bad chunk")

    got = []
    with pytest.raises(ValueError, match="bad chunk"):
        for x in prefetch(failing()):
            got.append(x)
    assert got == [1]
    it = prefetch(iter(range(10**6)))
    assert next(it) == 0
    it.close()  # stops the producer
