"""Error budget of a sensor model over an attitude envelope and a temperature range.

Each term of a :class:`~inclino.sensor.SensorModel` is propagated into pitch and roll error
on its own (docs/sensor-model.md):

systematic terms (bias, bias drift, scale error, scale drift, misalignment, nonlinearity)
    Datasheets give magnitudes (±x) whose signs a given part draws at random, so each term's
    error at an attitude is the largest |f(y) - f(a)| over every sign pattern of its
    entries (8 per-axis patterns, 64 for the six off-diagonal misalignment entries),
    evaluated exactly through the nonlinear pitch and roll formulas. Drift terms are taken
    at the end of the temperature range farthest from the reference temperature.
quantisation
    Per axis, the smaller of two bounds of the reading's error |Q(y + n) - y|. The
    staircase bound: |Q(z) - z| <= LSB/2 for every z, so |Q(y + n) - y| <= LSB/2 + |n|: a
    systematic LSB/2 and the noise n alone (right where the noise is far below one LSB:
    there the error is the deterministic staircase, not a noise of LSB/sqrt(12)). The
    dithered bound: the largest mean error q = max_y |E[Q(y + n)] - y| (~0 once the noise
    exceeds about half an LSB) and the noise with the quantisation noise LSB^2/12 added
    (averaged like the noise). Both are carried to first order, sum_i |df/da_i| q_i: a bound
    over the continuum of attitudes (a grid would miss the staircase's peaks). The reading's
    own variance near a decision level (a two-level toggle, up to LSB^2/4) is not used: k
    sigma is no bound for a two-point law.
noise (random)
    k sigma, sigma = sqrt(J Sigma J^T) with Sigma diagonal: white noise, bias instability
    and random walk at the averaging time (plus LSB^2/12 where the dithered bound applies);
    k is the two-sided normal quantile of the confidence (k = 3 at 99.73 %).

Combined at each attitude, then maximised over the envelope:

    worst case = sum of the systematic terms + k sigma    (all at their worst together)
    RSS        = sqrt(sum of the systematic terms^2 + (k sigma)^2)

Cross terms between systematic terms (bias x scale ...) are second order and not included.
All angles in rad; :meth:`ErrorBudget.to_dict` reports degrees.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ..sensor.model import SensorModel
from ..tilt import (
    PitchFormula,
    RollFormula,
    gravity_body,
    pitch_derivatives,
    roll_derivatives,
    tilt,
    wrap_angle,
)

__all__ = [
    "Combine",
    "ErrorBudget",
    "Envelope",
    "SYSTEMATIC_TERMS",
    "TermContribution",
    "error_budget",
    "k_sigma",
    "plot_budget",
]

Array = NDArray[np.float64]
Combine = Literal["worst", "rss"]

#: Systematic terms of the budget, in table order (then "quantization" and "noise").
SYSTEMATIC_TERMS: tuple[str, ...] = (
    "bias",
    "bias_tc",
    "scale",
    "scale_tc",
    "misalignment",
    "nonlinearity",
)
_TERM_FIELD = {
    "bias": "bias_g",
    "bias_tc": "bias_tc_g_per_c",
    "scale": "scale_error",
    "scale_tc": "scale_tc_per_c",
    "misalignment": "misalignment",
    "nonlinearity": "nonlinearity_g_per_g2",
}
_OFF_DIAGONAL = [(i, j) for i in range(3) for j in range(3) if i != j]


def k_sigma(confidence: float) -> float:
    """Two-sided normal quantile: P(|x| <= k sigma) = confidence (0.9973 -> 3.0)."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    from scipy.special import ndtri  # here: scipy is slow to import

    return float(ndtri(0.5 * (1.0 + confidence)))


