"""Degenerate geometry: pitch at +/-90 deg, a zero or non-finite vector, orientations that
leave calibration parameters unobservable. Each gets a defined result with a flag, or a
clear error; never a silently wrong number."""

from __future__ import annotations

import math

import numpy as np
import pytest

from inclino.calibration import calibrate_six_position, calibrate_turntable
from inclino.calibration.six_position import SIX_POSITIONS
from inclino.design.propagation import propagate
from inclino.errors import InputError
from inclino.flags import TiltFlag
from inclino.sensor.error_source import GaussianAccelError
from inclino.tilt import gravity_body, tilt


@pytest.mark.parametrize("formula", ["atan2", "asin"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pitch_at_90_gives_pitch_and_flags_roll(formula: str, sign: float) -> None:
    r = tilt(np.array([-sign, 0.0, 0.0]), pitch_formula=formula)  # type: ignore[arg-type]
    assert math.degrees(float(r.pitch)) == pytest.approx(90.0 * sign)
    assert math.isnan(float(r.roll))
    assert TiltFlag(int(r.flags)) & TiltFlag.ROLL_UNOBSERVABLE


def test_near_90_roll_is_returned_but_flagged() -> None:
    a = gravity_body(np.radians(89.5), np.radians(30.0))
    r = tilt(a)
    assert math.isfinite(float(r.roll)) and TiltFlag(int(r.flags)) & TiltFlag.NEAR_SINGULAR


@pytest.mark.parametrize(
    "a", [(0.0, 0.0, 0.0), (np.inf, 0.0, 1.0), (np.nan, 0.0, 1.0), (0.0, -np.inf, 0.0)]
)
def test_a_zero_or_non_finite_vector_is_flagged_never_an_angle(a: tuple[float, ...]) -> None:
    r = tilt(np.array(a))
    assert math.isnan(float(r.pitch)) and math.isnan(float(r.roll))
    assert TiltFlag(int(r.flags)) & TiltFlag.ZERO_VECTOR


def test_asin_beyond_its_domain_is_flagged() -> None:
    r = tilt(np.array([1.02, 0.0, 0.0]), pitch_formula="asin")
    assert math.isnan(float(r.pitch)) and TiltFlag(int(r.flags)) & TiltFlag.ASIN_DOMAIN


def test_exact_propagation_at_90_is_defined() -> None:
    s = propagate(math.pi / 2, 0.0, GaussianAccelError.paper(), method="exact")
    assert all(math.isfinite(float(v)) for v in (s.pitch_mean, s.pitch_std, s.roll_std))


@pytest.mark.parametrize("method", ["paper", "linear"])
def test_first_order_propagation_at_90_is_not_a_huge_finite_number(method: str) -> None:
    s = propagate(math.pi / 2, 0.0, GaussianAccelError.paper(), method=method)  # type: ignore[arg-type]
    for v in (s.roll_mean, s.roll_std):
        assert not (math.isfinite(float(v)) and abs(float(v)) > 1e3)


# ----------------------------------------------------------------------------- calibration


def _at(
    pitch_deg: np.ndarray, roll_deg: np.ndarray, n: int = 20, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    p, r = np.repeat(np.radians(pitch_deg), n), np.repeat(np.radians(roll_deg), n)
    return gravity_body(p, r) + 1e-3 * rng.standard_normal((p.size, 3)), p, r


def test_a_pitch_sweep_only_names_the_parameters_it_cannot_see() -> None:
    pitch = np.arange(-80.0, 81.0, 20.0)
    a, p, r = _at(pitch, np.zeros_like(pitch))
    cal = calibrate_turntable(a, p, r, unit="g")
    text = " ".join(cal.warnings)
    assert "do not excite" in text and "T_yy" in text  # y never sees gravity at roll 0
    # The unobserved terms stay at their nominal value: no number is invented for them.
    assert "nominal value" in text


def test_a_single_orientation_is_refused_by_the_turntable_fit() -> None:
    a, p, r = _at(np.array([0.0]), np.array([0.0]), n=200)
    with pytest.raises(InputError, match="distinct orientations"):
        calibrate_turntable(a, p, r, unit="g")


def _six(faces: list[str], n: int = 50) -> tuple[np.ndarray, dict[str, tuple[int, int]]]:
    rng = np.random.default_rng(1)
    rows, sections = [], {}
    for k, name in enumerate(SIX_POSITIONS):
        axis, sign = SIX_POSITIONS[faces[k]]
        g = np.zeros(3)
        g[axis] = sign
        rows.append(g + 1e-3 * rng.standard_normal((n, 3)))
        sections[name] = (k * n, (k + 1) * n)
    return np.concatenate(rows), sections


def test_six_position_with_the_faces_right_is_accepted() -> None:
    a, sections = _six(list(SIX_POSITIONS))
    cal = calibrate_six_position(a, sections, unit="g")
    assert np.allclose(cal.matrix, np.eye(3), atol=2e-3)


@pytest.mark.parametrize(
    "faces",
    [
        ["x_p"] * 6,  # one orientation held throughout
        ["x_a", "x_p", "y_p", "y_a", "z_p", "z_a"],  # x's sections swapped
        ["x_p", "x_a", "z_p", "z_a", "y_p", "y_a"],  # y and z exchanged
        ["x_p", "x_a", "y_p", "y_a", "z_p", "z_p"],  # z never turned over
    ],
)
def test_six_position_with_faces_that_cannot_be_right_is_refused(faces: list[str]) -> None:
    a, sections = _six(faces)
    with pytest.raises(InputError, match="does not turn from"):
        calibrate_six_position(a, sections, unit="g")


def test_six_position_in_counts_checks_the_faces_whatever_the_offset() -> None:
    a, sections = _six(list(SIX_POSITIONS))
    counts = 2048.0 + 1000.0 * a
    cal = calibrate_six_position(counts, sections, unit="counts")
    assert np.allclose(cal.bias, 2048.0, atol=1.0)
    swapped, _ = _six(["x_a", "x_p", "y_p", "y_a", "z_p", "z_a"])
    with pytest.raises(InputError, match="axis x"):
        calibrate_six_position(2048.0 + 1000.0 * swapped, sections, unit="counts")
