"""Analysis of a turntable recording: error statistics per position, against the model.

For each position p with n samples of reading a_i (g_n) at the reference attitude
(theta_ref, gamma_ref), the angle errors are d theta_i = theta(a_i) - theta_ref and
d gamma_i = wrap(gamma(a_i) - gamma_ref) (measured - true), with the recording's pitch and
roll formulas. Per position:

- mean and standard deviation (ddof = 1) of each error;
- a confidence interval for the mean, x_bar +/- t_{1-alpha/2, n-1} s / sqrt(n) (Student);
- a confidence interval for the standard deviation,
  [s sqrt((n-1) / chi2_{1-alpha/2, n-1}), s sqrt((n-1) / chi2_{alpha/2, n-1})];
- the mean and covariance of the reading a (for the fit, :mod:`.fit`).

With an error model, the prediction of ``propagate(method="exact")`` at the reference
attitudes is put beside each, with two tests of consistency at level alpha = 1 - confidence:

- mean: z = (x_bar - mu_model) / sqrt(sigma_model^2 / n + tau^2) ~ N(0, 1), tau the
  table's accuracy (1 sigma, rad) when it is known (a table error shifts the mean of a
  position, not its scatter);
- standard deviation: X = (n - 1) s^2 / sigma_model^2 ~ chi2(n - 1), two-sided.

A position is consistent when both p-values exceed alpha. Over all positions the sum of
z^2 is chi2(k) under the model, which tests the whole curve at once.

The recording is read in chunks (:func:`inclino.io.recording.iter_recording`): memory grows
with the number of positions, not of samples. Sums are shifted by the first value of each
position so that they stay well conditioned.
"""

from __future__ import annotations

import math
import queue
import threading
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..design.propagation import TiltErrorStats, propagate
from ..errors import InputError
from ..io.recording import (
    DEFAULT_CHUNK_ROWS,
    EXPERIMENT_COLUMNS,
    Recording,
    SkipReport,
    iter_recording,
)
from ..sensor.error_source import AccelErrorSource
from ..tilt import PitchFormula, RollFormula, TiltResult, tilt, wrap_angle

__all__ = [
    "DEFAULT_CONFIDENCE",
    "DEFAULT_MIN_SAMPLES",
    "ExperimentAnalysis",
    "ModelComparison",
    "PositionStats",
    "analyze_recording",
    "compare_with_model",
    "position_stats",
]