@dataclass(frozen=True)
class Envelope:
    """Attitudes and temperatures over which the budget takes its worst case.

    Parameters
    ----------
    pitch_max_rad : float, rad
        |pitch| <= pitch_max_rad (< pi/2: roll is unobservable at +/-90 deg).
    roll_max_rad : float, rad
        |roll| <= roll_max_rad; pi (the default) is every roll.
    temperature_min_c, temperature_max_c : float, degC
    pitch_points, roll_points : int
        Grid density (roll over the full circle excludes its duplicate end point).
    """

    pitch_max_rad: float
    roll_max_rad: float = math.pi
    temperature_min_c: float = 25.0
    temperature_max_c: float = 25.0
    pitch_points: int = 61
    roll_points: int = 73

    def __post_init__(self) -> None:
        if not 0.0 <= self.pitch_max_rad < math.pi / 2:
            raise ValueError(
                f"pitch range must lie in [0, 90) deg, got {math.degrees(self.pitch_max_rad):g}"
            )
        if not 0.0 <= self.roll_max_rad <= math.pi + 1e-12:
            raise ValueError(
                f"roll range must lie in [0, 180] deg, got {math.degrees(self.roll_max_rad):g}"
            )
        if self.temperature_max_c < self.temperature_min_c:
            raise ValueError("temperature range: the maximum is below the minimum")
        if self.pitch_points < 1 or self.roll_points < 1:
            raise ValueError("the envelope needs at least one point per axis")

    def grid(self) -> tuple[Array, Array]:
        """Pitch (n,) and roll (m,) of the grid, rad."""
        pitch = (
            np.linspace(-self.pitch_max_rad, self.pitch_max_rad, self.pitch_points)
            if self.pitch_points > 1
            else np.zeros(1)
        )
        if self.roll_max_rad >= math.pi:
            roll = np.linspace(-math.pi, math.pi, self.roll_points, endpoint=False)
        elif self.roll_points > 1:
            roll = np.linspace(-self.roll_max_rad, self.roll_max_rad, self.roll_points)
        else:
            roll = np.zeros(1)
        return pitch, roll

    def max_temperature_offset_c(self, reference_c: float) -> float:
        """Largest |T - T_ref| over the range (degC): where the drift terms peak."""
        return max(
            abs(self.temperature_min_c - reference_c), abs(self.temperature_max_c - reference_c)
        )


@dataclass(frozen=True)
class TermContribution:
    """One row of the budget: the term's largest error over the envelope (rad)."""

    name: str
    kind: Literal["systematic", "random"]
    pitch_rad: float
    roll_rad: float


