"""The correctly rounded tilt of a set of inputs: the reference of the compiled kernels'
accuracy tests (tests/test_kernels.py on this CPU, tests/test_kernels_aarch64.py on AArch64).

The inputs are the whole sphere (magnitudes 1e-3 to 1e3) and the flags' edges; the
reference is the formula at the exact input, 80 digits of mpmath, rounded once.
"""

from __future__ import annotations

import functools
import math

import mpmath
import numpy as np

from inclino.tilt import NEAR_SINGULAR_PITCH_RAD as LIMIT

__all__ = [
    "CASES",
    "LIMIT",
    "edge_vectors",
    "exact_angles",
    "inputs",
    "mp",
    "reference",
    "sphere",
    "ulps",
]

# ----------------------------------------------------------------------------------------
# inputs: the whole sphere and the flags' edges


def edge_vectors(dtype: type) -> np.ndarray:
    tiny = float(np.finfo(dtype).tiny)
    big = float(np.sqrt(np.finfo(dtype).max))
    one_up = float(np.nextafter(dtype(1), dtype(2)))
    c = math.cos(LIMIT)
    rows = [
        [0, 0, 1], [0, 0, -1], [0, 1, 0], [0, -1, 0], [1, 0, 0], [-1, 0, 0],
        [0.0, -0.0, -1], [0.0, 0.0, -1], [-0.0, -0.0, 1], [-0.0, 0.5, -0.0],
        [1, 1e-30, 0], [-1, 0, 1e-30], [1, tiny, tiny], [1e-3, 1e-3, 1e-3],
        [one_up, 0, 0.1], [-one_up, 0.1, 0], [0.999, 0.01, 0.02],
        [big, big, 0], [big / 4, 1, 1], [tiny, tiny, tiny], [0, 0, 0], [-0.0, 0, -0.0],
        [np.nan, 0, 1], [0, np.inf, 1], [-np.inf, 0, 0], [1, 1, np.nan],
    ]  # fmt: skip
    # about the near-singular limit: cos(pitch) = c (1 + e), both signs of pitch
    for e in np.linspace(-3e-7, 3e-7, 61):
        r = c * (1 + e)
        s = math.sqrt(1 - r * r)
        rows += [[s, 0.6 * r, 0.8 * r], [-s, -0.8 * r, 0.6 * r]]
    return np.asarray(rows, dtype=dtype)


def sphere(n: int, dtype: type, rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v *= np.exp(rng.uniform(np.log(1e-3), np.log(1e3), (n, 1)))
    v[: n // 4] /= np.linalg.norm(v[: n // 4], axis=1, keepdims=True)  # |a| = 1
    return v.astype(dtype)


def inputs(dtype: type) -> np.ndarray:
    return np.concatenate([edge_vectors(dtype), sphere(3000, dtype, np.random.default_rng(18))])


# ----------------------------------------------------------------------------------------
# the correctly rounded reference


def mp(x: float) -> object:
    return mpmath.mpf(float(x))


def _atan2(y: float, x: object) -> float:
    """atan2 of the float y (its sign of zero kept) and the exact x, as float64."""
    if y == 0:
        neg = math.copysign(1.0, y) < 0
        if x > 0:
            return -0.0 if neg else 0.0
        if x < 0:
            return -math.pi if neg else math.pi
        return math.nan
    return float(mpmath.atan2(mp(y), x))


def exact_angles(
    a: np.ndarray, pitch_formula: str, roll_formula: str, g: float, mu: float, dtype: type
) -> tuple:
    """The formulas at the exact inputs, 80 digits, as float64 (NaN where undefined):
    atan2(-a_x, sqrt(a_y^2 + a_z^2)) or asin(u); atan2(a_y, a_z) or
    atan2(a_y, sign(a_z) sqrt(a_z^2 + mu a_x^2)). The asin's argument u = -a_x / g is the
    quotient rounded in ``dtype``, as the kernel and the numpy reference take it: near
    |u| = 1 asin amplifies that rounding by u / sqrt(1 - u^2) (exact when g = 1)."""
    pitch = np.full(a.shape[0], np.nan)
    roll = np.full(a.shape[0], np.nan)
    with mpmath.workdps(80):
        for i, (ax, ay, az) in enumerate(a.astype(np.float64)):
            if not (np.isfinite(ax) and np.isfinite(ay) and np.isfinite(az)):
                continue
            if pitch_formula == "atan2":
                pitch[i] = _atan2(-ax, mpmath.sqrt(mp(ay) ** 2 + mp(az) ** 2))
            else:
                u = mp(-dtype(ax) / dtype(g))
                if abs(u) <= 1:
                    pitch[i] = float(mpmath.asin(u)) if ax != 0 else -ax
            if roll_formula == "atan2":
                roll[i] = _atan2(ay, mp(az))
            else:
                q = mpmath.sqrt(mp(az) ** 2 + mp(mu) * mp(ax) ** 2)
                roll[i] = _atan2(ay, -q if az < 0 else q)
    return pitch, roll


def ulps(got: np.ndarray, exact: np.ndarray, dtype: type) -> np.ndarray:
    want = exact.astype(dtype)
    return np.abs(got.astype(np.float64) - exact) / np.spacing(np.abs(want)).astype(np.float64)


CASES = [
    ("atan2", "atan2", 1.0),
    ("asin", "atan2", 1.0),
    ("asin", "atan2", 0.98),
    ("atan2", "regularized", 1.0),
]


@functools.cache
def reference(
    dtype: type, pitch_formula: str, roll_formula: str, g: float
) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """One case of :data:`CASES` in ``dtype``: the inputs, mu, and their correctly rounded
    pitch and roll (:func:`exact_angles`), computed once per process (read-only arrays)."""
    a = inputs(dtype)
    mu = float(dtype(0.01))
    out = (a, *exact_angles(a, pitch_formula, roll_formula, g, mu, dtype))
    for x in out:
        x.flags.writeable = False
    return out[0], mu, out[1], out[2]
