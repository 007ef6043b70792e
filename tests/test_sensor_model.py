"""The sensor model: each term alone against a reference or Monte Carlo with only that term,
quantisation in both regimes, averaging, the measurement chain."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from inclino.design.propagation import propagate
from inclino.sensor import AdcChain, Quantizer, SensorModel
from inclino.sensor.error_source import AccelErrorSource, GaussianAccelError
from inclino.tilt import gravity_body, tilt, wrap_angle
from inclino.units import BIAS_INSTABILITY_FACTOR

PITCH = np.deg2rad(np.array([-60.0, -30.0, 0.0, 20.0, 45.0, 60.0]))
ROLL = np.deg2rad(np.array([0.0, 37.0, 135.0, -100.0, 250.0, 315.0]))
Z = 4.5  # two-sided z for the Monte Carlo comparisons: P(false alarm) ~ 7e-6 per check


def _exact(model: AccelErrorSource, *, formula: str = "atan2"):  # type: ignore[no-untyped-def]
    return propagate(PITCH, ROLL, model, method="exact", pitch_formula=formula)  # type: ignore[arg-type]


def _mc(model: AccelErrorSource, samples: int, seed: int):  # type: ignore[no-untyped-def]
    return propagate(PITCH, ROLL, model, method="monte-carlo", samples=samples, rng=seed, workers=1)


def _direct(reading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    res = tilt(reading)
    return res.pitch_rad - PITCH, wrap_angle(res.roll_rad - ROLL)


# ----------------------------------------------------------------- the protocol


def test_is_an_error_source() -> None:
    assert isinstance(SensorModel(), AccelErrorSource)


def test_ideal_sensor_reads_truth() -> None:
    a = gravity_body(PITCH, ROLL)
    m = SensorModel()
    np.testing.assert_array_equal(m.mean_reading(a), a)
    np.testing.assert_array_equal(m.noise_covariance(a), np.zeros(a.shape + (3,)))
    np.testing.assert_array_equal(m.sample(a, rng=1), a)


# ----------------------------------------------------------------- deterministic terms alone


def test_bias_alone_matches_the_gaussian_model() -> None:
    bias = np.array([0.012, -0.008, 0.004])
    ours = _exact(SensorModel(bias_g=bias))
    ref = _exact(GaussianAccelError.from_std(bias, 0.0))
    np.testing.assert_allclose(ours.pitch_mean_rad, ref.pitch_mean_rad, rtol=0, atol=1e-15)
    np.testing.assert_allclose(ours.roll_mean_rad, ref.roll_mean_rad, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    ("model", "reading"),
    [
        (SensorModel(scale_error=[0.02, -0.01, 0.03]), lambda a: a * np.array([1.02, 0.99, 1.03])),
        (
            SensorModel(scale_tc_per_c=[1e-4, -2e-4, 3e-4], temperature_c=85.0),
            lambda a: a * (1 + 60.0 * np.array([1e-4, -2e-4, 3e-4])),
        ),
        (
            SensorModel(bias_tc_g_per_c=[2e-4, -1e-4, 5e-5], temperature_c=-40.0),
            lambda a: a - 65.0 * np.array([2e-4, -1e-4, 5e-5]),
        ),
        (
            SensorModel(misalignment=[[0, 0.01, -0.02], [0.005, 0, 0.01], [-0.01, 0.02, 0]]),
            lambda a: (
                a @ (np.eye(3) + np.array([[0, 0.01, -0.02], [0.005, 0, 0.01], [-0.01, 0.02, 0]])).T
            ),
        ),
        (
            SensorModel(nonlinearity_g_per_g2=[0.01, -0.02, 0.005]),
            lambda a: a + np.array([0.01, -0.02, 0.005]) * a**2,
        ),
        (SensorModel(range_g=0.8), lambda a: np.clip(a, -0.8, 0.8)),
    ],
    ids=["scale", "scale_tc", "bias_tc", "misalignment", "nonlinearity", "saturation"],
)
def test_deterministic_term_alone(model: SensorModel, reading) -> None:  # type: ignore[no-untyped-def]
    """Exact propagation of one term = the angles of the reading written out by hand; the
    Monte Carlo of the same noise-free model gives the same (its samples are the chain)."""
    a = gravity_body(PITCH, ROLL)
    ref_p, ref_r = _direct(reading(a))
    ex = _exact(model)
    np.testing.assert_allclose(ex.pitch_mean_rad, ref_p, rtol=0, atol=1e-13)
    np.testing.assert_allclose(ex.roll_mean_rad, ref_r, rtol=0, atol=1e-13)
    mc = _mc(model, 4, seed=3)
    np.testing.assert_allclose(mc.pitch_mean_rad, ref_p, rtol=0, atol=1e-13)
    np.testing.assert_allclose(mc.pitch_std_rad, 0.0, atol=1e-13)


@pytest.mark.parametrize(
    "model",
    [
        SensorModel(scale_error=[0.02, -0.01, 0.03]),
        SensorModel(scale_tc_per_c=[1e-4, -2e-4, 3e-4], temperature_c=85.0),
        SensorModel(bias_tc_g_per_c=[2e-4, -1e-4, 5e-5], temperature_c=-40.0),
        SensorModel(misalignment=[[0, 0.01, -0.02], [0.005, 0, 0.01], [-0.01, 0.02, 0]]),
        SensorModel(nonlinearity_g_per_g2=[0.01, -0.02, 0.005]),
        SensorModel(bias_instability_g=[2e-3, 1e-3, 3e-3], bandwidth_hz=10.0),
        SensorModel(random_walk_g_per_rts=[1e-3, 2e-3, 1e-3], bandwidth_hz=1.0),
    ],
    ids=[
        "scale",
        "scale_tc",
        "bias_tc",
        "misalignment",
        "nonlinearity",
        "bias_instability",
        "random_walk",
    ],
)
def test_term_with_noise_against_monte_carlo(model: SensorModel) -> None:
    """Each term with white noise (the deterministic ones) or alone (the slow random ones):
    the exact method's mean and sd agree with the Monte Carlo within its standard error."""
    if np.all(model.bias_instability_g == 0) and np.all(model.random_walk_g_per_rts == 0):
        model = model.at(noise_rms_g=2e-3)
    n = 40_000
    ex = _exact(model)
    mc = _mc(model, n, seed=21)
    assert np.all(np.abs(ex.pitch_mean_rad - mc.pitch_mean_rad) <= Z * mc.pitch_mean_se_rad)
    assert np.all(np.abs(ex.roll_mean_rad - mc.roll_mean_rad) <= Z * mc.roll_mean_se_rad)
    assert np.all(np.abs(ex.pitch_std_rad - mc.pitch_std_rad) <= Z * mc.pitch_std_se_rad)
    assert np.all(np.abs(ex.roll_std_rad - mc.roll_std_rad) <= Z * mc.roll_std_se_rad)
    assert np.all(ex.pitch_std_rad > 0)


