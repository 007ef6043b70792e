"""The compiled kernels' C source on AArch64, emulated: the same accuracy as on this CPU.

tests/kernels_driver.c (the kernels without Python) is cross-compiled with the flags of
setup.py for AArch64 and run under qemu-aarch64 (user mode). Where the kernels are built
for AArch64 the baseline instance is the only one, vectorised for the target's baseline
(NEON), with the scalar C library's atan2 and asin (libmvec is used on x86-64 only). It
must meet the tolerances of tests/test_kernels.py:

- tilt: float64 within 4 ulp and float32 within 2 ulp of the correctly rounded value
  (the whole sphere and the flags' edges, every formula), the flags identical to those of
  this CPU's compiled kernels;
- calibration a_cal = M (a - b): bit for bit the x86-64 baseline's (the same operations in
  the same order, no contraction);
- segment sums: within n eps sum |x| of numpy's;
- Monte Carlo: the same Philox draws, so the ten sums of every point agree with this CPU's
  kernel to float32 rounding of the normals (the vector and scalar logf/cosf differ by an
  ulp), and the counts exactly.

Skipped where the cross compiler (gcc-aarch64-linux-gnu) or qemu-user is missing, except
under ``make test`` (INCLINO_REQUIRE_AARCH64=1), which installs them.
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from tilt_reference import CASES, LIMIT, reference, ulps

from inclino import _kernels
from inclino.tilt import _near_threshold, gravity_body

ROOT = Path(__file__).resolve().parents[1]
CC = shutil.which("aarch64-linux-gnu-gcc")
QEMU = shutil.which("qemu-aarch64")
ext = pytest.importorskip("inclino._kernels_ext")

if not (CC and QEMU):
    if os.environ.get("INCLINO_REQUIRE_AARCH64") == "1":
        pytest.fail(
            "INCLINO_REQUIRE_AARCH64=1 but aarch64-linux-gnu-gcc or qemu-aarch64 is missing",
            pytrace=False,
        )
    pytest.skip("no AArch64 cross compiler or qemu-user", allow_module_level=True)
if not (ROOT / "src" / "inclino" / "_ext" / "kernels_core.h").exists():
    pytest.skip("the kernels' C source is not here", allow_module_level=True)


def _setup_flags() -> list[str]:
    """The compile flags of setup.py (its non-Windows ``args`` list): one source for both."""
    tree = ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "args" for t in node.targets
        ):
            value = ast.literal_eval(node.value)
            if "-O3" in value:
                return list(value)
    raise AssertionError("setup.py has no args list with -O3")


@pytest.fixture(scope="module")
def driver(tmp_path_factory: pytest.TempPathFactory) -> Path:
    exe = tmp_path_factory.mktemp("aarch64") / "kernels_driver"
    flags = [f for f in _setup_flags() if f != "-fvisibility=hidden"]
    subprocess.run(
        [CC, *flags, "-static", "-I", str(ROOT / "src/inclino/_ext"),
         "-I", str(ROOT / "firmware/include"), str(ROOT / "tests/kernels_driver.c"),
         "-lm", "-o", str(exe)],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    out = subprocess.run(["file", str(exe)], capture_output=True, text=True).stdout
    assert "aarch64" in out.lower() or not shutil.which("file"), out
    return exe


def _run(driver: Path, kind: str, payload: bytes, tmp_path: Path) -> bytes:
    src, dst = tmp_path / f"{kind}.in", tmp_path / f"{kind}.out"
    src.write_bytes(payload)
    done = subprocess.run([QEMU, str(driver), kind, str(src), str(dst)],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "baseline"  # the only instance outside x86-64
    return dst.read_bytes()


def _i64(*v: int) -> bytes:
    return np.asarray(v, dtype=np.int64).tobytes()


def _f64(*v: float) -> bytes:
    return np.asarray(v, dtype=np.float64).tobytes()


def _x86(isa: str = "baseline") -> None:
    """Select one instruction set of this CPU's compiled kernels."""
    _kernels.reset()
    ext.set_isa(isa)


