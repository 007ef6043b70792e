"""The Monte Carlo method: seeded tasks of bounded memory on all cores, the sums of every
moment accumulated without storing a sample (compiled where the error is Gaussian), and
the standard error of each estimate. Results do not depend on the thread count."""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ... import _kernels
from ..._parallel import ordered_map, resolve_workers
from ...random import RngLike, spawn
from ...sensor.error_source import AccelErrorSource, GaussianAccelError
from ...tilt import (
    DEFAULT_MU,
    PitchFormula,
    RollFormula,
    gravity_body,
    tilt,
    wrap_angle,
)
from .stats import Array, TiltErrorStats, _factor, _wrap

__all__ = ["MC_CHUNK_SAMPLES", "monte_carlo_reference"]

#: Samples processed per Monte Carlo task: about 70 bytes of scratch per sample, per
#: thread, so that a task stays in cache and memory is bounded whatever the sample count.
MC_CHUNK_SAMPLES: int = 1 << 15


def _mc_task(
    a_true: Array,
    th: Array,
    ga: Array,
    shift_p: Array,
    shift_r: Array,
    error: AccelErrorSource,
    draws: int,
    rng: np.random.Generator,
    gravity_g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
) -> tuple[Array, ...]:
    """Shifted sums over ``draws`` samples at each of the points in ``a_true`` (k, 3).

    The plain numpy version (reference of :func:`_mc_sums`), with 64 k-sample tasks."""
    a = np.broadcast_to(a_true, (draws,) + a_true.shape)
    reading = error.sample(a, rng)
    res = tilt(reading, pitch_formula=pitch_formula, roll_formula=roll_formula, gravity_g=gravity_g)
    dp = res.pitch_rad - th - shift_p
    dr = wrap_angle(res.roll_rad - ga - shift_r)
    ok = np.isfinite(dp) & np.isfinite(dr)
    dp = np.where(ok, dp, 0.0)
    dr = np.where(ok, dr, 0.0)
    return (
        ok.sum(axis=0),
        dp.sum(axis=0),
        (dp * dp).sum(axis=0),
        dr.sum(axis=0),
        (dr * dr).sum(axis=0),
        (dp * dr).sum(axis=0),
        (dp**3).sum(axis=0),
        (dp**4).sum(axis=0),
        (dr**3).sum(axis=0),
        (dr**4).sum(axis=0),
    )