def test_only_and_without() -> None:
    full = SensorModel(
        bias_g=0.01, scale_error=0.02, noise_rms_g=1e-3, lsb_per_g=1024.0, range_g=2.0
    )
    only_bias = full.only("bias")
    assert np.all(only_bias.bias_g == 0.01) and np.all(only_bias.scale_error == 0)
    assert only_bias.quantizer is None and only_bias.noise_rms_g is None
    no_q = full.without("quantization")
    assert no_q.quantizer is None and no_q.noise_rms_g is not None
    with pytest.raises(ValueError, match="unknown sensor error term"):
        full.only("gain")


# ----------------------------------------------------------------- noise alone


@pytest.mark.parametrize(
    "model",
    [
        SensorModel(noise_density_g_per_rthz=[100e-6, 150e-6, 200e-6], bandwidth_hz=50.0),
        SensorModel(noise_rms_g=[2e-3, 1e-3, 3e-3]),
        SensorModel(noise_rms_g=1e-3, bias_g=0.01, scale_error=0.02),
    ],
    ids=["density", "rms", "with-bias-and-scale"],
)
def test_noise_alone_against_monte_carlo(model: SensorModel) -> None:
    n = 40_000
    ex = _exact(model)
    mc = _mc(model, n, seed=11)
    assert np.all(np.abs(ex.pitch_mean_rad - mc.pitch_mean_rad) <= Z * mc.pitch_mean_se_rad)
    assert np.all(np.abs(ex.roll_mean_rad - mc.roll_mean_rad) <= Z * mc.roll_mean_se_rad)
    assert np.all(np.abs(ex.pitch_std_rad - mc.pitch_std_rad) <= Z * mc.pitch_std_se_rad)
    assert np.all(np.abs(ex.roll_std_rad - mc.roll_std_rad) <= Z * mc.roll_std_se_rad)


def test_noise_density_over_bandwidth() -> None:
    m = SensorModel(noise_density_g_per_rthz=250e-6, bandwidth_hz=100.0)
    np.testing.assert_allclose(m.white_noise_std_g, 250e-6 * math.sqrt(math.pi / 2 * 100.0))
    brick = m.at(enbw_factor=1.0)
    np.testing.assert_allclose(brick.white_noise_std_g, 250e-6 * 10.0)
    with pytest.raises(ValueError, match="needs a bandwidth"):
        _ = SensorModel(noise_density_g_per_rthz=1e-4).white_noise_std_g