@pytest.mark.parametrize("dtype, max_ulp", [(np.float64, 4.0), (np.float32, 2.0)])
@pytest.mark.parametrize("pitch_formula, roll_formula, g", CASES)
def test_tilt_on_aarch64_within_the_stated_ulps(
    driver: Path, tmp_path: Path, dtype: type, max_ulp: float,
    pitch_formula: str, roll_formula: str, g: float,
) -> None:  # fmt: skip
    a, mu, exact_p, exact_r = reference(dtype, pitch_formula, roll_formula, g)
    n, item = a.shape[0], np.dtype(dtype).itemsize
    pf, rf = pitch_formula == "asin", roll_formula == "regularized"
    cos_near = _near_threshold(LIMIT, np.dtype(dtype))
    raw = _run(
        driver, "tilt", _i64(item, pf, rf, n) + _f64(g, mu, cos_near) + a.tobytes(), tmp_path
    )
    pitch = np.frombuffer(raw, dtype, n, 0)
    roll = np.frombuffer(raw, dtype, n, n * item)
    flags = np.frombuffer(raw, np.uint8, n, 2 * n * item)
    # this CPU's kernels on the same call
    p86, r86, f86 = np.empty(n, dtype), np.empty(n, dtype), np.empty(n, np.uint8)
    ext.tilt(a.reshape(-1), p86, r86, f86, item, pf, rf, g, mu, cos_near, 1)
    np.testing.assert_array_equal(flags, f86)
    np.testing.assert_array_equal(np.isnan(pitch), np.isnan(p86))
    np.testing.assert_array_equal(np.isnan(roll), np.isnan(r86))
    for got, exact in ((pitch, exact_p), (roll, exact_r)):
        ok = ~np.isnan(got)
        u = ulps(got[ok], exact[ok], dtype)
        assert u.max() <= max_ulp, (u.max(), a[ok][np.argmax(u)])
        np.testing.assert_array_equal(np.signbit(got[ok]), np.signbit(exact[ok].astype(dtype)))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_calibration_on_aarch64_is_the_x86_baselines_bit_for_bit(
    driver: Path, tmp_path: Path, dtype: type
) -> None:
    rng = np.random.default_rng(7)
    a = rng.normal(size=(10_001, 3)).astype(dtype)
    m = np.eye(3) + rng.normal(scale=0.01, size=(3, 3))
    b = rng.normal(scale=0.02, size=3)
    n, item = a.shape[0], np.dtype(dtype).itemsize
    raw = _run(driver, "cal", _i64(item, n) + _f64(*m.ravel(), *b) + a.tobytes(), tmp_path)
    got = np.frombuffer(raw, dtype).reshape(n, 3)
    _x86("baseline")
    try:
        want = np.empty_like(a)
        ext.cal_apply(a.reshape(-1), want.reshape(-1), m.ravel().copy(), b.copy(), item, 1)
    finally:
        _kernels.reset()
    np.testing.assert_array_equal(got.view(f"u{item}"), want.view(f"u{item}"))
    np.testing.assert_allclose(got, (a.astype(np.float64) - b) @ m.T, rtol=0, atol=1e-5)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_segment_sums_on_aarch64(driver: Path, tmp_path: Path, dtype: type) -> None:
    rng = np.random.default_rng(8)
    x = rng.normal(size=30_011).astype(dtype)
    starts = np.unique(np.concatenate([[0], rng.integers(1, x.size, 400)])).astype(np.int64)
    raw = _run(
        driver, "wsum",
        _i64(np.dtype(dtype).itemsize, 1, x.size, starts.size, x.size) + starts.tobytes()
        + x.tobytes(),
        tmp_path,
    )  # fmt: skip
    got = np.frombuffer(raw, np.float64)
    bounds = np.append(starts, x.size)
    x64 = x.astype(np.float64)
    want = np.array([x64[s:e].sum() for s, e in zip(bounds[:-1], bounds[1:], strict=True)])
    scale = np.array([np.abs(x64[s:e]).sum() for s, e in zip(bounds[:-1], bounds[1:], strict=True)])
    lengths = np.diff(bounds)
    assert np.all(np.abs(got - want) <= lengths * np.finfo(np.float64).eps * scale)


@pytest.mark.parametrize(
    "pitch_formula, roll_formula", [("atan2", "atan2"), ("asin", "regularized")]
)
def test_monte_carlo_on_aarch64_draws_as_on_this_cpu(
    driver: Path, tmp_path: Path, pitch_formula: str, roll_formula: str
) -> None:
    rng = np.random.default_rng(9)
    n_points, samples = 40, 4096
    th = rng.uniform(-1.4, 1.4, n_points)
    ga = rng.uniform(-3.1, 3.1, n_points)
    mean = np.ascontiguousarray(gravity_body(th, ga) + 0.01)
    chol = np.linalg.cholesky(np.array([[1.0, 0.2, 0.0], [0.2, 1.0, 0.1], [0.0, 0.1, 1.0]]) * 1e-6)
    chol = np.ascontiguousarray(chol)
    trig = [np.cos(th), np.sin(th), np.cos(ga), np.sin(ga)]
    pf, rf = pitch_formula == "asin", roll_formula == "regularized"
    key0, key1 = 0x1234_5678, 0x9ABC_DEF0
    raw = _run(
        driver, "mc",
        _i64(n_points, samples, key0, key1, pf, rf) + _f64(1.0, 0.01) + mean.tobytes()
        + chol.tobytes() + b"".join(t.tobytes() for t in trig),
        tmp_path,
    )  # fmt: skip
    got = np.frombuffer(raw, np.float64).reshape(10, n_points)
    _x86("baseline")
    try:
        want = np.empty((10, n_points))
        ext.monte_carlo(mean, chol, *trig, want, samples, key0, key1, pf, rf, 1.0, 0.01, 1)
    finally:
        _kernels.reset()
    np.testing.assert_array_equal(got[0], want[0])  # the sample counts
    # the sums of powers of the errors: a float32 ulp of each normal is about 6e-8 of it
    np.testing.assert_allclose(got[1:], want[1:], rtol=1e-5, atol=1e-12)