DEFAULT_CONFIDENCE: float = 0.95
#: A position needs at least this many samples for a standard deviation.
DEFAULT_MIN_SAMPLES: int = 2
#: Reference angles of one position may differ by this much between rows (deg).
REF_TOLERANCE_DEG: float = 1e-6

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PositionStats:
    """Error statistics per position (struct of arrays, k positions, sorted by position).

    Attributes
    ----------
    position : ndarray of int64, (k,)
    ref_pitch_rad, ref_roll_rad : ndarray, (k,), rad
    n : ndarray of int64, (k,)
    pitch_error_mean, pitch_error_std, roll_error_mean, roll_error_std : ndarray, (k,), rad
    pitch_roll_cov : ndarray, (k,), rad^2
    pitch_mean_ci, pitch_std_ci, roll_mean_ci, roll_std_ci : ndarray, (k, 2), rad
        Confidence intervals at ``confidence``.
    accel_mean_g : ndarray, (k, 3), g_n
    accel_cov_g2 : ndarray, (k, 3, 3), g_n^2
    confidence : float
    """

    position: NDArray[np.int64]
    ref_pitch_rad: Array
    ref_roll_rad: Array
    n: NDArray[np.int64]
    pitch_error_mean: Array
    pitch_error_std: Array
    roll_error_mean: Array
    roll_error_std: Array
    pitch_roll_cov: Array
    pitch_mean_ci: Array
    pitch_std_ci: Array
    roll_mean_ci: Array
    roll_std_ci: Array
    accel_mean_g: Array
    accel_cov_g2: Array
    confidence: float = DEFAULT_CONFIDENCE

    def __len__(self) -> int:
        return int(self.position.size)

    def select(self, mask: NDArray[np.bool_]) -> PositionStats:
        """The positions where ``mask`` is True."""
        kw: dict[str, Any] = {
            k: (v[mask] if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()
        }
        return PositionStats(**kw)


@dataclass(frozen=True)
class ModelComparison:
    """The model's prediction at each position and the consistency tests (module docstring).

    Attributes
    ----------
    predicted : TiltErrorStats
        ``propagate(method="exact")`` at the reference attitudes, shape (k,).
    pitch_mean_z, roll_mean_z : ndarray, (k,)
    pitch_mean_p, roll_mean_p, pitch_std_p, roll_std_p : ndarray, (k,)
        Two-sided p-values.
    consistent : ndarray of bool, (k,)
        All four p-values above alpha (NaN p-values, e.g. roll at pitch 90, are ignored).
    alpha : float
    table_accuracy_rad : float
        tau used in the test of the means.
    chi2_pitch_mean, chi2_roll_mean : float
        Sum of z^2 over positions; ``*_dof`` positions; ``*_p`` its upper tail.
    """

    predicted: TiltErrorStats
    pitch_mean_z: Array
    roll_mean_z: Array
    pitch_mean_p: Array
    roll_mean_p: Array
    pitch_std_p: Array
    roll_std_p: Array
    consistent: NDArray[np.bool_]
    alpha: float
    table_accuracy_rad: float
    chi2_pitch_mean: float
    chi2_roll_mean: float
    chi2_dof_pitch: int
    chi2_dof_roll: int
    chi2_pitch_p: float
    chi2_roll_p: float

    @property
    def n_consistent(self) -> int:
        return int(self.consistent.sum())

    def summary(self) -> str:
        k = self.consistent.size
        expected = (1 - self.alpha) ** 4
        return (
            f"{self.n_consistent} of {k} positions consistent with the model at "
            f"alpha = {self.alpha:g} per test (about {expected * k:.0f} expected if the model is "
            f"right); sum z^2 of the means: pitch {self.chi2_pitch_mean:.1f} on "
            f"{self.chi2_dof_pitch} (p = {self.chi2_pitch_p:.3g}), roll "
            f"{self.chi2_roll_mean:.1f} on {self.chi2_dof_roll} (p = {self.chi2_roll_p:.3g})"
        )


@dataclass(frozen=True)
class ExperimentAnalysis:
    """The analysis of one recording.

    Attributes
    ----------
    stats : PositionStats
    skipped : SkipReport
        Rows the reader skipped, rows whose angle is undefined or whose reference changes
        within a position, and positions with too few samples.
    comparison : ModelComparison or None
    pitch_formula, roll_formula : str
    source : str
    metadata : dict
    """

    stats: PositionStats
    skipped: SkipReport
    comparison: ModelComparison | None
    pitch_formula: str
    roll_formula: str
    source: str = ""
    metadata: Mapping[str, str] = field(default_factory=dict)

    def rows(self) -> list[dict[str, Any]]:
        """One dict per position, angles in degrees: the JSON of ``inclino experiment
        analyze`` (``position, ref_pitch_deg, ref_roll_deg, n, pitch_error_mean_deg,
        pitch_error_std_deg, roll_error_mean_deg, roll_error_std_deg``, the confidence
        intervals, and with a model its prediction and the tests)."""
        s = self.stats
        d = np.rad2deg
        out: list[dict[str, Any]] = []
        c = self.comparison
        for i in range(len(s)):
            row: dict[str, Any] = {
                "position": int(s.position[i]),
                "ref_pitch_deg": float(d(s.ref_pitch_rad[i])),
                "ref_roll_deg": float(d(s.ref_roll_rad[i])),
                "n": int(s.n[i]),
                "pitch_error_mean_deg": float(d(s.pitch_error_mean[i])),
                "pitch_error_std_deg": float(d(s.pitch_error_std[i])),
                "roll_error_mean_deg": float(d(s.roll_error_mean[i])),
                "roll_error_std_deg": float(d(s.roll_error_std[i])),
                "pitch_error_mean_ci_deg": [float(x) for x in d(s.pitch_mean_ci[i])],
                "pitch_error_std_ci_deg": [float(x) for x in d(s.pitch_std_ci[i])],
                "roll_error_mean_ci_deg": [float(x) for x in d(s.roll_mean_ci[i])],
                "roll_error_std_ci_deg": [float(x) for x in d(s.roll_std_ci[i])],
            }
            if c is not None:
                p = c.predicted
                row.update(
                    {
                        "model_pitch_error_mean_deg": float(d(p.pitch_mean[i])),
                        "model_pitch_error_std_deg": float(d(p.pitch_std[i])),
                        "model_roll_error_mean_deg": float(d(p.roll_mean[i])),
                        "model_roll_error_std_deg": float(d(p.roll_std[i])),
                        "pitch_mean_z": float(c.pitch_mean_z[i]),
                        "roll_mean_z": float(c.roll_mean_z[i]),
                        "pitch_mean_p": float(c.pitch_mean_p[i]),
                        "roll_mean_p": float(c.roll_mean_p[i]),
                        "pitch_std_p": float(c.pitch_std_p[i]),
                        "roll_std_p": float(c.roll_std_p[i]),
                        "consistent": bool(c.consistent[i]),
                    }
                )
            out.append(row)
        return out


# --------------------------------------------------------------------------------------
# Accumulation over chunks
# --------------------------------------------------------------------------------------


class _Accumulator:
    """Shifted sums per position (private; grows with positions, not samples).

    The sums of a position are those of the Gram matrix G = X X^T of its shifted columns
    X = [1, dp, dr, dax, day, daz] (6 x m): G[0, 0] = n, G[0, j] = sum x_j and
    G[i, j] = sum x_i x_j. A recording is written position by position, so a chunk holds
    a few long runs of one position: each run is summed by one matrix product (BLAS).
    A chunk of many short runs (positions interleaved) is summed by ``np.bincount`` over
    the 15 entries the statistics use (``PAIRS``). Both paths give the same sums up to
    rounding (the order of the additions differs).
    """

    _IU = np.triu_indices(3)
    #: The (i, j) entries of G in the order of :meth:`sums`: n, sp, spp, sr, srr, spr,
    #: s_a (3), s_aa (6, upper triangle of the accelerations' block).
    PAIRS: tuple[tuple[int, ...], tuple[int, ...]] = (
        (0, 0, 1, 0, 2, 1, 0, 0, 0, 3, 3, 3, 4, 4, 5),
        (0, 1, 1, 2, 2, 2, 3, 4, 5, 3, 4, 5, 4, 5, 5),
    )
    #: A chunk of n rows takes the run path when it has at most n / RUN_MIN_LENGTH runs
    #: (or at most MIN_RUNS): below about 50 rows a run, bincount is faster.
    RUN_MIN_LENGTH: int = 64
    MIN_RUNS: int = 8

    def __init__(self) -> None:
        self.index: dict[int, int] = {}
        self.ref: list[tuple[float, float]] = []
        self.shift: list[NDArray[np.float64]] = []  # (5,): pitch, roll, ax, ay, az
        self._gram = np.zeros((16, 6, 6))
        self._buf = np.empty((6, 0))

    def _slot(
        self, u: int, i: int, ref_p: Array, ref_r: Array, err_p: Array, err_r: Array, a: Array
    ) -> int:
        """The index of position ``u``, created from row ``i`` when it is new."""
        j = self.index.get(u)
        if j is None:
            j = self.index[u] = len(self.ref)
            self.ref.append((float(ref_p[i]), float(ref_r[i])))
            self.shift.append(np.array([err_p[i], err_r[i], *a[i]]))
            if j == self._gram.shape[0]:
                self._gram = np.concatenate([self._gram, np.zeros_like(self._gram)])
        return j

    def sums(self) -> Array:
        """(k, 15): n, sp, spp, sr, srr, spr, s_a (3), s_aa (6), positions in first-seen
        order."""
        k = len(self.ref)
        return self._gram[:k][:, self.PAIRS[0], self.PAIRS[1]]

    def add(
        self,
        pos: NDArray[np.int64],
        ref_p: Array,
        ref_r: Array,
        err_p: Array,
        err_r: Array,
        a: Array,
        skips: dict[str, tuple[int, str | None]],
        rows: NDArray[np.int64],
        kind: str,
    ) -> None:
        n = pos.size
        if n == 0:
            return
        change = np.flatnonzero(pos[1:] != pos[:-1]) + 1
        if change.size + 1 > max(self.MIN_RUNS, n // self.RUN_MIN_LENGTH):
            self._add_scattered(pos, ref_p, ref_r, err_p, err_r, a, skips, rows, kind)
            return
        bounds = [0, *change.tolist(), n]
        tol = REF_TOLERANCE_DEG
        for s, e in zip(bounds[:-1], bounds[1:], strict=True):
            j = self._slot(int(pos[s]), s, ref_p, ref_r, err_p, err_r, a)
            r0p, r0r = self.ref[j]
            rp, rr = ref_p[s:e], ref_r[s:e]
            # |x - r0| <= tol for every x of the run, from its extremes (NaN fails too)
            if (
                rp.max() - r0p <= tol
                and r0p - rp.min() <= tol
                and rr.max() - r0r <= tol
                and r0r - rr.min() <= tol
            ):
                self._add_run(j, err_p[s:e], err_r[s:e], a[s:e])
                continue
            mismatch = (np.abs(r0p - rp) > tol) | (np.abs(r0r - rr) > tol)
            if mismatch.any():
                i = s + int(np.argmax(mismatch))
                self._note_mismatch(
                    skips, int(mismatch.sum()), i, pos, ref_p, ref_r, rows, kind, (r0p, r0r)
                )
            keep = ~mismatch
            self._add_run(j, err_p[s:e][keep], err_r[s:e][keep], a[s:e][keep])

    def _note_mismatch(
        self,
        skips: dict[str, tuple[int, str | None]],
        count: int,
        i: int,
        pos: NDArray[np.int64],
        ref_p: Array,
        ref_r: Array,
        rows: NDArray[np.int64],
        kind: str,
        first: tuple[float, float],
    ) -> None:
        n, where = skips.get("ref_mismatch", (0, None))
        if where is None:
            where = (
                f"{kind} {int(rows[i])}: position {int(pos[i])} has reference "
                f"({ref_p[i]:g}, {ref_r[i]:g}) deg, first seen as "
                f"({first[0]:g}, {first[1]:g})"
            )
        skips["ref_mismatch"] = (n + count, where)

    def _add_run(self, j: int, err_p: Array, err_r: Array, a: Array) -> None:
        """Add the rows of one position (index j) to its Gram matrix."""
        m = err_p.size
        if m == 0:
            return
        if self._buf.shape[1] < m:
            self._buf = np.empty((6, m))
        x = self._buf[:, :m]
        sh = self.shift[j]
        x[0] = 1.0
        np.subtract(err_p, sh[0], out=x[1])
        np.subtract(err_r, sh[1], out=x[2])
        x[2] = wrap_angle(x[2])
        np.subtract(a.T, sh[2:, None], out=x[3:])
        self._gram[j] += x @ x.T

    def _add_scattered(
        self,
        pos: NDArray[np.int64],
        ref_p: Array,
        ref_r: Array,
        err_p: Array,
        err_r: Array,
        a: Array,
        skips: dict[str, tuple[int, str | None]],
        rows: NDArray[np.int64],
        kind: str,
    ) -> None:
        """The general path: positions in any order, summed by bincount."""
        uniq, first = np.unique(pos, return_index=True)
        slots = np.array(
            [
                self._slot(u, f, ref_p, ref_r, err_p, err_r, a)
                for u, f in zip(uniq.tolist(), first.tolist(), strict=True)
            ],
            dtype=np.intp,
        )
        idx = slots[np.searchsorted(uniq, pos)]
        refs = np.asarray(self.ref)[idx]
        mismatch = (np.abs(refs[:, 0] - ref_p) > REF_TOLERANCE_DEG) | (
            np.abs(refs[:, 1] - ref_r) > REF_TOLERANCE_DEG
        )
        if mismatch.any():
            i = int(np.argmax(mismatch))
            self._note_mismatch(
                skips,
                int(mismatch.sum()),
                i,
                pos,
                ref_p,
                ref_r,
                rows,
                kind,
                (float(refs[i, 0]), float(refs[i, 1])),
            )
            keep = ~mismatch
            idx, err_p, err_r, a = idx[keep], err_p[keep], err_r[keep], a[keep]
        shift = np.asarray(self.shift)[idx]
        dp = err_p - shift[:, 0]
        dr = wrap_angle(err_r - shift[:, 1])
        da = a - shift[:, 2:]
        outer = (da[:, :, None] * da[:, None, :])[:, self._IU[0], self._IU[1]]
        cols = np.column_stack([np.ones_like(dp), dp, dp * dp, dr, dr * dr, dp * dr, da, outer])
        k = len(self.ref)
        g = self._gram[:k]
        for c, (r, s) in enumerate(zip(*self.PAIRS, strict=True)):
            g[:, r, s] += np.bincount(idx, weights=cols[:, c], minlength=k)


def _ci_mean(mean: Array, std: Array, n: Array, confidence: float) -> Array:
    from scipy import stats as sps  # here: scipy.stats takes 0.5 s to import

    with np.errstate(invalid="ignore", divide="ignore"):
        t = sps.t.ppf(0.5 + confidence / 2, n - 1)
        half = t * std / np.sqrt(n)
    return np.stack([mean - half, mean + half], axis=-1)


def _ci_std(std: Array, n: Array, confidence: float) -> Array:
    from scipy import stats as sps

    alpha = 1 - confidence
    dof = n - 1
    with np.errstate(invalid="ignore", divide="ignore"):
        lo = std * np.sqrt(dof / sps.chi2.ppf(1 - alpha / 2, dof))
        hi = std * np.sqrt(dof / sps.chi2.ppf(alpha / 2, dof))
    return np.stack([lo, hi], axis=-1)


def position_stats(
    chunks: Any,
    *,
    pitch_formula: PitchFormula = "atan2",
    roll_formula: RollFormula = "atan2",
    confidence: float = DEFAULT_CONFIDENCE,
    min_samples: int = DEFAULT_MIN_SAMPLES,
) -> tuple[PositionStats, SkipReport, Recording | None]:
    """Per-position statistics from an iterable of :class:`Recording` chunks.

    Returns the statistics, the skip report (the reader's and this function's), and the
    first chunk (for its metadata), or None when there was none.
    """
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if min_samples < 2:
        raise ValueError("min_samples must be >= 2 (a standard deviation needs 2 samples)")
    acc = _Accumulator()
    reader_skips = SkipReport()
    own: dict[str, tuple[int, str | None]] = {}
    first_chunk: Recording | None = None
    buf: TiltResult | None = None  # tilt's outputs, reused chunk after chunk
    ref_buf = np.empty((2, 0))  # the reference angles (rad), then the errors
    for chunk in chunks:
        if first_chunk is None:
            first_chunk = chunk
        reader_skips = reader_skips.merge(chunk.skipped)
        if chunk.n == 0:
            continue
        if not chunk.has_reference:
            raise InputError(
                f"{chunk.source}: the analysis needs columns {', '.join(EXPERIMENT_COLUMNS)}"
            )
        assert chunk.position is not None and chunk.ref_pitch_deg is not None
        assert chunk.ref_roll_deg is not None
        kind = "row" if chunk.source.lower().endswith((".parquet", ".pq")) else "line"
        if chunk.unit == "g":  # read only: no copy needed
            a = np.ascontiguousarray(chunk.accel, dtype=np.float64)
        else:
            a = chunk.accel_g()
        m = a.shape[0]
        if buf is None or buf.pitch.size < m:
            buf = TiltResult(np.empty(m), np.empty(m), np.empty(m, dtype=np.uint8))
            ref_buf = np.empty((2, m))
        # one thread: on a chunk of 64 k samples, starting threads costs more than it saves
        res = tilt(
            a,
            pitch_formula=pitch_formula,
            roll_formula=roll_formula,
            workers=1,
            out=TiltResult(buf.pitch[:m], buf.roll[:m], buf.flags[:m]),
        )
        ref_p = np.deg2rad(chunk.ref_pitch_deg, out=ref_buf[0, :m])
        ref_r = np.deg2rad(chunk.ref_roll_deg, out=ref_buf[1, :m])
        err_p = np.subtract(res.pitch, ref_p, out=ref_p)
        np.subtract(res.roll, ref_r, out=ref_r)
        err_r = wrap_angle(ref_r)
        # a sum of angles is finite when every one is (no overflow): the mask only if not
        if math.isfinite(float(err_p.sum()) + float(err_r.sum())):
            acc.add(
                chunk.position,
                chunk.ref_pitch_deg,
                chunk.ref_roll_deg,
                err_p,
                err_r,
                a,
                own,
                chunk.row,
                kind,
            )
            continue
        ok = np.isfinite(err_p) & np.isfinite(err_r)
        i = int(np.argmax(~ok))
        count, where = own.get("angle_undefined", (0, None))
        own["angle_undefined"] = (
            count + int((~ok).sum()),
            where or f"{kind} {int(chunk.row[i])}: flags {int(res.flags[i])}",
        )
        acc.add(
            chunk.position[ok],
            chunk.ref_pitch_deg[ok],
            chunk.ref_roll_deg[ok],
            err_p[ok],
            err_r[ok],
            a[ok],
            own,
            chunk.row[ok],
            kind,
        )

    k = len(acc.ref)
    pos = np.fromiter(acc.index.keys(), dtype=np.int64, count=k)
    order = np.argsort(pos)
    sums = acc.sums()[order] if k else np.zeros((0, 15))
    shift = np.asarray(acc.shift).reshape(-1, 5)[order] if k else np.zeros((0, 5))
    refs = np.asarray(acc.ref).reshape(-1, 2)[order] if k else np.zeros((0, 2))
    pos = pos[order]
    n = sums[:, 0].astype(np.int64)
    few = n < min_samples
    if few.any():
        i = int(np.argmax(few))
        own["too_few_samples"] = (
            int(n[few].sum()),
            f"position {int(pos[i])} has {int(n[i])} sample(s), fewer than {min_samples}",
        )
    keep = ~few
    sums, shift, refs, pos, n = sums[keep], shift[keep], refs[keep], pos[keep], n[keep]
    nf = n.astype(np.float64)
    dof = nf - 1
    with np.errstate(invalid="ignore", divide="ignore"):
        mp, mr = sums[:, 1] / nf, sums[:, 3] / nf
        var_p = np.clip((sums[:, 2] - nf * mp * mp) / dof, 0, None)
        var_r = np.clip((sums[:, 4] - nf * mr * mr) / dof, 0, None)
        cov_pr = (sums[:, 5] - nf * mp * mr) / dof
        ma = sums[:, 6:9] / nf[:, None]
        cov_a = np.zeros((len(n), 3, 3))
        iu = _Accumulator._IU
        upper = (sums[:, 9:15] - nf[:, None] * (ma[:, iu[0]] * ma[:, iu[1]])) / dof[:, None]
        cov_a[:, iu[0], iu[1]] = upper
        cov_a[:, iu[1], iu[0]] = upper
    pitch_mean = mp + shift[:, 0]
    roll_mean = wrap_angle(mr + shift[:, 1])
    sp, sr = np.sqrt(var_p), np.sqrt(var_r)
    stats = PositionStats(
        position=pos,
        ref_pitch_rad=np.deg2rad(refs[:, 0]),
        ref_roll_rad=np.deg2rad(refs[:, 1]),
        n=n,
        pitch_error_mean=pitch_mean,
        pitch_error_std=sp,
        roll_error_mean=roll_mean,
        roll_error_std=sr,
        pitch_roll_cov=cov_pr,
        pitch_mean_ci=_ci_mean(pitch_mean, sp, nf, confidence),
        pitch_std_ci=_ci_std(sp, nf, confidence),
        roll_mean_ci=_ci_mean(roll_mean, sr, nf, confidence),
        roll_std_ci=_ci_std(sr, nf, confidence),
        accel_mean_g=ma + shift[:, 2:],
        accel_cov_g2=cov_a,
        confidence=confidence,
    )
    skips = reader_skips.merge(
        SkipReport(
            counts={k: v[0] for k, v in own.items()},
            first={k: v[1] for k, v in own.items() if v[1] is not None},
        )
    )
    return stats, skips, first_chunk


def compare_with_model(
    stats: PositionStats,
    error: AccelErrorSource,
    *,
    pitch_formula: PitchFormula = "atan2",
    roll_formula: RollFormula = "atan2",
    table_accuracy_rad: float = 0.0,
) -> ModelComparison:
    """The model's prediction at each reference attitude and the tests (module docstring)."""
    from scipy import stats as sps

    pred = propagate(
        stats.ref_pitch_rad,
        stats.ref_roll_rad,
        error,
        method="exact",
        pitch_formula=pitch_formula,
        roll_formula=roll_formula,
    )
    alpha = 1.0 - stats.confidence
    n = stats.n.astype(np.float64)
    tau2 = table_accuracy_rad**2
    with np.errstate(invalid="ignore", divide="ignore"):
        zp = (stats.pitch_error_mean - pred.pitch_mean) / np.sqrt(pred.pitch_std**2 / n + tau2)
        zr = wrap_angle(stats.roll_error_mean - pred.roll_mean) / np.sqrt(
            pred.roll_std**2 / n + tau2
        )
        pmp = 2 * sps.norm.sf(np.abs(zp))
        pmr = 2 * sps.norm.sf(np.abs(zr))
        xp = (n - 1) * stats.pitch_error_std**2 / pred.pitch_std**2
        xr = (n - 1) * stats.roll_error_std**2 / pred.roll_std**2
        psp = 2 * np.minimum(sps.chi2.cdf(xp, n - 1), sps.chi2.sf(xp, n - 1))
        psr = 2 * np.minimum(sps.chi2.cdf(xr, n - 1), sps.chi2.sf(xr, n - 1))
    ps = np.stack([pmp, pmr, psp, psr])
    consistent = np.all(np.where(np.isnan(ps), True, ps > alpha), axis=0)
    fp, fr = np.isfinite(zp), np.isfinite(zr)
    c2p, c2r = float(np.sum(zp[fp] ** 2)), float(np.sum(zr[fr] ** 2))
    return ModelComparison(
        predicted=pred,
        pitch_mean_z=zp,
        roll_mean_z=zr,
        pitch_mean_p=pmp,
        roll_mean_p=pmr,
        pitch_std_p=psp,
        roll_std_p=psr,
        consistent=consistent,
        alpha=alpha,
        table_accuracy_rad=table_accuracy_rad,
        chi2_pitch_mean=c2p,
        chi2_roll_mean=c2r,
        chi2_dof_pitch=int(fp.sum()),
        chi2_dof_roll=int(fr.sum()),
        chi2_pitch_p=float(sps.chi2.sf(c2p, int(fp.sum()))) if fp.any() else math.nan,
        chi2_roll_p=float(sps.chi2.sf(c2r, int(fr.sum()))) if fr.any() else math.nan,
    )


def _formula(
    meta: Mapping[str, str],
    key: str,
    given: str | None,
    allowed: tuple[str, ...],
    default: str,
    source: str,
) -> str:
    value = given or meta.get(key) or default
    if value not in allowed:
        raise InputError(f"{source}: {key} {value!r} is not one of {', '.join(allowed)}")
    return value


def _read_ahead(chunks: Iterator[Recording], depth: int = 2) -> Iterator[Recording]:
    """``chunks``, read by a second thread at most ``depth`` chunks ahead of the caller.

    The reader's work (Arrow's decoding and numpy's checks, which mostly release the GIL)
    then overlaps the analysis of the previous chunk. Chunks and exceptions arrive in the
    reader's order; memory grows by at most ``depth`` chunks. When the caller stops early
    the reader stops after its current chunk and ``chunks`` is closed (its file too).
    """
    q: queue.Queue[tuple[str, Any]] = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def put(item: tuple[str, Any]) -> bool:
        while not stop.is_set():
            try:
                q.put(item, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    def produce() -> None:
        try:
            for chunk in chunks:
                if not put(("chunk", chunk)):
                    return
        except BaseException as exc:  # handed to the caller, raised there
            put(("error", exc))
            return
        put(("end", None))

    worker = threading.Thread(target=produce, name="inclino-read-ahead", daemon=True)
    worker.start()
    try:
        while True:
            kind, value = q.get()
            if kind == "end":
                return
            if kind == "error":
                raise value
            yield value
    finally:
        stop.set()
        worker.join()
        close = getattr(chunks, "close", None)
        if close is not None:
            close()


def analyze_recording(
    path: str | Path,
    *,
    error: AccelErrorSource | None = None,
    pitch_formula: PitchFormula | None = None,
    roll_formula: RollFormula | None = None,
    confidence: float = DEFAULT_CONFIDENCE,
    min_samples: int = DEFAULT_MIN_SAMPLES,
    table_accuracy_deg: float | None = None,
    chunk_rows: int = DEFAULT_CHUNK_ROWS,
    **read_options: Any,
) -> ExperimentAnalysis:
    """Analyse a turntable recording (module docstring), with bounded memory.

    Parameters
    ----------
    path : str or Path
        A recording in the format of docs/data-format.md with the experiment columns.
    error : AccelErrorSource, optional
        The sensor model to compare with.
    pitch_formula, roll_formula : str, optional
        Default: the recording's metadata (``pitch_formula``, ``roll_formula``), else atan2.
    confidence : float
        Level of the intervals; the tests use alpha = 1 - confidence.
    min_samples : int
        Positions with fewer samples are skipped (and reported).
    table_accuracy_deg : float, optional
        The table's 1-sigma accuracy for the test of the means; default the metadata's
        ``table_accuracy_deg``, else 0.
    chunk_rows : int
        Rows read at a time.
    **read_options
        ``unit``, ``counts_per_g``, ``zero_g_counts``, ``gravity_mps2``, ``full_scale_g``,
        ``rename`` of :func:`inclino.io.recording.iter_recording`.

    Returns
    -------
    ExperimentAnalysis
    """
    chunks = iter_recording(path, chunk_rows=chunk_rows, columns=EXPERIMENT_COLUMNS, **read_options)
    first = next(chunks)
    meta = dict(first.metadata)
    source = first.source
    pf = _formula(meta, "pitch_formula", pitch_formula, ("atan2", "asin"), "atan2", source)
    rf = _formula(meta, "roll_formula", roll_formula, ("atan2", "regularized"), "atan2", source)

    def all_chunks() -> Iterator[Recording]:
        yield first
        yield from chunks

    stats, skipped, _ = position_stats(
        _read_ahead(all_chunks()),
        pitch_formula=pf,  # type: ignore[arg-type]
        roll_formula=rf,  # type: ignore[arg-type]
        confidence=confidence,
        min_samples=min_samples,
    )
    if len(stats) == 0:
        why = skipped.describe() if skipped else "the file has no rows"
        raise InputError(f"{source}: no position can be analysed ({why})")
    tau_deg = table_accuracy_deg
    if tau_deg is None:
        try:
            tau_deg = float(meta.get("table_accuracy_deg", 0.0))
        except ValueError:
            raise InputError(
                f"{source}: metadata table_accuracy_deg "
                f"{meta['table_accuracy_deg']!r} is not a number"
            ) from None
    comparison = None
    if error is not None:
        comparison = compare_with_model(
            stats,
            error,
            pitch_formula=pf,  # type: ignore[arg-type]
            roll_formula=rf,  # type: ignore[arg-type]
            table_accuracy_rad=math.radians(tau_deg),
        )
    return ExperimentAnalysis(
        stats=stats,
        skipped=skipped,
        comparison=comparison,
        pitch_formula=pf,
        roll_formula=rf,
        source=source,
        metadata=meta,
    )