# ----------------------------------------------------------------- averaging and Allan terms


def test_allan_deviation_white_then_floor_then_walk() -> None:
    nd, b, k = 100e-6, 20e-6, 1e-6
    m = SensorModel(
        noise_density_g_per_rthz=nd,
        bandwidth_hz=100.0,
        bias_instability_g=b,
        random_walk_g_per_rts=k,
    )
    tau = np.array([0.01, 0.1, 1.0, 10.0, 1e4])
    sig = m.allan_deviation_g(tau)[:, 0]
    expected = np.sqrt(nd**2 / (2 * tau) + (BIAS_INSTABILITY_FACTOR * b) ** 2 + k**2 * tau / 3)
    np.testing.assert_allclose(sig, expected, rtol=1e-12)
    white_only = m.only("noise").allan_deviation_g(tau)[:, 0]
    # white noise alone falls as 1/sqrt(tau) (once tau exceeds one sample's tau_1)
    np.testing.assert_allclose(white_only[1:] * np.sqrt(tau[1:]), nd / math.sqrt(2), rtol=1e-12)
    # a single sample is never beaten by "averaging" over less than one sample
    assert m.only("noise").allan_deviation_g(1e-6)[0] == pytest.approx(m.white_noise_std_g[0])


def test_averaging_matches_independent_samples() -> None:
    """Samples from a filter of ENBW E are independent at 2E samples/s; averaging N of them
    over tau = N / (2E) gives the variance ND^2 / (2 tau) of the model."""
    nd, bw = 200e-6, 25.0
    m = SensorModel(noise_density_g_per_rthz=nd, bandwidth_hz=bw)
    enbw = m.enbw_hz
    assert enbw is not None
    n_avg = 64
    tau = n_avg / (2.0 * enbw)
    gen = np.random.default_rng(5)
    a = np.zeros((20_000, n_avg, 3))
    means = m.measure(a, rng=gen).accel_g.mean(axis=1)
    sd = m.at(averaging_s=tau).reading_noise_std_g[0]
    n = means.shape[0]
    se = sd / math.sqrt(2 * (n - 1))
    assert abs(means[:, 0].std(ddof=1) - sd) <= Z * se
    np.testing.assert_allclose(sd, nd / math.sqrt(2 * tau))


def test_averaged_reading_against_monte_carlo() -> None:
    m = SensorModel(
        noise_density_g_per_rthz=300e-6,
        bandwidth_hz=50.0,
        bias_g=0.005,
        averaging_s=0.5,
        bias_instability_g=30e-6,
    )
    ex = _exact(m)
    mc = _mc(m, 40_000, seed=2)
    assert np.all(np.abs(ex.pitch_std_rad - mc.pitch_std_rad) <= Z * mc.pitch_std_se_rad)
    assert np.all(np.abs(ex.pitch_mean_rad - mc.pitch_mean_rad) <= Z * mc.pitch_mean_se_rad)


# ----------------------------------------------------------------- quantisation


def _brute_moments(
    q: Quantizer, y: float, s: float, n: int, seed: int
) -> tuple[float, float, float]:
    """Sample mean, sample variance and the standard error of the variance,
    sqrt((m4 - v^2) / n) from the sample's fourth central moment (the quantised law can be
    far from normal: few levels, large kurtosis)."""
    gen = np.random.default_rng(seed)
    v = q(y + s * gen.standard_normal(n))
    d = v - v.mean()
    var = float(np.mean(d**2))
    m4 = float(np.mean(d**4))
    return float(v.mean()), float(v.var(ddof=1)), math.sqrt(max(m4 - var**2, 0.0) / n)


@pytest.mark.parametrize("ratio", [0.0, 0.05, 0.2, 0.45, 1.0, 3.0, 4.5, 10.0])
@pytest.mark.parametrize("frac", [0.0, 0.23, 0.5, 0.81])
def test_quantised_gaussian_moments(ratio: float, frac: float) -> None:
    q = Quantizer(step_g=0.004, origin_g=-0.0013)
    y = q.origin_g + q.step_g * (17 + frac)
    s = ratio * q.step_g
    mean, var = q.moments(y, s)
    if ratio == 0.0:
        assert mean == q(y) and var == 0.0
        return
    n = 200_000
    m_mc, v_mc, v_se = _brute_moments(q, y, s, n, seed=int(100 * ratio + 10 * frac))
    sd = math.sqrt(var)
    assert abs(m_mc - mean) <= Z * sd / math.sqrt(n) + 1e-15
    if ratio < 1.0:
        # Rare level changes (few in the sample) leave the sample's m4 unresolved; bound it
        # instead: the law lies within (1/2 + 8 r) LSB of the mean, so m4 <= that^2 var.
        v_se = max(v_se, math.sqrt(var / n) * q.step_g * (0.5 + 8 * ratio))
    assert abs(v_mc - var) <= Z * v_se + 1e-15


