"""Error budget: the paper's numbers, combination rules, signs, temperature, quantisation bound."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from inclino.design.budget import Envelope, error_budget, k_sigma, plot_budget
from inclino.design.propagation import propagate
from inclino.sensor import SensorModel
from inclino.tilt import gravity_body, tilt, wrap_angle

SIXTY = math.radians(60.0)


def _term(budget, name):  # type: ignore[no-untyped-def]
    return next(t for t in budget.terms if t.name == name)


def test_paper_setting() -> None:
    """Paper: N(0.012 g, 0.001 g) per axis, asin pitch, |pitch| <= 60 deg."""
    m = SensorModel(name="paper", bias_g=0.012, noise_rms_g=0.001)
    b = error_budget(m, Envelope(SIXTY), pitch_formula="asin")
    bias, noise = _term(b, "bias"), _term(b, "noise")
    # worst sign at -60 deg: asin(sin 60 + 0.012) - 60 deg exactly (paper, first order: 1.3751)
    exact = math.asin(math.sin(SIXTY) + 0.012) - SIXTY
    assert bias.pitch_rad == pytest.approx(exact, rel=1e-12)
    assert math.degrees(exact) == pytest.approx(1.4051, abs=1e-4)
    # roll: paper's extreme 1.9447 deg at 60 deg (135 deg roll); exact differs at 2nd order
    assert math.degrees(bias.roll_rad) == pytest.approx(1.9447, abs=2e-3)
    # noise: k sigma / cos 60 (paper Eqs 9, 10 at 60 deg: 0.1146 deg)
    assert math.degrees(noise.pitch_rad) == pytest.approx(b.k * 0.114592, rel=1e-4)
    assert math.degrees(noise.roll_rad) == pytest.approx(b.k * 0.114592, rel=1e-4)
    assert b.dominant() == "bias"


def test_combination_rules() -> None:
    m = SensorModel(
        bias_g=[0.002, 0.001, 0.003],
        scale_error=0.005,
        noise_rms_g=5e-4,
        misalignment=2e-3 * (1 - np.eye(3)),
        nonlinearity_g_per_g2=1e-3,
    )
    b = error_budget(m, Envelope(SIXTY))
    for axis in ("pitch", "roll"):
        parts = [getattr(t, f"{axis}_rad") for t in b.terms]
        worst, rss = getattr(b, f"{axis}_worst_rad"), getattr(b, f"{axis}_rss_rad")
        assert rss <= worst <= sum(parts) + 1e-15
        assert worst >= max(parts) and rss >= max(parts) - 1e-15
        assert rss >= math.sqrt(sum(p * p for p in parts)) / math.sqrt(len(parts))


def test_worst_sign_is_never_exceeded() -> None:
    """No sign pattern of the datasheet magnitudes gives more than the budget's term."""
    mag = np.array([[0, 3e-3, 1e-3], [2e-3, 0, 4e-3], [1e-3, 2e-3, 0]])
    env = Envelope(SIXTY, pitch_points=13, roll_points=25)
    b = error_budget(SensorModel(misalignment=mag, scale_error=[0.01, 0.02, 0.005]), env)
    pitch, roll = env.grid()
    th, ga = np.meshgrid(pitch, roll, indexing="ij")
    a = gravity_body(th, ga)
    gen = np.random.default_rng(0)
    worst_p = worst_r = 0.0
    for _ in range(200):
        s = gen.choice([-1.0, 1.0], size=(3, 3)) * (1 - np.eye(3))
        r = tilt(a @ (np.eye(3) + s * mag).T)
        worst_p = max(worst_p, float(np.max(np.abs(r.pitch - th))))
        worst_r = max(worst_r, float(np.max(np.abs(wrap_angle(r.roll - ga)))))
    mis = _term(b, "misalignment")
    assert worst_p <= mis.pitch_rad + 1e-15 and worst_r <= mis.roll_rad + 1e-15
    assert worst_p >= 0.9 * mis.pitch_rad  # random patterns come close to the worst one


def test_drift_scales_with_the_temperature_span() -> None:
    m = SensorModel(bias_tc_g_per_c=1e-5, scale_tc_per_c=1e-5)
    narrow = error_budget(m, Envelope(SIXTY, temperature_min_c=15, temperature_max_c=55))
    wide = error_budget(m, Envelope(SIXTY, temperature_min_c=-35, temperature_max_c=85))
    for name in ("bias_tc", "scale_tc"):
        ratio = _term(wide, name).pitch_rad / _term(narrow, name).pitch_rad
        assert ratio == pytest.approx(2.0, rel=1e-3)  # 60 degC vs 30 degC from 25 degC
    none = error_budget(m, Envelope(SIXTY))
    assert [t.name for t in none.terms] == []  # at 25 degC only: no drift