@dataclass(frozen=True, eq=False)
class ErrorBudget:
    """The budget of one sensor model over one envelope (see the module docstring).

    Attributes
    ----------
    terms : tuple of TermContribution
        Each term alone, its maximum over the envelope.
    pitch_worst_rad, roll_worst_rad, pitch_rss_rad, roll_rss_rad : float
        The combined error, maximised over the envelope.
    pitch_grid_rad : (n,) ; pitch_curves, roll_curves : dict name -> (n,)
        Per pitch, the maximum over roll of each term and of both totals (for the figure).
    """

    sensor: str
    envelope: Envelope
    confidence: float
    k: float
    pitch_formula: str
    terms: tuple[TermContribution, ...]
    pitch_worst_rad: float
    roll_worst_rad: float
    pitch_rss_rad: float
    roll_rss_rad: float
    pitch_grid_rad: Array
    pitch_curves: dict[str, Array] = field(default_factory=dict)
    roll_curves: dict[str, Array] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def total(self, combine: Combine = "worst") -> tuple[float, float]:
        """(pitch, roll) combined error, rad."""
        if combine == "worst":
            return self.pitch_worst_rad, self.roll_worst_rad
        if combine == "rss":
            return self.pitch_rss_rad, self.roll_rss_rad
        raise ValueError(f"combine must be 'worst' or 'rss', got {combine!r}")

    def dominant(self, axis: Literal["pitch", "roll", "both"] = "both") -> str:
        """The term with the largest contribution (to the worse axis for "both")."""
        if not self.terms:
            return "none"
        if axis == "both":
            axis = "pitch" if self.pitch_worst_rad >= self.roll_worst_rad else "roll"

        def key(t: TermContribution) -> float:
            return t.pitch_rad if axis == "pitch" else t.roll_rad

        best = max(self.terms, key=key)
        return best.name if key(best) > 0 else "none"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary, angles in degrees."""
        env = self.envelope
        return {
            "sensor": self.sensor,
            "pitch_range_deg": math.degrees(env.pitch_max_rad),
            "roll_range_deg": math.degrees(env.roll_max_rad),
            "temperature_c": [env.temperature_min_c, env.temperature_max_c],
            "confidence": self.confidence,
            "k_sigma": self.k,
            "pitch_formula": self.pitch_formula,
            "terms": [
                {
                    "term": t.name,
                    "kind": t.kind,
                    "pitch_error_deg": math.degrees(t.pitch_rad),
                    "roll_error_deg": math.degrees(t.roll_rad),
                }
                for t in self.terms
            ],
            "pitch_worst_deg": math.degrees(self.pitch_worst_rad),
            "roll_worst_deg": math.degrees(self.roll_worst_rad),
            "pitch_rss_deg": math.degrees(self.pitch_rss_rad),
            "roll_rss_deg": math.degrees(self.roll_rss_rad),
            "dominant_term": self.dominant(),
            "notes": list(self.notes),
        }


def _angles(
    reading: Array, pitch_formula: PitchFormula, roll_formula: RollFormula
) -> tuple[Array, Array]:
    res = tilt(reading, pitch_formula=pitch_formula, roll_formula=roll_formula)
    return np.asarray(res.pitch, dtype=np.float64), np.asarray(res.roll, dtype=np.float64)


def _corner_models(model: SensorModel, term: str, dt_c: float) -> list[SensorModel]:
    """The term alone, with every sign pattern of its entries (drift at T_ref + dt)."""
    name = _TERM_FIELD[term]
    base = model.only(term)
    if term in ("bias_tc", "scale_tc"):
        if dt_c == 0.0:
            return []
        base = replace(base, temperature_c=model.reference_temperature_c + dt_c)
    mag = np.abs(np.asarray(getattr(model, name)))
    if not np.any(mag > 0):
        return []
    out = []
    if term == "misalignment":
        for signs in itertools.product((1.0, -1.0), repeat=6):
            m = np.zeros((3, 3))
            for (i, j), s in zip(_OFF_DIAGONAL, signs):
                m[i, j] = s * mag[i, j]
            out.append(replace(base, misalignment=m))
    else:
        for signs in itertools.product((1.0, -1.0), repeat=3):
            out.append(replace(base, **{name: mag * np.array(signs)}))
    return out


def error_budget(
    model: SensorModel,
    envelope: Envelope,
    *,
    confidence: float = 0.9973,
    pitch_formula: PitchFormula = "atan2",
    roll_formula: RollFormula = "atan2",
) -> ErrorBudget:
    """Each term's contribution and the combined pitch and roll error over the envelope.

    Parameters
    ----------
    model : SensorModel
        Magnitudes of its systematic terms are used with every sign (datasheet ±x).
    envelope : Envelope
    confidence : float
        Two-sided confidence of the random term (0.9973: k = 3).
    pitch_formula, roll_formula :
        The formulas of the instrument (see :mod:`inclino.tilt`).

    Returns
    -------
    ErrorBudget
    """
    k = k_sigma(confidence)
    pitch, roll = envelope.grid()
    th, ga = np.meshgrid(pitch, roll, indexing="ij")
    a = gravity_body(th, ga)
    p0, r0 = _angles(a, pitch_formula, roll_formula)
    dt = envelope.max_temperature_offset_c(model.reference_temperature_c)

    sys_p: dict[str, Array] = {}
    sys_r: dict[str, Array] = {}
    for term in SYSTEMATIC_TERMS:
        corners = _corner_models(model, term, dt)
        if not corners:
            continue
        readings = np.stack([c.signal_g(a) for c in corners])
        pc, rc = _angles(readings, pitch_formula, roll_formula)
        sys_p[term] = np.max(np.abs(pc - p0), axis=0)
        sys_r[term] = np.max(np.abs(wrap_angle(rc - r0)), axis=0)

    _, jp, _ = pitch_derivatives(a, formula=pitch_formula)
    _, jr, _ = roll_derivatives(a, formula=roll_formula)
    # Random part of one reading (g_n^2 per axis) and the quantiser's share, per axis the
    # smaller of two bounds of |Q(y + n) - y| (see the module docstring).
    sd = model.reading_noise_std_g
    var = sd**2
    q = model.quantizer
    if q is not None:
        s1 = model.sample_noise_std_g
        lsb = q.step_g
        qmax = np.array([q.max_mean_error_g(float(s)) for s in s1])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(s1 > 0, var / np.where(s1 > 0, s1**2, 1.0), 0.0)
        var_dithered = var + ratio * lsb**2 / 12.0
        staircase = 0.5 * lsb + k * sd <= qmax + k * np.sqrt(var_dithered)
        qsys = np.where(staircase, 0.5 * lsb, qmax)
        var = np.where(staircase, var, var_dithered)
        if np.any(qsys > 0):
            sys_p["quantization"] = np.abs(jp) @ qsys
            sys_r["quantization"] = np.abs(jr) @ qsys
    if model.range_g is not None and model.range_g < 1.0:
        pc, rc = _angles(np.clip(a, -model.range_g, model.range_g), pitch_formula, roll_formula)
        sys_p["saturation"] = np.abs(pc - p0)
        sys_r["saturation"] = np.abs(wrap_angle(rc - r0))

    noise_p = k * np.sqrt(jp**2 @ var)
    noise_r = k * np.sqrt(jr**2 @ var)

    zero = np.zeros(th.shape)
    sum_p = sum(sys_p.values(), zero)
    sum_r = sum(sys_r.values(), zero)
    sq_p = sum((v * v for v in sys_p.values()), zero)
    sq_r = sum((v * v for v in sys_r.values()), zero)
    worst_p, worst_r = sum_p + noise_p, sum_r + noise_r
    rss_p, rss_r = np.sqrt(sq_p + noise_p**2), np.sqrt(sq_r + noise_r**2)

    terms = [
        TermContribution(t, "systematic", float(sys_p[t].max()), float(sys_r[t].max()))
        for t in sys_p
    ]
    if np.any(noise_p > 0) or np.any(noise_r > 0):
        terms.append(
            TermContribution("noise", "random", float(noise_p.max()), float(noise_r.max()))
        )
    pitch_curves = {t: sys_p[t].max(axis=1) for t in sys_p}
    roll_curves = {t: sys_r[t].max(axis=1) for t in sys_r}
    pitch_curves["noise"], roll_curves["noise"] = noise_p.max(axis=1), noise_r.max(axis=1)
    pitch_curves["worst case"], roll_curves["worst case"] = worst_p.max(axis=1), worst_r.max(axis=1)
    pitch_curves["RSS"], roll_curves["RSS"] = rss_p.max(axis=1), rss_r.max(axis=1)
    notes = tuple(n for n in model.notes if n.startswith("absent") or "assumed" in n)
    return ErrorBudget(
        sensor=model.name,
        envelope=envelope,
        confidence=confidence,
        k=k,
        pitch_formula=pitch_formula,
        terms=tuple(terms),
        pitch_worst_rad=float(worst_p.max()),
        roll_worst_rad=float(worst_r.max()),
        pitch_rss_rad=float(rss_p.max()),
        roll_rss_rad=float(rss_r.max()),
        pitch_grid_rad=pitch,
        pitch_curves=pitch_curves,
        roll_curves=roll_curves,
        notes=notes,
    )


def plot_budget(budget: ErrorBudget, path: str | None = None, *, stacked: bool = False) -> Any:
    """Figure of a budget: each term's contribution (bars) and both totals against pitch.

    Returns the matplotlib Figure; with ``path``, also writes it (format from the suffix).
    ``stacked``: the three panels one above the other, 5 in wide (a report's column, a
    phone's width), instead of side by side.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if stacked:
        fig, (ax_bar, ax_p, ax_r) = plt.subplots(3, 1, figsize=(5.0, 10.5), layout="constrained")
    else:
        fig, (ax_bar, ax_p, ax_r) = plt.subplots(1, 3, figsize=(14, 4.2), layout="constrained")
    names = [t.name for t in budget.terms] + ["worst case", "RSS"]
    pv = [math.degrees(t.pitch_rad) for t in budget.terms] + [
        math.degrees(budget.pitch_worst_rad),
        math.degrees(budget.pitch_rss_rad),
    ]
    rv = [math.degrees(t.roll_rad) for t in budget.terms] + [
        math.degrees(budget.roll_worst_rad),
        math.degrees(budget.roll_rss_rad),
    ]
    y = np.arange(len(names))
    ax_bar.barh(y - 0.2, pv, height=0.4, label="pitch")
    ax_bar.barh(y + 0.2, rv, height=0.4, label="roll")
    ax_bar.set_yticks(y, names)
    ax_bar.invert_yaxis()
    ax_bar.set_xlabel("largest error over the envelope (deg)")
    ax_bar.legend()
    env = budget.envelope
    ax_bar.set_title(
        f"{budget.sensor}: |pitch| <= {math.degrees(env.pitch_max_rad):g} deg,"
        + ("\n" if stacked else " ")
        + f"{env.temperature_min_c:g}..{env.temperature_max_c:g} degC, "
        f"k = {budget.k:.2f}",
        fontsize=9,
    )
    x = np.degrees(budget.pitch_grid_rad)
    for ax, curves, what in (
        (ax_p, budget.pitch_curves, "pitch"),
        (ax_r, budget.roll_curves, "roll"),
    ):
        for name, c in curves.items():
            style = "-" if name in ("worst case", "RSS") else "--"
            width = 2.0 if name in ("worst case", "RSS") else 1.0
            ax.plot(x, np.degrees(c), style, lw=width, label=name)
        ax.set_xlabel("true pitch (deg)")
        ax.set_ylabel(f"{what} error, max over roll (deg)")
        ax.grid(True, alpha=0.3)
    ax_r.legend(fontsize=9 if stacked else 7)
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