def test_quantisation_regimes() -> None:
    q = Quantizer(step_g=0.01)
    y = np.linspace(-0.05, 0.05, 1001) + 1.3e-5  # no y within 10 sigma of a decision level
    # far below one LSB: the staircase, no variance
    mean, var = q.moments(y, 1e-6)
    np.testing.assert_allclose(mean, q(y), atol=1e-12)
    assert var.max() < 1e-20
    # far above: unbiased, variance s^2 + LSB^2 / 12
    mean, var = q.moments(y, 0.05)
    np.testing.assert_allclose(mean, y, atol=1e-15)
    np.testing.assert_allclose(var, 0.05**2 + 0.01**2 / 12, rtol=1e-12)
    # continuity at the switch from the level sum to its smooth limit
    lo = q.moments(y, 0.01 * (4.0 - 1e-9))
    hi = q.moments(y, 0.01 * (4.0 + 1e-9))
    np.testing.assert_allclose(lo[0], hi[0], atol=1e-14)
    np.testing.assert_allclose(lo[1], hi[1], rtol=1e-7)
    assert q.max_mean_error_g(0.0) == 0.005
    assert q.max_mean_error_g(0.01) < 1e-9


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.2, 0.2), st.floats(0.0, 0.02))
def test_quantised_mean_within_half_lsb(y: float, s: float) -> None:
    q = Quantizer(step_g=0.01, code_min=-100, code_max=100)
    mean, var = q.moments(y, s)
    assert abs(float(mean) - y) <= 0.005 + 1e-12
    assert float(var) >= 0.0


def test_saturating_codes() -> None:
    q = Quantizer(step_g=0.01, code_min=-10, code_max=9)
    mean, _ = q.moments(np.array([5.0, -5.0]), 0.001)
    np.testing.assert_allclose(mean, [0.09, -0.10])
    np.testing.assert_array_equal(q.codes(np.array([5.0, -5.0])), [9, -10])


def _quantised_part(noise_rms_g: float) -> SensorModel:
    # A coarse 8.1 mg LSB so that the staircase shows (123.4 LSB/g keeps the test attitudes
    # off the decision levels, where the mean is the midpoint of two levels).
    return SensorModel(lsb_per_g=123.4, output_bits=10, range_g=2.0, noise_rms_g=noise_rms_g)


def test_staircase_below_one_lsb() -> None:
    """Noise far below one LSB: the error is the deterministic staircase f(Q(a)) - f(a),
    not a noise of LSB/sqrt(12); the exact method and the Monte Carlo agree on it."""
    m = _quantised_part(1e-5)
    a = gravity_body(PITCH, ROLL)
    q = m.quantizer
    assert q is not None
    ref_p, ref_r = _direct(q(a))
    ex = _exact(m)
    np.testing.assert_allclose(ex.pitch_mean_rad, ref_p, atol=1e-9)
    np.testing.assert_allclose(ex.roll_mean_rad, ref_r, atol=1e-9)
    lsb_noise_rad = m.lsb_g / math.sqrt(12)  # type: ignore[operator]
    assert np.all(ex.pitch_std_rad < 0.01 * lsb_noise_rad)
    assert np.max(np.abs(ref_p)) > 0.2 * m.lsb_g  # type: ignore[operator]  # a real staircase
    mc = _mc(m, 2_000, seed=4)
    assert np.all(np.abs(mc.pitch_mean_rad - ex.pitch_mean_rad) <= Z * mc.pitch_mean_se_rad + 1e-12)
    assert np.all(np.abs(mc.roll_mean_rad - ex.roll_mean_rad) <= Z * mc.roll_mean_se_rad + 1e-12)