def test_quantisation_bound_covers_the_staircase() -> None:
    m = SensorModel(lsb_per_g=100.3, output_bits=10, range_g=2.0)
    env = Envelope(SIXTY, pitch_points=241, roll_points=181)
    b = error_budget(m, env)
    pitch, roll = env.grid()
    th, ga = np.meshgrid(pitch, roll, indexing="ij")
    a = gravity_body(th, ga)
    q = m.quantizer
    assert q is not None
    r = tilt(q(a))
    stair_p = float(np.max(np.abs(r.pitch - th)))
    stair_r = float(np.max(np.abs(wrap_angle(r.roll - ga))))
    qt = _term(b, "quantization")
    assert stair_p <= qt.pitch_rad and stair_r <= qt.roll_rad
    assert stair_p >= 0.5 * qt.pitch_rad  # and the bound is not loose by much
    # noise of several LSB dithers the quantiser: its bias vanishes, its noise remains
    dithered = error_budget(m.at(noise_rms_g=3.0 / 100.3), env)
    assert _term(dithered, "quantization").pitch_rad < 1e-9 * qt.pitch_rad


def test_noise_term_against_monte_carlo() -> None:
    m = SensorModel(noise_rms_g=[1e-3, 2e-3, 1.5e-3])
    env = Envelope(0.0, pitch_points=1, roll_points=8)
    b = error_budget(m, env, confidence=0.9545)
    pitch, roll = env.grid()
    mc = propagate(
        np.zeros_like(roll), roll, m, method="monte-carlo", samples=40_000, rng=9, workers=1
    )
    i = int(np.argmax(mc.roll_std))
    sd = mc.roll_std[i]
    assert _term(b, "noise").roll_rad == pytest.approx(b.k * sd, abs=b.k * 4.5 * mc.roll_std_se[i])


def test_k_sigma() -> None:
    assert k_sigma(0.9973) == pytest.approx(3.0, abs=1e-4)
    assert k_sigma(0.95) == pytest.approx(1.959964, abs=1e-6)
    with pytest.raises(ValueError):
        k_sigma(1.0)


def test_envelope_checks() -> None:
    with pytest.raises(ValueError, match="pitch range"):
        Envelope(math.radians(90.0))
    with pytest.raises(ValueError, match="temperature"):
        Envelope(0.5, temperature_min_c=50, temperature_max_c=0)
    pitch, roll = Envelope(0.5, roll_max_rad=math.pi, roll_points=4).grid()
    np.testing.assert_allclose(roll, [-math.pi, -math.pi / 2, 0, math.pi / 2])


def test_table_and_figure(tmp_path: Path) -> None:
    m = SensorModel(name="x", bias_g=1e-3, noise_rms_g=1e-3, lsb_per_g=1024.0, range_g=2.0)
    b = error_budget(m, Envelope(SIXTY, pitch_points=11, roll_points=12))
    d = b.to_dict()
    assert {t["term"] for t in d["terms"]} == {"bias", "quantization", "noise"}
    assert d["pitch_worst_deg"] == pytest.approx(math.degrees(b.pitch_worst_rad))
    path = tmp_path / "budget.png"
    plot_budget(b, str(path))
    assert path.stat().st_size > 10_000
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.mark.parametrize(("ratio", "weight"), [(0.01, 0.0), (5.0, 1.0)])
def test_quantisation_noise_weight(ratio: float, weight: float) -> None:
    """Bare staircase: the noise term is the noise alone (the staircase is the bounded
    systematic term); dithered: the noise carries LSB^2/12 and the systematic term is ~0."""
    lsb = 1 / 100.3
    m = SensorModel(lsb_per_g=100.3, output_bits=10, range_g=2.0, noise_rms_g=ratio * lsb)
    b = error_budget(m, Envelope(SIXTY, pitch_points=7, roll_points=8))
    # atan2 pitch has |grad| = 1 everywhere: the pitch noise term is k times one axis' sd
    sd = math.sqrt((ratio * lsb) ** 2 + weight * lsb**2 / 12)
    assert _term(b, "noise").pitch_rad == pytest.approx(b.k * sd, rel=1e-9)
    q = [t for t in b.terms if t.name == "quantization"]
    if weight == 0.0:
        # LSB/2 on each axis through |grad| = (cos t, sin t |sin r|, sin t |cos r|): at most
        # sqrt(3) LSB/2 (at t = 54.7 deg, r = 45 deg; this grid's best is 0.4 % below)
        assert q[0].pitch_rad == pytest.approx(0.5 * lsb * math.sqrt(3), rel=0.005)
    else:
        assert not q or q[0].pitch_rad < 1e-12
