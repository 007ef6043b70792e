"""Six-position calibration: each axis in turn at +1 g and -1 g (ADI AN-1057, ST AN3182,
Ferraris et al. 1995).

Model a_raw = T a_true + b, a_cal = M (a_raw - b), M = T^-1. With the mean readings u_j^+
and u_j^- of the positions where axis j reads +g and -g, and h_j = (u_j^+ + u_j^-) / 2 the
midpoint of pair j:

    T = (U^+ - U^-) / (2 g)                   (columns of U^+- are the u_j^+-)
    b = M^-1 p,  p_j = (M h_j)_j               (b = M^-1 diag(M H), H = [h_x h_y h_z])

M is the least-squares matrix, and the matrix of Ferraris and imucal (they write T = K R,
a_cal = R^-1 K^-1 (a - b)). The bias makes each pair's calibrated |a| equal:
|M(u_j^+ - b)|^2 - |M(u_j^- - b)|^2 = 2 M(u_j^+ - u_j^-) . M(h_j - b), and
M(u_j^+ - u_j^-) = 2 g e_j, so the condition is (M(h_j - b))_j = 0, one equation per axis.

Why not the least-squares bias (the mean of the six means). A device that sits off axis by
small vectors delta^+- in the two positions of pair j reads u_j^+- = T g (+-e_j + delta^+-)
+ b, so h_j = b + g T c_j, with c_j = (delta^+ + delta^-) / 2 the pair's common-mode
placement tilt, perpendicular to e_j to first order. The mean of the six means is
b + g T mean_j(c_j): first order in the tilt. The pairwise bias reads only the on-axis
component, (M(h_j - b))_j = g (c_j)_j = O(|delta|^2): second order. Ferraris' own-axis
midpoint b_i = (h_i)_i (imucal) is the same estimator up to products of the misalignment
and the tilt. The differential tilt (delta^+ - delta^-) / 2 enters T as misalignment; no
six-position estimator can tell it apart without a reference.

Reported beside the result: the common-mode placement tilt of each pair,
asin(|M(h_j - b)| / g) (:func:`placement_tilt_deg`; a warning above
:data:`PLACEMENT_TILT_WARN_DEG`); the covariance of [b, M] from the noise of the six means
plus a drift floor (:func:`six_position_covariance`); ``residual_rms``, the RMS of
|M(a - b)| - g over every sample of the six sections (the spread of the calibrated
magnitude about the gravity assumed; it includes the noise along gravity).

Sections come from a JSON of start/end samples (``{"x_p": {"start": 540, "end": 1271}, ...}``;
``x_p``: x reads +1 g, ``x_a``: -1 g; end exclusive, as in imucal) or from static-interval
detection (:func:`detect_six_positions`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ._estimator import estimator_units
from .result import CalibrationResult, default_gravity
from .static import detect_static

__all__ = [
    "DRIFT_FLOOR_G",
    "PLACEMENT_TILT_WARN_DEG",
    "SIX_POSITIONS",
    "calibrate_six_position",
    "detect_six_positions",
    "placement_tilt_deg",
    "read_section_file",
    "read_sections",
    "section_means",
    "six_position_covariance",
    "six_position_jacobian",
    "six_position_parameters",
]

Array = NDArray[np.float64]

#: Section names (the Ferraris/imucal convention) and the true direction of each.
SIX_POSITIONS: dict[str, tuple[int, float]] = {
    "x_p": (0, 1.0),
    "x_a": (0, -1.0),
    "y_p": (1, 1.0),
    "y_a": (1, -1.0),
    "z_p": (2, 1.0),
    "z_a": (2, -1.0),
}

#: Std (g_n) that no section mean is taken to be better than: 0.1 mg, the bias instability
#: of a good MEMS accelerometer over the minutes of a session. The white noise of a mean
#: alone (std / sqrt(count)) would claim a few ug, which drift and correlated noise deny.
DRIFT_FLOOR_G: float = 1e-4
#: Common-mode placement tilt (deg) of a pair above which the calibration warns.
PLACEMENT_TILT_WARN_DEG: float = 0.5


def read_sections(path: str | Path) -> dict[str, tuple[int, int]]:
    """Read the six sections from a JSON of ``{name: {"start": s, "end": e}}``.

    Other sections (``x_rot`` ...) are ignored. Raises InputError naming what is missing.
    """
    return read_section_file(path, SIX_POSITIONS)


def read_section_file(
    path: str | Path, names: Iterable[str] | None = None
) -> dict[str, tuple[int, int]]:
    """Sample ranges from a JSON file of ``{name: {"start": s, "end": e}}`` (end exclusive).

    Parameters
    ----------
    path : str or Path
    names : iterable of str, optional
        The sections wanted (others are ignored; a missing one is an error). None: every
        entry of the file.

    Returns
    -------
    dict of str to (int, int)
        ``0 <= start < end`` for each; ``start`` and ``end`` are whole JSON numbers (a
        fraction, text, a boolean, inf are refused, never truncated or read as 1); the
        sections wanted do not overlap (a sample would be counted twice).

    Raises
    ------
    InputError
        Unreadable, not UTF-8, not JSON, nested too deeply, not an object, a missing section
        or a bad bound: the message names the file and the section.
    """
    p = Path(path)
    try:
        data: Any = json.loads(p.read_bytes().decode("utf-8-sig"))
    except OSError as exc:
        raise InputError(f"cannot read sections {p}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise InputError(
            f"sections {p} is not UTF-8 text (byte {exc.object[exc.start]:#04x} "
            f"at offset {exc.start}): give a JSON file"
        ) from None
    except json.JSONDecodeError as exc:
        raise InputError(f"sections {p} is not valid JSON: {exc}") from None
    except RecursionError:
        raise InputError(f"sections {p} is nested too deeply to be a sections file") from None
    if not isinstance(data, dict):
        raise InputError(f"sections {p} must be a JSON object of name -> {{start, end}}")
    wanted = list(data) if names is None else list(names)
    if not wanted:
        raise InputError(f"sections {p} holds no section")
    missing = [k for k in wanted if k not in data]
    if missing:
        raise InputError(
            f"sections {p} lacks {', '.join(missing)}: it needs {', '.join(wanted)}, "
            'each {"start": sample, "end": sample}'
        )
    out: dict[str, tuple[int, int]] = {}
    for name in wanted:
        entry = data[name]
        bounds = [entry.get(k) for k in ("start", "end")] if isinstance(entry, dict) else []
        # Whole JSON numbers only: a float would be truncated, text or true read as 1.
        if len(bounds) != 2 or not all(_is_sample_index(b) for b in bounds):
            raise InputError(
                f'sections {p}: {name} must be {{"start": sample, "end": sample}} with '
                f"whole sample numbers, got {entry!r}"[:300]
            )
        start, end = int(bounds[0] or 0), int(bounds[1] or 0)  # checked whole numbers
        if not 0 <= start < end:
            raise InputError(f"sections {p}: {name} has start {start} and end {end}")
        out[name] = (start, end)
    ordered = sorted(out.items(), key=lambda kv: kv[1])
    for (n0, (a0, b0)), (n1, (a1, b1)) in zip(ordered, ordered[1:]):
        if a1 < b0:  # a sample in two sections would be counted twice
            raise InputError(
                f"sections {p}: {n0} [{a0}, {b0}) and {n1} [{a1}, {b1}) overlap; every "
                "sample may belong to one section only"
            )
    return out


def _is_sample_index(x: Any) -> bool:
    if isinstance(x, bool):
        return False
    if isinstance(x, int):
        return True
    return isinstance(x, float) and x.is_integer()


def _check_faces(means: Array, var: Array, counts: Array) -> None:
    """Each pair of faces must move its own axis, the right way and beyond the noise.

    For axis j, d = mean(j up) - mean(j down) is 2 g along j whatever the offset and unit:
    d_j must exceed half of |d| (the axis within 60 degrees of where it should point) and
    five standard errors of the two means (the sensor did turn over).
    """
    names = list(SIX_POSITIONS)
    for j in range(3):
        up, down = 2 * j, 2 * j + 1
        d = means[up] - means[down]
        se = float(np.sqrt(var[up, j] / counts[up] + var[down, j] / counts[down]))
        if not (d[j] > 0.5 * float(np.linalg.norm(d)) and d[j] > 5.0 * se):
            mu, md = (", ".join(f"{v:.4g}" for v in means[k]) for k in (up, down))
            raise InputError(
                f"sections {names[up]} and {names[down]} read ({mu}) and ({md}) on average: "
                f"axis {'xyz'[j]} does not turn from +1 g to -1 g between them; check which "
                "samples each section covers (or let inclino detect them without --sections)"
            )


def section_means(accel: Array, sections: dict[str, tuple[int, int]]) -> tuple[Array, Array, Array]:
    """Means (6, 3), within-section variances (6, 3) and counts (6,) in SIX_POSITIONS order."""
    n = accel.shape[0]
    means, var, counts = [], [], []
    for name in SIX_POSITIONS:  # six sections, not a loop over samples
        start, end = sections[name]
        if end > n:
            raise InputError(
                f"section {name} ends at sample {end} but the recording has {n} samples"
            )
        seg = accel[start:end]
        means.append(seg.mean(axis=0))
        var.append(seg.var(axis=0, ddof=1) if seg.shape[0] > 1 else np.zeros(3))
        counts.append(seg.shape[0])
    return np.array(means), np.array(var), np.array(counts, dtype=np.float64)


def detect_six_positions(
    accel: ArrayLike,
    *,
    rate_hz: float,
    init_static_s: float,
    window_s: float = 1.0,
    threshold_factor: float = 4.0,
    min_duration_s: float = 0.5,
    max_tilt_deg: float = 20.0,
) -> dict[str, tuple[int, int]]:
    """Find the six positions automatically: static intervals (Tedaldi et al. 2014) whose
    mean points within ``max_tilt_deg`` of +-x, +-y or +-z; the longest one per position.

    Raises InputError naming the positions that were not found.
    """
    a = np.asarray(accel, dtype=np.float64)
    st = detect_static(
        a,
        rate_hz=rate_hz,
        init_static_s=init_static_s,
        window_s=window_s,
        threshold_factor=threshold_factor,
        min_duration_s=min_duration_s,
    )
    # The bias is unknown here; centre on the midpoint of each axis's extremes.
    centre = 0.5 * (st.means.max(axis=0) + st.means.min(axis=0)) if len(st) else np.zeros(3)
    v = st.means - centre
    norm = np.linalg.norm(v, axis=1)
    axis = np.argmax(np.abs(v), axis=1)
    cos = np.abs(v[np.arange(len(st)), axis]) / np.where(norm > 0, norm, 1.0)
    sign = np.sign(v[np.arange(len(st)), axis])
    ok = cos >= np.cos(np.radians(max_tilt_deg))
    found: dict[str, tuple[int, int]] = {}
    for name, (ax, sg) in SIX_POSITIONS.items():
        cand = np.flatnonzero(ok & (axis == ax) & (sign == sg))
        if cand.size:
            best = cand[np.argmax(st.counts[cand])]
            found[name] = (int(st.starts[best]), int(st.ends[best]))
    missing = [k for k in SIX_POSITIONS if k not in found]
    if missing:
        raise InputError(
            f"found {len(st)} static intervals but no position for {', '.join(missing)}; "
            "give the sections in a JSON (--sections), or change --init-static / the "
            "threshold so that each axis is seen still at +1 g and -1 g"
        )
    return found


def six_position_parameters(means: ArrayLike, *, gravity_out: float) -> tuple[Array, Array]:
    """M and b from the six section means (SIX_POSITIONS order).

    T = (U^+ - U^-) / (2 g), M = T^-1; b = M^-1 p with p_j = (M h_j)_j, h_j the midpoint
    (u_j^+ + u_j^-) / 2 of pair j (module docstring: b = M^-1 diag(M H)).

    Parameters
    ----------
    means : array_like, shape (6, 3), unit_in
    gravity_out : float, unit_out

    Returns
    -------
    matrix : ndarray, shape (3, 3), unit_out / unit_in
    bias : ndarray, shape (3,), unit_in
    """
    u = np.asarray(means, dtype=np.float64)
    t = (u[0::2] - u[1::2]).T / (2.0 * gravity_out)  # column j: (u_j^+ - u_j^-) / 2g
    m: Array = np.asarray(np.linalg.inv(t), dtype=np.float64)
    h = 0.5 * (u[0::2] + u[1::2])  # row j: h_j
    p = np.sum(m * h, axis=1)  # p_j = m_j . h_j = (M h_j)_j
    bias: Array = t @ p
    return m, bias


def placement_tilt_deg(
    means: ArrayLike, matrix: ArrayLike, bias: ArrayLike, *, gravity_out: float
) -> Array:
    """Common-mode placement tilt of each pair, degrees, shape (3,).

    asin(|M (h_j - b)| / g): the calibrated midpoint of pair j, whose on-axis component the
    pairwise bias makes zero, is g c_j, c_j the half-sum of the two positions' off-axis
    gravity directions (module docstring). It is the tilt that a bias estimate from all six
    means would have read as bias.
    """
    u = np.asarray(means, dtype=np.float64)
    h = 0.5 * (u[0::2] + u[1::2])
    c = (h - np.asarray(bias, dtype=np.float64)) @ np.asarray(matrix, dtype=np.float64).T
    ratio = np.clip(np.linalg.norm(c, axis=1) / gravity_out, 0.0, 1.0)
    return np.asarray(np.degrees(np.arcsin(ratio)), dtype=np.float64)


def six_position_jacobian(means: ArrayLike, *, gravity_out: float) -> Array:
    """d [b, M row by row] / d [u_1, ..., u_6] (each section mean's 3 components), (12, 18).

    Exact first derivatives of :func:`six_position_parameters`: for a change du of one
    mean, dT = (du_j^+ - du_j^-) e_j^T / 2g, dM = -M dT M, dh_j = (du_j^+ + du_j^-) / 2 and
    db = T q with q_j = dm_j . (h_j - b) + m_j . dh_j.
    """
    u = np.asarray(means, dtype=np.float64)
    m, b = six_position_parameters(u, gravity_out=gravity_out)
    t = np.linalg.inv(m)
    h = 0.5 * (u[0::2] + u[1::2])
    jac = np.zeros((12, 18))
    for k in range(6):  # 18 unit changes of the six means, not a loop over samples
        pair, sign = divmod(k, 2)
        for c in range(3):
            dt = np.zeros((3, 3))
            dt[c, pair] = (1.0 if sign == 0 else -1.0) / (2.0 * gravity_out)
            dm = -m @ dt @ m
            dh = np.zeros((3, 3))
            dh[pair, c] = 0.5
            q = np.sum(dm * (h - b), axis=1) + np.sum(m * dh, axis=1)
            jac[:3, 3 * k + c] = t @ q
            jac[3:, 3 * k + c] = dm.ravel()
    return jac


def six_position_covariance(
    means: ArrayLike,
    mean_covariance: ArrayLike,
    *,
    gravity_out: float,
    drift_floor: float = 0.0,
) -> Array:
    """Covariance of [b, M row by row] (12, 12) from the noise of the six section means.

    C = J S J^T, J from :func:`six_position_jacobian`, S block diagonal: per section its
    mean's covariance (within-section covariance / count) plus the drift floor
    sigma_d^2 T T^T (sigma_d in unit_out, carried to unit_in by T = M^-1).

    Parameters
    ----------
    means : array_like, shape (6, 3), unit_in
    mean_covariance : array_like, shape (6, 3, 3), unit_in^2
        Covariance of each section mean.
    gravity_out : float, unit_out
    drift_floor : float, unit_out
        sigma_d, the std no section mean is taken to be better than.
    """
    u = np.asarray(means, dtype=np.float64)
    s_k = np.asarray(mean_covariance, dtype=np.float64)
    m, _ = six_position_parameters(u, gravity_out=gravity_out)
    t = np.linalg.inv(m)
    floor = drift_floor**2 * (t @ t.T)
    s = np.zeros((18, 18))
    for k in range(6):
        s[3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = s_k[k] + floor
    jac = six_position_jacobian(u, gravity_out=gravity_out)
    cov: Array = jac @ s @ jac.T
    return 0.5 * (cov + cov.T)


def calibrate_six_position(
    accel: ArrayLike,
    sections: dict[str, tuple[int, int]],
    *,
    unit: str,
    unit_out: str | None = None,
    gravity_out: float | None = None,
    drift_floor_g: float = DRIFT_FLOOR_G,
) -> CalibrationResult:
    """Six-position calibration from the sections of a recording (module docstring).

    Parameters
    ----------
    accel : array_like, shape (N, 3), ``unit``
        The whole recording.
    sections : dict name -> (start, end)
        Sample ranges (end exclusive) of ``x_p, x_a, y_p, y_a, z_p, z_a``.
    unit, unit_out, gravity_out
        As in :func:`~inclino.calibration.turntable.calibrate_turntable`.
    drift_floor_g : float, g_n
        The std no section mean is taken to be better than (default
        :data:`DRIFT_FLOOR_G`), in g_n.

    Returns
    -------
    CalibrationResult
        ``residual_rms``: RMS of |M (a - b)| - g over every sample of the six sections
        (unit_out). ``parameter_covariance``: from the noise of the six section means plus
        the drift floor (:func:`six_position_covariance`). ``placement_tilt_deg``: the
        common-mode placement tilt of each pair (:func:`placement_tilt_deg`); a warning
        names a pair above :data:`PLACEMENT_TILT_WARN_DEG`.
    """
    units = estimator_units(unit, unit_out, gravity_out)
    g = units.gravity_out
    if not (math.isfinite(drift_floor_g) and drift_floor_g >= 0):
        raise InputError(f"drift floor must be a finite number >= 0 g, got {drift_floor_g}")
    a = np.asarray(accel, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"readings must have shape (N, 3), got {a.shape}")
    means, var, counts = section_means(a, sections)
    _check_faces(means, var, counts)
    matrix, bias = six_position_parameters(means, gravity_out=g)
    mean_cov = []
    sq, n_tot = 0.0, 0
    for name in SIX_POSITIONS:  # six sections, not a loop over samples
        start, end = sections[name]
        seg = a[start:end]
        n = seg.shape[0]
        mean_cov.append(np.cov(seg, rowvar=False) / n if n > 1 else np.zeros((3, 3)))
        sq += float(np.sum((np.linalg.norm((seg - bias) @ matrix.T, axis=1) - g) ** 2))
        n_tot += n
    cov = six_position_covariance(
        means,
        np.array(mean_cov),
        gravity_out=g,
        drift_floor=drift_floor_g * default_gravity(units.unit_out),
    )
    tilt = placement_tilt_deg(means, matrix, bias, gravity_out=g)
    warnings: tuple[str, ...] = ()
    high = [f"{'xyz'[j]} {tilt[j]:.2f} deg" for j in range(3) if tilt[j] > PLACEMENT_TILT_WARN_DEG]
    if high:
        warnings = (
            f"common-mode placement tilt above {PLACEMENT_TILT_WARN_DEG:g} deg ({', '.join(high)}): "
            "the device did not sit square in both positions of the pair; the bias is "
            "insensitive to it to first order, but a placement this far off axis suggests a "
            "differential tilt of the same size, which M takes as misalignment: place the "
            "device against a square edge and calibrate again",
        )
    return units.result(
        "six-position",
        bias=bias,
        matrix=matrix,
        residual_rms=float(np.sqrt(sq / n_tot)),
        parameter_covariance=cov,
        n_samples=n_tot,
        n_intervals=6,
        warnings=warnings,
        placement_tilt_deg=tilt,
    )