@pytest.mark.parametrize("noise_lsb", [0.25, 0.5, 3.0])
def test_quantised_noise_against_monte_carlo(noise_lsb: float) -> None:
    """In between and above one LSB the Monte Carlo is the reference; the closed-form mean
    and variance of the quantised Gaussian carried through the exact method agree."""
    m = _quantised_part(noise_lsb / 123.4)
    ex = _exact(m)
    mc = _mc(m, 40_000, seed=int(noise_lsb * 100))
    assert np.all(np.abs(ex.pitch_mean_rad - mc.pitch_mean_rad) <= Z * mc.pitch_mean_se_rad)
    assert np.all(np.abs(ex.roll_mean_rad - mc.roll_mean_rad) <= Z * mc.roll_mean_se_rad)
    assert np.all(np.abs(ex.pitch_std_rad - mc.pitch_std_rad) <= Z * mc.pitch_std_se_rad)
    assert np.all(np.abs(ex.roll_std_rad - mc.roll_std_rad) <= Z * mc.roll_std_se_rad)
    if noise_lsb >= 3.0:
        sd = math.hypot(noise_lsb / 123.4, 1 / 123.4 / math.sqrt(12))
        np.testing.assert_allclose(m.noise_covariance(np.zeros(3))[0, 0], sd**2, rtol=1e-12)


# ----------------------------------------------------------------- the chain to the MCU


def test_adc_chain_codes() -> None:
    """ADXL325-like analog part, 174 mV/g, 1.5 V at 0 g, 12-bit ADC at 3.0 V."""
    m = SensorModel(
        adc=AdcChain(bits=12, vref_v=3.0, sensitivity_mv_per_g=174.0, zero_g_voltage_v=1.5),
        range_g=5.0,
    )
    r = m.measure(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]), rng=0)
    assert r.counts is not None
    lsb_v = 3.0 / 4096
    expected = np.floor((1.5 + 0.174 * np.array([[0, 0, 1.0], [0, 0, -1.0]])) / lsb_v + 0.5)
    np.testing.assert_array_equal(r.counts, expected)
    np.testing.assert_allclose(r.accel_g, (r.counts * lsb_v - 1.5) / 0.174)
    assert m.lsb_g == pytest.approx(lsb_v / 0.174)


def test_digital_chain_and_saturation() -> None:
    m = SensorModel(lsb_per_g=1024.0, output_bits=12, range_g=2.0)
    r = m.measure(np.array([[0.5, -3.0, 1.0004]]))
    assert r.counts is not None
    np.testing.assert_array_equal(r.counts, [[512, -2048, 1024]])
    np.testing.assert_allclose(r.accel_g, r.counts / 1024.0)


def test_measure_temperature_broadcasts() -> None:
    m = SensorModel(bias_tc_g_per_c=1e-4)
    a = np.zeros((4, 3))
    r = m.measure(a, temperature_c=np.array([25.0, 35.0, 45.0, -15.0]))
    np.testing.assert_allclose(r.accel_g[:, 0], [0.0, 1e-3, 2e-3, -4e-3])
    assert r.counts is None


def test_invalid_models() -> None:
    with pytest.raises(ValueError, match="zero diagonal"):
        SensorModel(misalignment=np.eye(3))
    with pytest.raises(ValueError, match="either a digital output"):
        SensorModel(lsb_per_g=100.0, adc=AdcChain(10, 3.3, 300.0, 1.65))
    with pytest.raises(ValueError, match="bias_instability_g must be >= 0"):
        SensorModel(bias_instability_g=-1.0)


def test_tilt_noise_against_averaging_time() -> None:
    """Pitch noise at level falls as 1/sqrt(tau) while white noise dominates, then stops at
    the bias-instability floor 0.664 B (the angles see the Allan deviation of the axis)."""
    nd, b = 100e-6, 5e-6
    base = SensorModel(
        noise_density_g_per_rthz=nd,
        bandwidth_hz=50.0,
        bias_instability_g=b,
        lsb_per_g=2**20 / 4.0,
        range_g=2.0,
    )
    tau = np.array([0.01, 0.04, 1e5])
    sd = np.array(
        [propagate(0.0, 0.0, base.at(averaging_s=t), method="exact").pitch_std_rad for t in tau]
    )
    allan = np.sqrt(nd**2 / (2 * tau) + (BIAS_INSTABILITY_FACTOR * b) ** 2)
    # The 3.8 ug LSB is dithered: each sample carries LSB^2/12 more, averaged like the noise.
    lsb = base.lsb_g
    assert lsb is not None
    quant = 1.0 + lsb**2 / 12.0 / base.sample_noise_std_g[0] ** 2
    expected = allan * np.sqrt(quant)
    # what is left is the exact method's second-order term, relative size ~ sigma^2 < 1e-6
    np.testing.assert_allclose(sd, expected, rtol=1e-6)
    assert sd[1] / sd[0] == pytest.approx(0.5, rel=0.01)
    assert sd[2] == pytest.approx(BIAS_INSTABILITY_FACTOR * b, rel=0.01)