def monte_carlo_reference(
    th: Array,
    ga: Array,
    error: AccelErrorSource,
    gravity_g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
    samples: int,
    rng: RngLike,
    workers: int | None,
) -> TiltErrorStats:
    if samples < 2:
        raise ValueError(f"Monte Carlo needs at least 2 samples per point, got {samples}")
    shape = th.shape
    th1, ga1 = th.reshape(-1), ga.reshape(-1)
    a = gravity_body(th1, ga1, gravity_g=gravity_g)
    # Shift the sums by the deterministic error so that they stay well conditioned.
    det = tilt(
        error.mean_reading(a),
        pitch_formula=pitch_formula,
        roll_formula=roll_formula,
        gravity_g=gravity_g,
    )
    shift_p = np.nan_to_num(det.pitch_rad - th1)
    shift_r = np.nan_to_num(wrap_angle(det.roll_rad - ga1))

    n_points = th1.size
    draws_per_task = min(samples, 1 << 16)
    points_per_task = max(1, (1 << 16) // draws_per_task)
    tasks = [
        (p0, min(p0 + points_per_task, n_points), d0, min(d0 + draws_per_task, samples))
        for p0 in range(0, n_points, points_per_task)
        for d0 in range(0, samples, draws_per_task)
    ]
    gens = spawn(rng, len(tasks))
    acc = np.zeros((_N_SUMS, n_points))

    def run(i: int) -> tuple[int, tuple[Array, ...]]:
        p0, p1, d0, d1 = tasks[i]
        sl = slice(p0, p1)
        return p0, _mc_task(
            a[sl],
            th1[sl],
            ga1[sl],
            shift_p[sl],
            shift_r[sl],
            error,
            d1 - d0,
            gens[i],
            gravity_g,
            pitch_formula,
            roll_formula,
        )

    n_workers = workers or os.cpu_count() or 1
    if n_workers == 1 or len(tasks) == 1:
        results = map(run, range(len(tasks)))
        for p0, sums in results:
            acc[:, p0 : p0 + sums[0].size] += np.stack(sums)
    else:
        with ThreadPoolExecutor(max_workers=n_workers) as pool:
            for p0, sums in pool.map(run, range(len(tasks))):
                acc[:, p0 : p0 + sums[0].size] += np.stack(sums)

    return _mc_stats(acc, shift_p, shift_r, shape)


#: Shifted sums kept per point: n, dp, dp^2, dr, dr^2, dp dr, dp^3, dp^4, dr^3, dr^4.
_N_SUMS = 10


class _MCBuffers:
    """Per-thread scratch of one Monte Carlo task (k points x d draws <= MC_CHUNK_SAMPLES)."""

    def __init__(self) -> None:
        n = MC_CHUNK_SAMPLES
        self.z = np.empty(3 * n, np.float32)
        self.f = np.empty((7, n))
        self.mask = np.empty(n, np.bool_)


def _mc_sums(
    nx: Array,
    ay: Array,
    az: Array,
    c_p: Array,
    c_r: Array,
    gravity_g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
    mu: float,
    buf: Array,
    mask: NDArray[np.bool_],
) -> tuple[Array, ...]:
    """Shifted sums of the pitch and roll errors over the draws (axis 1) of readings
    (-a_x, a_y, a_z), each (k, d) float64, modified in place.

    d theta = theta(a) - c_p and d gamma = wrap(gamma(a) - c_r), gamma = atan2(a_y, q)
    (q = a_z, or the regularised denominator); the wrap (:func:`_wrap`, the bits of
    :func:`~inclino.tilt.wrap_angle`) runs only on a task whose differences leave
    [-pi, pi). A draw counts where both are finite and the reading has a direction (the
    NaN cases of :func:`~inclino.tilt.tilt`).

    Returns (n, sum dp, sum dp^2, sum dr, sum dr^2, sum dp dr, sum dp^3, sum dp^4,
    sum dr^3, sum dr^4), each (k,): the powers give the standard error of each standard
    deviation whatever the error's distribution (quantised readings are far from normal).
    """
    k, d = nx.shape
    r2, dp, dr, t = (b[: k * d].reshape(k, d) for b in buf[:4])
    np.multiply(ay, ay, out=r2)
    np.multiply(az, az, out=t)
    np.add(r2, t, out=r2)
    finite = bool(np.isfinite(nx.max()) and np.isfinite(nx.min()) and np.isfinite(r2.max()))
    if pitch_formula == "asin":
        np.divide(nx, gravity_g, out=t)
        np.arcsin(t, out=dp)
    else:
        np.sqrt(r2, out=t)
        np.arctan2(nx, t, out=dp)
    np.subtract(dp, c_p, out=dp)
    # a vector without direction makes NaN angles in the reference: count those out
    degenerate = not r2.min() > 0.0
    zero = None
    if degenerate or not finite:  # the reference's ZERO_VECTOR: |a|^2 not > 0, or not finite
        norm2 = nx * nx + r2
        zero = ~(norm2 > 0.0) | ~np.isfinite(norm2)
    if roll_formula == "regularized":
        # q = sign(a_z) sqrt(a_z^2 + mu a_x^2), sign(0) = +1, written over a_z
        np.multiply(nx, nx, out=t)
        t *= mu
        sign_neg = mask[: k * d].reshape(k, d)
        np.less(az, 0.0, out=sign_neg)
        np.multiply(az, az, out=dr)
        np.add(dr, t, out=t)
        np.sqrt(t, out=az)
        np.negative(az, out=az, where=sign_neg)
    np.arctan2(ay, az, out=dr)
    np.subtract(dr, c_r, out=dr)
    if not (dr.max() < np.pi and dr.min() >= -np.pi):  # NaN fails too: wrap (same bits)
        dr[...] = _wrap(dr)
    s_p, s_r = dp.sum(axis=1), dr.sum(axis=1)
    if zero is None and np.isfinite(s_p).all() and np.isfinite(s_r).all():
        n = np.full(k, float(d))
    else:
        # NaN pitch (asin domain), a_y = q = 0 (no roll), no direction or no value
        ok = np.isfinite(dp) & np.isfinite(dr)
        ok &= ~((ay == 0.0) & (az == 0.0))
        if zero is not None:
            ok &= ~zero
        dp[~ok] = 0.0
        dr[~ok] = 0.0
        n = ok.sum(axis=1).astype(np.float64)
        s_p, s_r = dp.sum(axis=1), dr.sum(axis=1)
    s_pr = np.einsum("ij,ij->i", dp, dr)
    np.multiply(dp, dp, out=t)  # r2 and t are free: powers for the fourth moments
    np.multiply(dr, dr, out=r2)
    return (
        n,
        s_p,
        t.sum(axis=1),
        s_r,
        r2.sum(axis=1),
        s_pr,
        np.einsum("ij,ij->i", t, dp),
        np.einsum("ij,ij->i", t, t),
        np.einsum("ij,ij->i", r2, dr),
        np.einsum("ij,ij->i", r2, r2),
    )


def _task_generator(root: np.random.SeedSequence, i: int) -> np.random.Generator:
    """The generator of task i: child i of ``root`` (as ``root.spawn`` would make it),
    built when the task runs, so that memory does not grow with the number of tasks.

    SFC64 bits: the ziggurat normals run about 10 % faster than with PCG64 here."""
    child = np.random.SeedSequence(
        root.entropy, spawn_key=tuple(root.spawn_key) + (i,), pool_size=root.pool_size
    )
    return np.random.Generator(np.random.SFC64(child))


def _monte_carlo(
    th: Array,
    ga: Array,
    error: AccelErrorSource,
    gravity_g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
    samples: int,
    rng: RngLike,
    workers: int | None,
    mu: float = DEFAULT_MU,
) -> TiltErrorStats:
    """Monte Carlo in tasks of at most ``MC_CHUNK_SAMPLES`` samples, on all cores.

    Each task draws its noise from its own generator (child i of one seed sequence) and
    reduces its draws to six shifted sums per point at once (:func:`_mc_sums`), so memory
    is a few MB per thread whatever the sample count. Tasks are consumed in a fixed
    order, so the result does not depend on ``workers``. For a
    :class:`~inclino.sensor.error_source.GaussianAccelError` the noise is drawn in float32 by the
    ziggurat (``standard_normal(dtype=float32)``, half the cost of float64) and scaled by
    the covariance's factor in float64; the readings, angles and sums are float64. Other
    sources draw through ``error.sample``.
    """
    if samples < 2:
        raise ValueError(f"Monte Carlo needs at least 2 samples per point, got {samples}")
    shape = th.shape
    th1, ga1 = np.ravel(th), np.ravel(ga)
    a = gravity_body(th1, ga1, gravity_g=gravity_g)
    mean = np.asarray(error.mean_reading(a), dtype=np.float64)
    # Shift the sums by the deterministic error so that they stay well conditioned.
    det = tilt(mean, pitch_formula=pitch_formula, roll_formula=roll_formula, gravity_g=gravity_g)
    shift_p = np.nan_to_num(det.pitch_rad - th1)
    shift_r = np.nan_to_num(wrap_angle(det.roll_rad - ga1))
    c_p = th1 + shift_p
    c_r = ga1 + shift_r

    # exactly the Gaussian source: a subclass goes through its own sample()
    gaussian = isinstance(error, GaussianAccelError) and type(error) is GaussianAccelError
    chol = _factor(error.covariance_g2) if isinstance(error, GaussianAccelError) else None
    mod = _kernels.ext() if gaussian else None
    if mod is not None and chol is not None:
        return _monte_carlo_compiled(
            mod, mean, chol, c_p, c_r, shift_p, shift_r, shape, gravity_g, pitch_formula,
            roll_formula, samples, rng, workers, mu,
        )  # fmt: skip

    n_points = th1.size
    tasks = _mc_tasks(n_points, samples)
    root = spawn(rng, 1)[0].bit_generator.seed_seq
    assert isinstance(root, np.random.SeedSequence)
    local = threading.local()
    caller_err = np.geterr()

    def run(task: tuple[int, int, int, int, int]) -> tuple[int, tuple[Array, ...]]:
        i, p0, p1, d0, d1 = task
        k, d = p1 - p0, d1 - d0
        bufs = getattr(local, "bufs", None)
        if bufs is None:
            bufs = local.bufs = _MCBuffers()
        gen = _task_generator(root, i)
        nx, ay, az = (b[: k * d].reshape(k, d) for b in bufs.f[4:])
        with np.errstate(**caller_err):
            if gaussian and chol is not None:
                _gaussian_readings(
                    gen, bufs.z[: 3 * k * d].reshape(3, k, d), chol, mean[p0:p1], (nx, ay, az)
                )
            else:
                reading = np.asarray(
                    error.sample(np.broadcast_to(a[p0:p1], (d, k, 3)), gen), dtype=np.float64
                )
                np.negative(reading[..., 0].T, out=nx)
                np.copyto(ay, reading[..., 1].T)
                np.copyto(az, reading[..., 2].T)
            with np.errstate(invalid="ignore", divide="ignore"):
                sums = _mc_sums(
                    nx,
                    ay,
                    az,
                    c_p[p0:p1, None],
                    c_r[p0:p1, None],
                    gravity_g,
                    pitch_formula,
                    roll_formula,
                    mu,
                    bufs.f,
                    bufs.mask,
                )
        return p0, sums

    acc = np.zeros((_N_SUMS, n_points))
    n_workers = min(resolve_workers(workers), len(tasks))
    for p0, sums in ordered_map(run, iter(tasks), n_workers):
        acc[:, p0 : p0 + sums[0].size] += np.stack(sums)
    return _mc_stats(acc, shift_p, shift_r, shape)


def _mc_tasks(n_points: int, samples: int) -> list[tuple[int, int, int, int, int]]:
    """Monte Carlo tasks (index, first point, end point, first draw, end draw) of at most
    ``MC_CHUNK_SAMPLES`` draws in all, points outer and draws inner: the task index
    numbers the generator, so the order is fixed."""
    draws_per_task = min(samples, MC_CHUNK_SAMPLES)
    points_per_task = max(1, MC_CHUNK_SAMPLES // draws_per_task)
    out: list[tuple[int, int, int, int, int]] = []
    for p0 in range(0, n_points, points_per_task):
        for d0 in range(0, samples, draws_per_task):
            p1, d1 = min(p0 + points_per_task, n_points), min(d0 + draws_per_task, samples)
            out.append((len(out), p0, p1, d0, d1))
    return out


def _gaussian_readings(
    gen: np.random.Generator,
    z: NDArray[np.float32],
    chol: Array,
    mean: Array,
    cols: tuple[Array, Array, Array],
) -> None:
    """Draws of a Gaussian source into ``cols`` = (-a_x, a_y, a_z), each (k, d): float32
    standard normals ``z`` (3, k, d) times the covariance's factor ``chol`` (in float64),
    plus the mean reading (k, 3) of each point."""
    gen.standard_normal(out=z, dtype=np.float32)
    for axis, col in enumerate(cols):
        sign = -1.0 if axis == 0 else 1.0  # the x column is kept negated
        terms = [(np.float64(sign * chol[axis, j]), z[j]) for j in range(3) if chol[axis, j] != 0.0]
        if terms:  # float64 coefficients: the products are float64
            np.multiply(terms[0][1], terms[0][0], out=col)
            for c, zj in terms[1:]:
                col += c * zj
        else:
            col.fill(0.0)
        col += (sign * mean[:, axis])[:, None]


def _monte_carlo_compiled(
    mod: Any,
    mean: Array,
    chol: Array,
    c_p: Array,
    c_r: Array,
    shift_p: Array,
    shift_r: Array,
    shape: tuple[int, ...],
    gravity_g: float,
    pitch_formula: PitchFormula,
    roll_formula: RollFormula,
    samples: int,
    rng: RngLike,
    workers: int | None,
    mu: float,
) -> TiltErrorStats:
    """The Gaussian Monte Carlo fused in the compiled kernel (inclino._kernels_ext): per
    sample, 4 x 32 bits of Philox4x32-10 at counter (sample, point) under a key drawn from
    ``rng``, three standard normals by Box-Muller (float32, 24-bit uniforms), the reading
    a = m + L z (float64), the pitch and roll errors as one atan2 each of the reading
    rotated by the point's centre c (theta - c = atan2(sin theta cos c - cos theta sin c,
    cos theta cos c + sin theta sin c), float32 atan2 of the small difference), and the
    same ten shifted sums as :func:`_mc_sums`; no sample is stored. The draws of a
    (seed, point, sample) never depend on ``workers``."""
    key = spawn(rng, 1)[0].integers(0, 1 << 32, size=2, dtype=np.uint64)
    n_points = c_p.size
    acc = np.empty((_N_SUMS, n_points))
    mod.monte_carlo(
        np.ascontiguousarray(mean, dtype=np.float64),
        np.ascontiguousarray(chol, dtype=np.float64),
        np.cos(c_p),
        np.sin(c_p),
        np.cos(c_r),
        np.sin(c_r),
        acc,
        int(samples),
        int(key[0]),
        int(key[1]),
        pitch_formula == "asin",
        roll_formula == "regularized",
        float(gravity_g),
        float(mu),
        resolve_workers(workers),
    )
    return _mc_stats(acc, shift_p, shift_r, shape)


def _mc_stats(acc: Array, shift_p: Array, shift_r: Array, shape: tuple[int, ...]) -> TiltErrorStats:
    """Mean, std, covariance and their standard errors from the shifted sums.

    The standard error of a standard deviation s is sqrt((m4 - s^4) / (4 s^2 n)) with m4 the
    sample's fourth central moment (delta method on Var(s^2) = (mu4 - sigma^4) / n); for
    normal errors it is s / sqrt(2 n), but a quantised reading can be far from normal.
    """
    n, s_p, s_pp, s_r, s_rr, s_pr, s_p3, s_p4, s_r3, s_r4 = acc
    with np.errstate(invalid="ignore", divide="ignore"):
        m_p, m_r = s_p / n, s_r / n
        dof = n - 1
        var_p = (s_pp - n * m_p * m_p) / dof
        var_r = (s_rr - n * m_r * m_r) / dof
        cov_pr = (s_pr - n * m_p * m_r) / dof
        std_p, std_r = np.sqrt(np.clip(var_p, 0, None)), np.sqrt(np.clip(var_r, 0, None))

        def se(s: Array) -> Array:  # standard error of a mean
            out: Array = s / np.sqrt(n)
            return out

        def central4(m: Array, s2: Array, s3: Array, s4: Array) -> Array:
            # E[(d - m)^4] from the raw power sums of the shifted errors d
            e2, e3, e4 = s2 / n, s3 / n, s4 / n
            out: Array = e4 - 4 * m * e3 + 6 * m * m * e2 - 3 * m**4
            return out

        def se_std(s: Array, m4: Array) -> Array:  # of a standard deviation
            var = s * s
            out: Array = np.sqrt(np.clip(m4 - var * var, 0, None) / (4 * var * n))
            return out

        m4_p = central4(m_p, s_pp, s_p3, s_p4)
        m4_r = central4(m_r, s_rr, s_r3, s_r4)

        return TiltErrorStats(
            pitch_mean_rad=(m_p + shift_p).reshape(shape),
            pitch_std_rad=std_p.reshape(shape),
            roll_mean_rad=wrap_angle(m_r + shift_r).reshape(shape),
            roll_std_rad=std_r.reshape(shape),
            pitch_roll_cov_rad2=cov_pr.reshape(shape),
            method="monte-carlo",
            n_samples=n.astype(np.int64).reshape(shape),
            pitch_mean_se_rad=se(std_p).reshape(shape),
            pitch_std_se_rad=se_std(std_p, m4_p).reshape(shape),
            roll_mean_se_rad=se(std_r).reshape(shape),
            roll_std_se_rad=se_std(std_r, m4_r).reshape(shape),
        )
