"""The blocked, multi-threaded tilt kernel against the plain numpy evaluation.

The numpy fast path (INCLINO_KERNELS=numpy). Stated tolerance: none. The fast path applies the same ufuncs to the same values (on
contiguous copies of the columns), so pitch, roll and flags must be identical, bit for bit,
NaN for NaN, in float64 and in float32, for any number of threads.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from inclino import TiltFlag, tilt

# the numpy fast path (the compiled kernel has tests of its own: tests/test_kernels.py)
pytestmark = pytest.mark.usefixtures("numpy_kernels")

tilt_module = sys.modules["inclino.tilt"]
_tilt_reference = tilt_module._tilt_reference
BLOCK = tilt_module.TILT_BLOCK_SAMPLES


def _reference(a: np.ndarray, **kw: object) -> object:
    opts = dict(
        pitch_formula="atan2",
        roll_formula="atan2",
        gravity_g=1.0,
        mu=0.01,
        near_singular_pitch_rad=tilt_module.NEAR_SINGULAR_PITCH_RAD,
    )
    opts.update(kw)
    return _tilt_reference(a, **opts)


def _assert_same(fast: object, ref: object) -> None:
    for name in ("pitch_rad", "roll_rad", "flags"):
        f, r = getattr(fast, name), getattr(ref, name)
        assert f.dtype == r.dtype and f.shape == r.shape, name
        np.testing.assert_array_equal(f, r, err_msg=name, strict=True)


def _tilted(n: int, rng: np.random.Generator, max_pitch: float = 1.5) -> np.ndarray:
    """Vectors of about 1 g at random attitudes with 1 mg noise."""
    th = rng.uniform(-max_pitch, max_pitch, n)
    ga = rng.uniform(-np.pi, np.pi, n)
    a = np.stack([-np.sin(th), np.cos(th) * np.sin(ga), np.cos(th) * np.cos(ga)], axis=-1)
    return a + rng.normal(0.0, 1e-3, a.shape)


def _with_specials(a: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Sprinkle every special case into a few blocks: zeros, NaN, inf, a_y = a_z = 0,
    vectors on either side of the near-singular limit, tiny and huge values."""
    a = a.copy()
    lim = tilt_module.NEAR_SINGULAR_PITCH_RAD
    specials = [
        [0.0, 0.0, 0.0],
        [np.nan, 0.0, 1.0],
        [0.0, np.inf, 1.0],
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [-np.sin(lim), np.cos(lim), 0.0],
        [-np.sin(lim + 1e-9), 0.0, np.cos(lim + 1e-9)],
        [-np.sin(lim - 1e-9), 0.0, np.cos(lim - 1e-9)],
        [1e-200, 1e-200, 0.0],
        [1e200, 1.0, 1.0],
        [0.0, -0.0, -0.0],
        [0.3, 0.0, -0.0],
    ]
    n_blocks = a.shape[0] // BLOCK
    for i, v in enumerate(specials):
        at = (i * 7919) % max(1, n_blocks) * BLOCK + int(rng.integers(0, BLOCK))
        a[at % a.shape[0]] = v
    return a


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("workers", [1, 2])
def test_blocked_kernel_is_the_reference_bit_for_bit(dtype: type, workers: int) -> None:
    rng = np.random.default_rng(7)
    with np.errstate(all="ignore"):  # the specials overflow and divide by zero on purpose
        a = _with_specials(_tilted(5 * BLOCK + 123, rng), rng).astype(dtype)
        fast = tilt(a, workers=workers)
        ref = _reference(a)
    _assert_same(fast, ref)
    assert fast.pitch_rad.dtype == dtype
    # the special cases did reach the fast path's fallbacks and got their flags
    assert np.count_nonzero(fast.flags & TiltFlag.ZERO_VECTOR) >= 3
    assert np.count_nonzero(fast.flags & TiltFlag.NEAR_SINGULAR) > 0


def test_random_directions_near_singular_everywhere() -> None:
    """Unit vectors in every direction: every block holds near-singular vectors."""
    rng = np.random.default_rng(3)
    a = rng.normal(size=(3 * BLOCK + 5, 3))
    _assert_same(tilt(a, workers=2), _reference(a))


@pytest.mark.parametrize(
    "kw",
    [
        dict(pitch_formula="asin"),
        dict(roll_formula="regularized", mu=0.05),
        dict(pitch_formula="asin", gravity_g=1.02),
        dict(near_singular_pitch_rad=0.05),
        dict(near_singular_pitch_rad=np.deg2rad(60.0)),
    ],
)
def test_other_formulas_and_limits(kw: dict[str, object]) -> None:
    rng = np.random.default_rng(11)
    a = _tilted(2 * BLOCK + 77, rng)
    _assert_same(tilt(a, workers=2, **kw), _reference(a, **kw))  # type: ignore[arg-type]


def test_shapes_and_non_contiguous_input() -> None:
    rng = np.random.default_rng(5)
    a = _tilted(4 * BLOCK, rng).reshape(8, -1, 3)
    fast = tilt(a)
    assert fast.pitch_rad.shape == (8, BLOCK // 2)
    _assert_same(fast, _reference(a))
    t = np.asfortranarray(a)
    _assert_same(tilt(t), _reference(t))
    strided = _tilted(2 * BLOCK + 1, rng)[::2]
    _assert_same(tilt(strided), _reference(strided))


def test_workers_must_be_positive() -> None:
    with pytest.raises(ValueError, match="workers"):
        tilt(np.zeros((2 * BLOCK, 3)) + 1.0, workers=0)


def test_wrap_angle_keeps_the_bits_of_the_remainder() -> None:
    """wrap_angle's fast path against (x + pi) % (2 pi) - pi itself, edges included."""
    rng = np.random.default_rng(0)
    x = np.concatenate(
        [
            rng.uniform(-3 * np.pi, 3 * np.pi, 100_000),
            [
                -np.pi,
                np.pi,
                0.0,
                -0.0,
                -1e-17,
                1e-17,
                2 * np.pi,
                -2 * np.pi,
                3 * np.pi - 1e-9,
                -3 * np.pi,
                np.pi - 1e-16,
                -np.pi - 1e-16,
            ],
        ]
    )
    wrap = tilt_module.wrap_angle
    plain = (x + np.pi) % (2.0 * np.pi) - np.pi
    np.testing.assert_array_equal(wrap(x), plain)
    wide = np.concatenate([x, [40.0, -1e6, np.nan, np.inf]])
    with np.errstate(invalid="ignore"):
        np.testing.assert_array_equal(wrap(wide), (wide + np.pi) % (2.0 * np.pi) - np.pi)
    assert wrap(np.float64(4.0)) == (4.0 + np.pi) % (2.0 * np.pi) - np.pi


@pytest.mark.parametrize("n", [100, 3 * BLOCK + 1])
def test_out_arrays_are_filled_and_reused(n: int) -> None:
    rng = np.random.default_rng(9)
    out = tilt(_tilted(n, rng))
    for _ in range(2):  # the same arrays, chunk after chunk
        a = _tilted(n, rng)
        res = tilt(a, out=out)
        assert res is out
        _assert_same(res, _reference(a))
    with pytest.raises(ValueError, match="out.pitch_rad"):
        tilt(_tilted(n, rng).astype(np.float32), out=out)
    with pytest.raises(ValueError, match="shape"):
        tilt(_tilted(n + 1, rng), out=out)
