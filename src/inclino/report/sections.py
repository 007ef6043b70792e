"""The sections of a study report, each built from the public API of one part of inclino.

A section builder takes the :class:`StudyInputs` and returns a
:class:`~inclino.report.document.Section` (or None when its inputs are absent, e.g. no
recording given). :func:`build_sections` runs them in order. Every error propagates (an
ImportError too: every module a section uses is part of the package or a declared
dependency), so a section never fails in silence.
"""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..random import RngLike
from ..sensor.error_source import AccelErrorSource, GaussianAccelError
from .document import Figure, Section, Table
from .images import figure_svg

__all__ = [
    "SECTION_BUILDERS",
    "SectionBuilder",
    "Study",
    "StudyInputs",
    "build_sections",
]

Progress = Callable[[str], None]


def _quiet(_msg: str) -> None:
    return None


@dataclass(frozen=True)
class StudyInputs:
    """What a study report is made from.

    Attributes
    ----------
    error : AccelErrorSource
        The accelerometer's error model of the paper's simulation (Figs 3-6): a Gaussian
        bias/noise or a sensor model.
    error_label : str
        How to name it in the report.
    sensor : AccelErrorSource or None
        The sensor of the virtual turntable experiment, its analysis and calibration
        (default: ``error``).
    sensor_label : str
        How to name it.
    part : str or None
        Catalog part name, for the datasheet section.
    recording : Path or None
        A user's recording (CSV or Parquet, see docs/data-format.md).
    recording_unit : str or None
        Unit of the recording's ax, ay, az (None: its metadata, else g).
    recording_columns : (str, str, str) or None
        The file's names of the ax, ay, az columns, when they differ.
    recording_rate_hz : float or None
        Its sampling rate (Hz), when neither its metadata nor a t column gives it.
    calibration : Path or None
        A calibration JSON (see docs/calibration.md).
    samples : int
        Monte Carlo draws per attitude.
    experiment_samples : int
        Samples per turntable position in the virtual experiment.
    target_deg, pitch_range_deg : float
        The selection's accuracy target (deg, pitch and roll) over |pitch| <= the range
        and every roll.
    temperature_c : (float, float), degC
        The operating range the selection is also answered for (calibrated over it).
    averaging_s : float, s
        The averaging time of the calibrated settings of the selection.
    rng : seed or Generator
    progress : callable
        Called with a short message before each step that takes more than a moment.
    work_dir : Path or None
        Where simulated recordings are written (kept for the user); None: a temporary
        directory, removed afterwards.
    """

    error: AccelErrorSource = field(default_factory=GaussianAccelError.paper)
    error_label: str = "the paper's N(0.012 g, 0.001 g) per axis"
    sensor: AccelErrorSource | None = None
    sensor_label: str = ""
    part: str | None = None
    recording: Path | None = None
    recording_unit: str | None = None
    recording_columns: tuple[str, str, str] | None = None
    recording_rate_hz: float | None = None
    calibration: Path | None = None
    samples: int = 20_000
    experiment_samples: int = 200
    target_deg: float = 0.1
    pitch_range_deg: float = 60.0
    temperature_c: tuple[float, float] = (-20.0, 60.0)
    averaging_s: float = 1.0
    rng: RngLike = 0
    progress: Progress = _quiet
    work_dir: Path | None = None

    @property
    def test_sensor(self) -> AccelErrorSource:
        """The sensor of the experiment (``sensor``, else ``error``)."""
        return self.sensor if self.sensor is not None else self.error


class Study:
    """The inputs of one report and the results its sections share (computed once).

    ``cache`` holds intermediate results by name (e.g. the simulated experiment), so that
    a later section (fit, calibration) reuses what an earlier one computed.
    """

    def __init__(self, inputs: StudyInputs, work_dir: Path) -> None:
        self.inputs = inputs
        self.work_dir = work_dir
        self.cache: dict[str, Any] = {}

    def progress(self, message: str) -> None:
        self.inputs.progress(message)


@dataclass(frozen=True)
class SectionBuilder:
    """One section: its key, its title, and the function that builds it."""

    key: str
    title: str
    build: Callable[[Study], Section | None]


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------


def _svg_figure(fig_data: Any, *, caption: str = "", name: str | None = None) -> Figure:
    """A report Figure of a :class:`inclino.paper.FigureData` drawn by ``plot_figure``."""
    from ..paper import plot_figure

    nm = name or fig_data.name
    fig = plot_figure(fig_data)
    return Figure(
        name=nm,
        title=fig_data.title,
        svg=figure_svg(fig, name=nm),
        data=fig_data,
        caption=caption or fig_data.note,
    )


def _at(fd: Any, x: float, series: str) -> float:
    i = int(np.argmin(np.abs(np.asarray(fd.x) - x)))
    if abs(float(fd.x[i]) - x) > 1e-9:
        return math.nan
    return float(fd.series[series][i])


def _error_terms(error: AccelErrorSource) -> tuple[tuple[str, float, float], ...]:
    """Bias and noise of an error source at rest, level (what the paper's model sees)."""
    a = np.array([0.0, 0.0, 1.0])
    mu = np.asarray(error.mean_reading(a), dtype=np.float64) - a
    cov = np.asarray(error.noise_covariance(a), dtype=np.float64).reshape(3, 3)
    sd = np.sqrt(np.diag(cov))
    rows = []
    for i, ax in enumerate("xyz"):
        rows.append((f"{ax}", float(mu[i]) * 1e3, float(sd[i]) * 1e3))
    return tuple(rows)


# --------------------------------------------------------------------------------------
# sections
# --------------------------------------------------------------------------------------


def _sensor(study: Study) -> Section:
    inp = study.inputs
    items: list[Figure | Table] = []
    paragraphs = [
        f"Error model of the paper's simulation (Figs 3-6): {inp.error_label}.",
        "Its mean error (bias) and noise at rest, level, as the paper's model sees them "
        "(angle error = measured - true, except where a figure says it follows the paper).",
    ]
    items.append(
        Table(
            "sensor-error",
            "Accelerometer error at rest, level",
            ("axis", "mean error (mg)", "noise std (mg)"),
            _error_terms(inp.error),
            "mg = 1e-3 g_n (9.80665 m/s^2). From the error source's mean_reading and "
            "noise_covariance at a = (0, 0, 1 g).",
        )
    )
    if inp.sensor is not None:
        paragraphs.append(
            f"Sensor of the turntable experiment and its calibration: "
            f"{inp.sensor_label or 'a sensor model'}."
        )
        items.append(
            Table(
                "test-sensor-error",
                "The experiment's sensor at rest, level",
                ("axis", "mean error (mg)", "noise std (mg)"),
                _error_terms(inp.sensor),
                "Mean error includes every deterministic term of the model at a = (0, 0, 1 g) "
                "(bias, scale error, misalignment, quantisation).",
            )
        )
        notes = tuple((n,) for n in getattr(inp.sensor, "notes", ()))
        if notes:
            items.append(
                Table(
                    "test-sensor-notes",
                    "How the sensor model was made",
                    ("note",),
                    notes,
                    "From the catalog part's figures: what each term is and "
                    "where it comes from; absent figures are named.",
                )
            )
    if inp.part is not None:
        from ..sensor.catalog import load_catalog

        part = load_catalog().get(inp.part)
        rows = []
        for key, fig in part.figures.items():
            value = (
                ", ".join(f"{v:g}" for v in fig.value)
                if isinstance(fig.value, tuple)
                else f"{fig.value:g}"
            )
            rows.append(
                (
                    key,
                    value,
                    fig.unit,
                    fig.kind,
                    fig.condition or "",
                    f"{fig.source} [{fig.source_kind}]",
                )
            )
        paragraphs.append(
            f"{part.name} ({part.maker}, {part.kind}, {part.interface}); datasheet: "
            f"{part.datasheet.title}, {part.datasheet.revision}."
            + (f" {part.notes}" if part.notes else "")
        )
        missing = part.missing()
        items.append(
            Table(
                "part-figures",
                f"{part.name}: datasheet figures with their sources",
                ("figure", "value", "unit", "kind", "condition", "source"),
                tuple(rows),
                (
                    "Figures the error budget needs that the catalog lacks for this part: "
                    + ", ".join(missing)
                    + "."
                )
                if missing
                else "The catalog has every figure the error budget needs for this part.",
            )
        )
    return Section("sensor", "The sensor", tuple(paragraphs), tuple(items))


def _paper_figures(study: Study) -> Section:
    inp = study.inputs
    from ..paper import paper_study

    inp.progress(f"error model: Figs 3-6, exact and Monte Carlo ({inp.samples} draws per attitude)")
    figs = paper_study(
        error=inp.error, samples=inp.samples, rng=inp.rng, progress=lambda m: inp.progress(f"  {m}")
    )
    by = {f.name: f for f in figs}
    inp.progress("  drawing figures")
    captions = {
        "fig3": "Mean pitch error against pitch at roll 0: the paper's first-order Eq. 7, "
        "the exact mean, and Monte Carlo (±2 standard errors). Paper's sign "
        "(true - measured).",
        "fig4": "Standard deviation of the pitch error (pitch by asin, Eq. 3): Eq. 9 against "
        "the exact value and Monte Carlo.",
        "fig5": "Mean roll error against roll at the paper's five pitches (Eq. 8, exact, "
        "Monte Carlo). Paper's sign.",
        "fig6": "Standard deviation of the roll error at the paper's five pitches (Eq. 10, "
        "exact, Monte Carlo).",
        "pitch-formulas": "Standard deviation of pitch error from 0 to 89 deg: the paper's "
        "asin (Eq. 3) grows as 1/cos(pitch); atan2 stays at sigma/g. "
        "asin loses its domain where |a_x| + bias exceeds 1 g (gap).",
    }
    items: list[Figure | Table] = [_svg_figure(f, caption=captions.get(f.name, "")) for f in figs]
    f3, f4, f5 = by["fig3"], by["fig4"], by["fig5"]
    rows = []
    for p in (0.0, 30.0, 60.0):
        rows.append(
            (
                f"E(d pitch) at pitch {p:g}",
                _at(f3, p, "paper_eq7"),
                _at(f3, p, "exact"),
                _at(f3, p, "monte_carlo"),
                _at(f3, p, "monte_carlo_se"),
            )
        )
    for p in (0.0, 60.0):
        rows.append(
            (
                f"sigma(d pitch) at pitch {p:g}",
                _at(f4, p, "paper_eq9"),
                _at(f4, p, "exact"),
                _at(f4, p, "monte_carlo"),
                _at(f4, p, "monte_carlo_se"),
            )
        )
    for p, r in ((0.0, 135.0), (0.0, 315.0), (60.0, 135.0)):
        tag = f"pitch{p:g}"
        rows.append(
            (
                f"E(d roll) at pitch {p:g}, roll {r:g}",
                _at(f5, r, f"{tag}_paper_eq8"),
                _at(f5, r, f"{tag}_exact"),
                _at(f5, r, f"{tag}_monte_carlo"),
                _at(f5, r, f"{tag}_monte_carlo_se"),
            )
        )
    table = Table(
        "paper-numbers",
        "The paper's numbers against the exact model and Monte Carlo",
        (
            "quantity (deg, paper's sign)",
            "paper (first order)",
            "exact",
            "Monte Carlo",
            "MC standard error",
        ),
        tuple(rows),
        "With the paper's N(0.012 g, 0.001 g) the paper gives 0.6875, 0.7939 and 1.3751 deg "
        "for E(d pitch) at 0, 30 and 60 deg; the exact mean at 60 deg is 1.348 deg: the "
        "first-order model overstates it. Roll entries at roll 135 and 315 deg.",
    )
    items.insert(0, table)
    at60 = rows[2]
    highlights = (
        (
            "E(d pitch) at pitch 60 deg, paper's sign (true - measured)",
            f"paper {at60[1]:.4f} deg, exact {at60[2]:.4f} deg, Monte Carlo {at60[3]:.4f} "
            f"± {at60[4]:.4f} deg",
        ),
        (
            "sigma(d pitch) at pitch 80 deg",
            f"asin {_at(by['pitch-formulas'], 80.0, 'asin_exact'):.4f} deg, atan2 "
            f"{_at(by['pitch-formulas'], 80.0, 'atan2_exact'):.4f} deg",
        ),
    )
    return Section(
        "error-model",
        "The paper's simulation (Figs 3-6) and where its model stops",
        (
            "The paper propagates an accelerometer error N(mu, sigma) on each axis into pitch "
            "and roll error to first order (its Eqs 7-10). Here every curve is set beside the "
            "exact propagation of the bias and a Monte Carlo simulation that checks both.",
            "What the paper could not show: its first-order mean overstates the error at large "
            "pitch; its pitch formula asin(-a_x/g) makes the noise grow as 1/cos(pitch), which "
            "atan2 avoids; roll's 1/cos(pitch) growth is intrinsic (roll is unobservable at "
            "±90 deg).",
        ),
        tuple(items),
        highlights,
    )


def _noise(study: Study) -> Section | None:
    """Allan deviation of a simulated static record of the error model (or the recording)."""
    inp = study.inputs
    from matplotlib.figure import Figure as MplFigure

    from ..noise.allan import overlapping_adev
    from ..random import as_generator

    rate_hz = 100.0
    n = 2**15
    if inp.recording is not None:
        return None  # the recording section characterises the user's own data
    inp.progress(f"noise: Allan deviation of a simulated static record ({n} samples)")
    gen = as_generator(inp.rng).spawn(1)[0]
    a_true = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (n, 3))
    if _noiseless(inp.test_sensor):
        return Section(
            "noise",
            "Noise and averaging",
            (
                "The sensor model has no noise (its datasheet gives no noise figure, and an "
                "absent figure is a term of 0): there is no Allan deviation to show. Give the "
                "noise (--noise) or characterise a static recording (inclino characterize).",
            ),
        )
    readings = inp.test_sensor.sample(np.ascontiguousarray(a_true), gen)
    adevs = [overlapping_adev(readings[:, i], rate_hz) for i in range(3)]
    fig = MplFigure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.add_subplot()
    data: dict[str, Any] = {"rate_hz": rate_hz, "samples": n, "axes": {}}
    for name, ad, color in zip("xyz", adevs, ("tab:blue", "tab:orange", "tab:green"), strict=True):
        y = ad.adev * 1e3
        ax.errorbar(
            ad.tau_s,
            y,
            yerr=[y - ad.adev_lo * 1e3, ad.adev_hi * 1e3 - y],
            fmt="o-",
            ms=3,
            lw=1,
            color=color,
            label=f"{name} axis",
        )
        data["axes"][name] = ad.to_dict()
    sd = float(np.sqrt(np.asarray(inp.test_sensor.noise_covariance(a_true[0]))[0, 0]))
    tau = adevs[0].tau_s
    ax.plot(
        tau,
        sd * 1e3 / np.sqrt(tau * rate_hz),
        "k:",
        lw=1,
        label="white noise: sigma / sqrt(tau f_s)",
    )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("averaging time tau (s)")
    ax.set_ylabel("Allan deviation (mg)")
    ax.set_title("Allan deviation of the accelerometer at rest (simulated)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    rows = tuple(
        (name, float(ad.adev[0]) * 1e3, float(ad.tau_s[-1]), float(ad.adev[-1]) * 1e3)
        for name, ad in zip("xyz", adevs, strict=True)
    )
    return Section(
        "noise",
        "Noise and averaging",
        (
            f"A static record of {n} samples at an assumed {rate_hz:g} Hz drawn from the error "
            "model, characterised by the overlapping Allan deviation with chi-squared intervals "
            "(one sigma). The paper's model has white noise only, so the deviation falls as "
            "1/sqrt(tau) for ever; a real part levels off at its bias instability.",
        ),
        (
            Figure(
                "allan",
                "Allan deviation at rest",
                svg=figure_svg(fig, name="allan"),
                data_json=data,
                caption="Overlapping Allan deviation of each axis, with the white-noise line.",
            ),
            Table(
                "allan-summary",
                "Allan deviation: shortest and longest averaging time",
                ("axis", "ADEV at tau0 (mg)", "longest tau (s)", "ADEV at longest tau (mg)"),
                rows,
            ),
        ),
    )


def _analysis_table(name: str, title: str, analysis: Any, caption: str) -> Table:
    """Per-position rows of an :class:`inclino.experiment.ExperimentAnalysis` (deg)."""
    cols = (
        ("position", "position"),
        ("ref_pitch_deg", "ref pitch (deg)"),
        ("ref_roll_deg", "ref roll (deg)"),
        ("n", "samples"),
        ("pitch_error_mean_deg", "mean pitch err (deg)"),
        ("model_pitch_error_mean_deg", "model pitch err (deg)"),
        ("pitch_error_std_deg", "std pitch err (deg)"),
        ("model_pitch_error_std_deg", "model pitch std (deg)"),
        ("roll_error_mean_deg", "mean roll err (deg)"),
        ("model_roll_error_mean_deg", "model roll err (deg)"),
        ("roll_error_std_deg", "std roll err (deg)"),
        ("model_roll_error_std_deg", "model roll std (deg)"),
        ("consistent", "consistent"),
    )
    rows = analysis.rows()
    present = [(k, h) for k, h in cols if rows and k in rows[0]]
    return Table(
        name,
        title,
        tuple(h for _, h in present),
        tuple(tuple(r[k] for k, _ in present) for r in rows),
        caption,
    )


#: Rows read at a time from a user's recording (memory stays bounded on long files).
CHUNK_ROWS = 500_000


@dataclass
class _Scan:
    """What one pass over a recording found (private)."""

    n: int = 0
    skipped: Any = None
    unit: str = ""
    t_first: float | None = None
    t_last: float | None = None
    norm_sum: float = 0.0
    has_reference: bool = False
    source: str = ""


def _scan_recording(study: Study, path: Path, read_options: dict[str, Any]) -> _Scan:
    """One streaming pass: counts, skipped rows, duration, mean |a| (progress every second)."""
    from ..io.recording import iter_recording

    scan = _Scan()
    last = time.monotonic()
    for i, chunk in enumerate(iter_recording(path, chunk_rows=CHUNK_ROWS, **read_options)):
        if i == 0:
            scan.unit, scan.has_reference, scan.source = (
                str(chunk.unit),
                chunk.has_reference,
                chunk.source,
            )
            scan.skipped = chunk.skipped
        else:
            scan.skipped = scan.skipped.merge(chunk.skipped)
        if time.monotonic() - last > 1.0:  # at most one message a second
            last = time.monotonic()
            study.progress(f"recording: {scan.n + chunk.n} samples read")
        if chunk.n:
            scan.norm_sum += float(np.linalg.norm(chunk.accel_g(), axis=-1).sum())
            if chunk.t is not None:
                if scan.t_first is None:
                    scan.t_first = float(chunk.t[0])
                scan.t_last = float(chunk.t[-1])
        scan.n += chunk.n
    return scan


def _recording(study: Study) -> Section | None:
    inp = study.inputs
    if inp.recording is None:
        return None
    from ..experiment import analyze_recording

    study.progress(f"recording: reading {inp.recording.name}")
    read_options: dict[str, Any] = {
        "unit": inp.recording_unit,
        "accel_columns": inp.recording_columns,  # names or 1-based indices
    }
    scan = _scan_recording(study, inp.recording, read_options)
    if scan.n == 0:  # a report on no data would be a report on nothing
        why = scan.skipped.describe() if scan.skipped else "no data rows"
        raise InputError(
            f"{inp.recording.name}: no usable samples ({why}); fix the file "
            "or leave out --recording"
        )
    rows_info: list[tuple[Any, ...]] = [
        ("file", scan.source or inp.recording.name),
        ("samples used", scan.n),
        ("unit in file", scan.unit),
        ("rows skipped", scan.skipped.total),
    ]
    if scan.skipped:
        rows_info.append(("skipped, by reason", scan.skipped.describe()))
    if scan.t_first is not None and scan.t_last is not None and scan.n > 1:
        rows_info.append(("duration (s)", scan.t_last - scan.t_first))
    rows_info.append(("mean |a| (g)", scan.norm_sum / scan.n if scan.n else math.nan))
    items: list[Figure | Table] = [
        Table("recording-summary", "The recording", ("item", "value"), tuple(rows_info))
    ]
    paragraphs = [f"Recording {inp.recording.name}: {scan.n} samples."]
    highlights: tuple[tuple[str, str], ...] = ()
    if scan.has_reference and scan.n:
        study.progress("recording: error per position beside the model")
        an = analyze_recording(
            inp.recording, error=inp.test_sensor, chunk_rows=CHUNK_ROWS, **read_options
        )
        items.append(
            _analysis_table(
                "recording-positions",
                "Tilt error per position against the model",
                an,
                "Error = measured - reference, in the recording's formulas; model = the exact "
                "mean and standard deviation of the report's sensor at the reference attitude.",
            )
        )
        items += _experiment_figures_of(an, "recording")
        if an.comparison is not None:
            paragraphs.append(an.comparison.summary() + ".")
            highlights = (("your recording", an.comparison.summary()),)
        if inp.calibration is not None:
            from ..calibration import CalibrationResult

            cal = CalibrationResult.load(inp.calibration)
            study.progress(f"recording: compensating with {inp.calibration.name}")
            comp = _compensate_and_analyse(study, inp.recording, read_options, cal, "recording")
            items.append(
                _analysis_table(
                    "recording-compensated",
                    "After compensation: tilt error per position",
                    comp,
                    "The recording compensated with your calibration, against the calibration's "
                    "residual error model.",
                )
            )
            items += _experiment_figures_of(comp, "recording-compensated")
            if comp.comparison is not None:
                paragraphs.append(
                    f"Compensated with {inp.calibration.name}: {comp.comparison.summary()}."
                )
    elif scan.n:
        from ..io.recording import max_rows_in_memory, read_recording

        # the Allan deviation needs every sample: held whole, up to the stated limit
        rec = read_recording(inp.recording, **read_options, max_rows=max_rows_in_memory())
        static = _characterize_static(study, rec)
        items += static[1]
        paragraphs.append(static[0])
    return Section("recording", "Your recording", tuple(paragraphs), tuple(items), highlights)


def _rate_hz(rec: Any) -> float | None:
    """Sampling rate of a recording (:func:`inclino.io.recording.sample_rate_hz`), or None."""
    from ..errors import InputError
    from ..io.recording import sample_rate_hz

    try:
        return sample_rate_hz(rec)
    except InputError:
        return None


def _characterize_static(study: Study, rec: Any) -> tuple[str, list[Figure | Table]]:
    """Noise terms of a recording without reference angles, read as one static record."""
    from ..noise.characterize import characterize
    from ..noise.figure import adev_figure

    rate = study.inputs.recording_rate_hz or _rate_hz(rec)
    if rate is None:
        return (
            "The recording has no reference angles and no sampling rate (no t column "
            "and no sample_rate_hz metadata): give it (--rate HZ) to characterise its noise.",
            [],
        )
    study.progress(f"recording: Allan deviation and noise terms ({rec.n} samples)")
    char = characterize(rec.accel_g(), rate, temperature_c=rec.temperature_c, source=rec.source)
    rows = []
    scales = (
        ("noise_density", "noise density (µg/√Hz)"),
        ("bias_instability", "bias instability (µg)"),
        ("random_walk", "random walk (µg/√s)"),
    )
    for term, label in scales:
        for a, est in zip(char.axes, char.term(term), strict=True):
            rows.append(
                (
                    label,
                    a.axis,
                    est.value * 1e6 if est.resolved else None,
                    est.lo * 1e6,
                    est.hi * 1e6,
                    est.tau_s,
                    "resolved" if est.resolved else "cannot tell (upper bound)",
                )
            )
    fig = adev_figure(char)
    items: list[Figure | Table] = [
        Figure(
            "recording-adev",
            "Allan deviation of the recording",
            svg=figure_svg(fig, name="recording-adev"),
            data_json=char.to_dict(),
            caption="Overlapping Allan deviation of each axis with its intervals and the "
            "fitted noise terms.",
        ),
        Table(
            "recording-noise-terms",
            "Noise terms of the recording",
            ("term", "axis", "value", "low", "high", "read at tau (s)", "status"),
            tuple(rows),
            f"Intervals at {char.confidence:g} probability; 'cannot tell': the record is "
            f"too short or the term too small to resolve ({char.duration_s:.1f} s at "
            f"{rate:g} Hz).",
        ),
    ]
    return (
        "No reference angles: the recording is read as a static record and its noise "
        "characterised (white noise, bias instability, random walk).",
        items,
    )


#: The experiment figures shown for each paper protocol (the roll sweep's positions at
#: roll 0 would make a Fig. 7 too; the pitch sweep's is the paper's).
_PROTOCOL_FIGURES = {"paper-pitch": ("fig7",), "paper-roll": ("fig8", "fig9")}


#: The compensated experiment's figures: numbered after the paper's (Figs 10-12), each
#: naming the paper's figure it repeats, so that no number is shown twice.
_COMPENSATED_NUMBERS = {
    "fig7": ("Fig. 10", "Fig. 7"),
    "fig8": ("Fig. 11", "Fig. 8"),
    "fig9": ("Fig. 12", "Fig. 9"),
}


def _experiment_figures_of(
    analysis: Any,
    prefix: str,
    only: Sequence[str] | None = None,
    *,
    compensated: bool = False,
) -> list[Figure]:
    """Figs 7-9 of an analysis (those named in ``only``, default all); ``compensated``:
    renumbered Figs 10-12, titled as the compensated repeat of the paper's figure."""
    from ..experiment.figures import experiment_figures, plot_experiment_figure

    out = []
    for fd in experiment_figures(analysis):
        if only is not None and fd.name not in only:
            continue
        name = f"{prefix}-{fd.name}"
        caption = (
            "Measured mean or standard deviation of the error at each position with its "
            f"confidence interval, and the model's prediction (measured - true; pitch "
            f"{analysis.pitch_formula}, roll {analysis.roll_formula})."
        )
        if compensated:
            new, old = _COMPENSATED_NUMBERS.get(fd.name, ("", ""))
            title = fd.title.replace(old, new, 1) + " after compensation"
            fd = replace(fd, title=title)
            caption = (
                f"{old} repeated on the compensated recording: "
                + caption[0].lower()
                + caption[1:]
                + " Model: the calibration's residual error."
            )
        fig = plot_experiment_figure(fd)
        out.append(
            Figure(
                name,
                fd.title,
                svg=figure_svg(fig, name=name),
                data=fd,
                caption=caption,
            )
        )
    return out


def _noiseless(sensor: AccelErrorSource) -> bool:
    """True when the sensor model has no noise at rest (e.g. a part without a noise figure)."""
    cov = np.asarray(sensor.noise_covariance(np.array([0.0, 0.0, 1.0])), dtype=np.float64)
    return not bool(np.any(np.diag(cov.reshape(3, 3)) > 0))


_NOISELESS = (
    "The sensor model has no noise (its datasheet gives no noise figure, and an "
    "absent figure is a term of 0), so a simulated turntable experiment would be "
    "deterministic and its statistics degenerate: give the noise (--noise) to "
    "simulate it."
)


def _simulated_experiment(study: Study) -> dict[str, Any]:
    """Both paper protocols on the virtual turntable with the test sensor, analysed."""
    if "experiment" in study.cache:
        return study.cache["experiment"]  # type: ignore[no-any-return]
    from ..experiment import analyze_recording, paper_pitch, paper_roll, simulate_recording
    from ..random import spawn

    inp = study.inputs
    out: dict[str, Any] = {}
    gens = spawn(inp.rng, 3)[1:]
    for proto, gen in zip(
        (paper_pitch(samples=inp.experiment_samples), paper_roll(samples=inp.experiment_samples)),
        gens,
        strict=True,
    ):
        study.progress(
            f"experiment: {proto.name} on the virtual turntable "
            f"({len(proto)} positions x {inp.experiment_samples} samples)"
        )
        path = study.work_dir / f"{proto.name}.parquet"
        run = simulate_recording(
            proto,
            inp.test_sensor,
            path,
            rng=gen,
            metadata={"sensor": inp.sensor_label or inp.error_label},
        )
        study.progress(f"experiment: analysing {path.name}")
        out[proto.name] = (run, analyze_recording(path, error=inp.test_sensor))
    study.cache["experiment"] = out
    return out


def _experiment(study: Study) -> Section:
    if _noiseless(study.inputs.test_sensor):
        return Section(
            "experiment", "The turntable experiment (Figs 7-9), simulated", (_NOISELESS,)
        )
    runs = _simulated_experiment(study)
    items: list[Figure | Table] = []
    paragraphs = [
        "The paper's turntable experiment (Section 4) on a virtual turntable: the pitch "
        "sweep from -80 to 80 deg in 10 deg steps at roll 0, and the roll sweeps from 0 to "
        "360 deg in 10 deg steps at pitch 0, 10, 20, 40 and 60 deg, each position held for "
        f"{study.inputs.experiment_samples} samples of the sensor "
        f"({study.inputs.sensor_label or study.inputs.error_label}). Each recording is "
        "analysed as a real one would be: the error at each position with its confidence "
        "interval, beside the model's prediction, with tests of consistency.",
    ]
    an0 = next(iter(runs.values()))[1]
    paragraphs.append(
        f"Angles from the recordings: pitch by {an0.pitch_formula}"
        + (
            " (atan2(-a_x, sqrt(a_y^2 + a_z^2)), not the paper's asin)"
            if an0.pitch_formula == "atan2"
            else ""
        )
        + f", roll by {an0.roll_formula} (atan2(a_y, a_z): the 0-360 deg sweep needs it); "
        "every error measured - true, the model the exact one for the same formulas."
    )
    summary_rows = []
    for name, (run, an) in runs.items():
        c = an.comparison
        summary_rows.append(
            (
                name,
                len(an.stats),
                int(run.rows),
                c.n_consistent if c is not None else None,
                c.chi2_pitch_p if c is not None else None,
                c.chi2_roll_p if c is not None else None,
            )
        )
        if c is not None:
            paragraphs.append(f"{name}: {c.summary()}.")
    items.append(
        Table(
            "experiment-summary",
            "Experiment against the model",
            (
                "protocol",
                "positions",
                "samples",
                "positions consistent",
                "p (pitch means)",
                "p (roll means)",
            ),
            tuple(summary_rows),
            "A position is consistent when its mean and standard deviation of pitch and roll "
            "error all pass at alpha = 0.05 against the exact model; p: chi-squared test of "
            "the sum of z^2 of the means over the positions.",
        )
    )
    items.append(
        _analysis_table(
            "experiment-pitch",
            "Pitch sweep: error per position",
            runs["paper-pitch"][1],
            "The roll sweep's 185 positions are in the data of its figures.",
        )
    )
    for name, (_run, an) in runs.items():
        items += _experiment_figures_of(an, name, _PROTOCOL_FIGURES.get(name))
    c = runs["paper-pitch"][1].comparison
    highlights = (("virtual experiment (pitch sweep)", c.summary()),) if c is not None else ()
    return Section(
        "experiment",
        "The turntable experiment (Figs 7-9), simulated",
        tuple(paragraphs),
        tuple(items),
        highlights,
    )


def _injected(sensor: AccelErrorSource) -> dict[str, float]:
    """The sensor's own bias, scale and misalignment (a SensorModel's), by fit name."""
    out: dict[str, float] = {}
    for i, ax in enumerate("xyz"):
        b = getattr(sensor, "bias_g", None)
        sc = getattr(sensor, "scale_error", None)
        if b is not None:
            out[f"bias_{ax}"] = float(np.asarray(b)[i])
        if sc is not None:
            out[f"scale_{ax}"] = float(np.asarray(sc)[i])
    m = getattr(sensor, "misalignment", None)
    if m is not None:
        m = np.asarray(m)
        for i, a in enumerate("xyz"):
            for j, b in enumerate("xyz"):
                if i != j:
                    out[f"mis_{a}{b}"] = float(m[i, j])
    return out


def _fit(study: Study) -> Section | None:
    from ..experiment.fit import fit_experiment

    if _noiseless(study.inputs.test_sensor):
        return None
    runs = _simulated_experiment(study)
    fits = {}
    for name, (_run, an) in runs.items():
        study.progress(f"fit: sensor parameters from {name}")
        fits[name] = fit_experiment(an.stats).to_dict()
    injected = _injected(study.inputs.test_sensor)
    names = list(next(iter(fits.values()))["parameters"])
    rows = []
    for k in names:
        row: list[Any] = [k, injected.get(k)]
        for d in fits.values():
            p = d["parameters"][k]
            row += [p["value"], p["std_error"], p["status"]]
        rows.append(tuple(row))
    cols = ["parameter", "injected"]
    for n in fits:
        cols += [f"{n}: fitted", f"{n}: std error", f"{n}: status"]
    qual = tuple(
        (n, d["reduced_chi2"], d["table_accuracy_deg"], ", ".join(d["not_identifiable"]) or "none")
        for n, d in fits.items()
    )
    return Section(
        "fit",
        "What the experiment can tell: the sensor's parameters fitted",
        (
            "The paper's experiment saw errors larger than its simulation and could not say "
            "why. Fitting the sensor's bias, scale error and misalignment (and the table's "
            "zero offsets) to the per-position readings can, where the protocol makes them "
            "visible: the pitch sweep at roll 0 cannot see a y bias, for example. Parameters "
            "that a protocol cannot identify are named and fixed, not guessed.",
        ),
        (
            Table(
                "fit-parameters",
                "Fitted parameters against the injected ones",
                tuple(cols),
                tuple(rows),
                "Bias in g_n, scale error and misalignment dimensionless, table offsets in "
                "deg; 'injected' is the simulated sensor's own value (blank when unknown).",
            ),
            Table(
                "fit-quality",
                "Fit quality and identifiability",
                (
                    "protocol",
                    "reduced chi^2",
                    "table accuracy explaining it (deg)",
                    "not identifiable",
                ),
                qual,
            ),
        ),
        tuple(
            (
                f"fit ({n})",
                f"reduced chi^2 {d['reduced_chi2']:.2f}; not identifiable: "
                f"{', '.join(d['not_identifiable']) or 'none'}",
            )
            for n, d in fits.items()
        ),
    )


def _compensate_and_analyse(
    study: Study, path: Path, read_options: dict[str, Any], cal: Any, name: str
) -> Any:
    """Compensate a recording with a calibration chunk by chunk, write it, and analyse it
    against the calibration's residual error model (the sensor's noise carried through M)."""
    from dataclasses import replace

    from ..calibration import residual_error_model
    from ..experiment import analyze_recording
    from ..io.recording import RecordingWriter, iter_recording

    noise_sd = np.sqrt(
        np.diag(np.asarray(study.inputs.test_sensor.noise_covariance(np.array([0.0, 0.0, 1.0]))))
    )
    residual = residual_error_model(cal, noise_std_g=np.abs(np.diag(cal.matrix)) * noise_sd)
    out = study.work_dir / f"{name}-compensated.parquet"
    writer: Any = None
    try:
        for chunk in iter_recording(path, chunk_rows=CHUNK_ROWS, **read_options):
            comp = replace(chunk, accel=cal.apply_recording(chunk), unit=cal.unit_out)
            cols = comp.columns()
            if writer is None:
                meta = {
                    k: v
                    for k, v in chunk.metadata.items()
                    if k
                    not in (
                        "unit",
                        "format_version",
                        "counts_per_g",
                        "zero_g_counts",
                        "gravity_mps2",
                    )
                }
                writer = RecordingWriter(out, columns=tuple(cols), unit=cal.unit_out, metadata=meta)
                writer.open()
            writer.write(cols)
    finally:
        if writer is not None:
            writer.close()
    return analyze_recording(out, error=residual, chunk_rows=CHUNK_ROWS)


def _experiment_calibration(study: Study) -> Section | None:
    from matplotlib.figure import Figure as MplFigure

    from ..calibration import calibrate_turntable
    from ..io.recording import read_recording

    if _noiseless(study.inputs.test_sensor):
        return None
    runs = _simulated_experiment(study)
    study.progress("calibration: turntable least squares on both sweeps")
    recs = {n: read_recording(run.path) for n, (run, _an) in runs.items()}
    acc = np.concatenate([r.accel_g() for r in recs.values()])
    ref_p = np.deg2rad(np.concatenate([np.asarray(r.ref_pitch_deg) for r in recs.values()]))
    ref_r = np.deg2rad(np.concatenate([np.asarray(r.ref_roll_deg) for r in recs.values()]))
    cal = calibrate_turntable(acc, ref_p, ref_r, unit="g")
    cal_path = study.work_dir / "calibration.json"
    cal.save(cal_path)
    after: dict[str, Any] = {}
    for n in recs:
        study.progress(f"calibration: compensating and analysing {n}")
        after[n] = _compensate_and_analyse(study, runs[n][0].path, {}, cal, n)
    std = cal.parameter_std
    b_sd = np.asarray(std.get("bias", np.full(3, np.nan)))
    m_sd = np.asarray(std.get("matrix", np.full((3, 3), np.nan))).reshape(3, 3)
    rows = tuple(
        (
            f"row {i + 1}",
            *map(float, cal.matrix[i]),
            *map(float, m_sd[i]),
            float(cal.bias[i]),
            float(b_sd[i]),
        )
        for i in range(3)
    )
    items: list[Figure | Table] = [
        Table(
            "calibration-result",
            "Turntable calibration: a_cal = M (a_raw - b)",
            (
                "",
                "M[:,1]",
                "M[:,2]",
                "M[:,3]",
                "sd M[:,1]",
                "sd M[:,2]",
                "sd M[:,3]",
                "b (g)",
                "sd b (g)",
            ),
            rows,
            f"Linear least squares of all 12 parameters over {cal.n_intervals} positions "
            f"({cal.n_samples} samples); residual RMS {cal.residual_rms:.3g} g. "
            "The calibration JSON is written beside the recordings.",
        )
    ]
    # before / after: the largest |mean error| per protocol and curve
    brow = []
    for n, (_run, an) in runs.items():
        for curve in ("pitch", "roll"):
            b = np.nanmax(np.abs(getattr(an.stats, f"{curve}_error_mean")))
            a = np.nanmax(np.abs(getattr(after[n].stats, f"{curve}_error_mean")))
            brow.append((n, curve, math.degrees(b), math.degrees(a)))
    items.append(
        Table(
            "compensation",
            "Largest mean tilt error before and after compensation",
            ("protocol", "angle", "before (deg)", "after (deg)"),
            tuple(brow),
        )
    )
    # figure: pitch-sweep mean pitch error before and after
    fig = MplFigure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    an_b, an_a = runs["paper-pitch"][1], after["paper-pitch"]
    x = np.rad2deg(an_b.stats.ref_pitch_rad)
    for an, label, color in ((an_b, "raw", "tab:red"), (an_a, "compensated", "tab:blue")):
        y = np.rad2deg(an.stats.pitch_error_mean)
        ci = np.rad2deg(an.stats.pitch_mean_ci)
        ax.errorbar(
            x,
            y,
            yerr=[y - ci[:, 0], ci[:, 1] - y],
            fmt="o-",
            ms=3,
            lw=1,
            color=color,
            label=f"{label} (CI)",
        )
        if an.comparison is not None:
            ax.plot(
                x,
                np.rad2deg(an.comparison.predicted.pitch_mean),
                "--",
                color=color,
                lw=1,
                label=f"{label}: model",
            )
    ax.axhline(0.0, color="black", lw=0.6)
    ax.set_xlabel("pitch (deg)")
    ax.set_ylabel("mean pitch error (deg)")
    ax.set_title("Pitch sweep before and after compensation", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    data = {
        "pitch_deg": x.tolist(),
        "raw_mean_deg": np.rad2deg(an_b.stats.pitch_error_mean).tolist(),
        "compensated_mean_deg": np.rad2deg(an_a.stats.pitch_error_mean).tolist(),
    }
    items.append(
        Figure(
            "compensated-pitch",
            "Pitch sweep before and after compensation",
            svg=figure_svg(fig, name="compensated-pitch"),
            data_json=data,
            caption="Mean pitch error (measured - true) with its confidence "
            "interval; dashed: the model (raw: the sensor; compensated: "
            "the calibration's residual error model).",
        )
    )
    for n, an in after.items():
        items += _experiment_figures_of(
            an, f"{n}-compensated", _PROTOCOL_FIGURES.get(n), compensated=True
        )
    worst_b = max(r[2] for r in brow)
    worst_a = max(r[3] for r in brow)
    paragraphs = (
        "The paper names error compensation as a use and does none. Here the two sweeps "
        "calibrate the sensor (turntable method: known orientations, all 12 parameters of "
        "M and b with their covariance), the recordings are compensated, and analysed again "
        "against the calibration's residual error model.",
    )
    return Section(
        "calibration-demo",
        "Calibration and compensation",
        paragraphs,
        tuple(items),
        (
            (
                "compensation",
                f"largest mean tilt error {worst_b:.3f} deg raw, {worst_a:.3f} deg compensated",
            ),
        ),
    )


def _calibration(study: Study) -> Section | None:
    inp = study.inputs
    if inp.calibration is None:
        return None
    from ..calibration.result import CalibrationResult

    cal = CalibrationResult.load(inp.calibration)
    d = cal.to_dict()
    rows = tuple((k, str(v)) for k, v in d.items() if not isinstance(v, (dict, list)))
    mat = np.asarray(d["matrix"], dtype=np.float64)
    bias = np.asarray(d["bias"], dtype=np.float64)
    mrows = tuple((f"row {i + 1}", *map(float, mat[i]), float(bias[i])) for i in range(3))
    return Section(
        "calibration",
        "Your calibration",
        (f"Calibration {inp.calibration.name}: a_cal = M (a_raw - b).",),
        (
            Table("calibration-summary", "Calibration: fields", ("field", "value"), rows),
            Table(
                "calibration-matrix",
                "Calibration: matrix M and bias b",
                ("", "M[:,1]", "M[:,2]", "M[:,3]", f"b ({d.get('unit_in')})"),
                mrows,
            ),
        ),
    )


#: The paper's own predicted worst error for its sensor (roll at 60 deg pitch, Eq. 8), deg.
PAPER_ACCURACY_DEG = 1.9447
PAPER_PART = "ADXL325"


def _candidate_row(label: str, c: Any) -> tuple[Any, ...]:
    return (
        label,
        c.part,
        c.verdict,
        math.degrees(c.pitch_error_rad),
        math.degrees(c.roll_error_rad),
        c.dominant_term,
        ", ".join(c.missing) or "none",
    )


@dataclass(frozen=True)
class _Setting:
    """One setting the selection is answered for: how it is named in a sentence, and
    the options of :func:`~inclino.design.selection.select_parts`."""

    key: str
    column: str
    text: str
    hot: bool
    averaging_s: float | None
    plan: Any


def _err_text(c: Any) -> str:
    """A candidate's error for a sentence: the larger of pitch and roll, deg."""
    e = math.degrees(c.error_rad)
    return "more than 90 deg (no small angle)" if e > 90 else f"{e:.3f} deg"


def _cell(c: Any) -> str:
    e = math.degrees(c.error_rad)
    return f"{c.verdict} {'> 90' if e > 90 else f'{e:.3f}'}"


def _names(cands: Sequence[Any], limit: int = 6) -> str:
    shown = [f"{c.part} ({_err_text(c)})" for c in cands[:limit]]
    more = len(cands) - limit
    return ", ".join(shown) + (f" and {more} more" if more > 0 else "")


_NUMBER_WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine")


def _count(n: int) -> str:
    return _NUMBER_WORDS[n] if n < len(_NUMBER_WORDS) else str(n)


def _selection_study(study: Study) -> dict[str, Any]:
    """The catalog against the target in each setting (computed once, shared by the
    selection section and the part's own section)."""
    if "selection" in study.cache:
        return study.cache["selection"]  # type: ignore[no-any-return]
    from ..design.budget import Envelope
    from ..design.selection import DEFAULT_TEMPERATURE_RESIDUAL, CalibrationPlan, select_parts
    from ..sensor.catalog import load_catalog

    inp = study.inputs
    cat = load_catalog()
    lo, hi = inp.temperature_c
    avg = inp.averaging_s
    trange = f"{lo:g}..{hi:g} degC"
    six = CalibrationPlan()
    six_t = CalibrationPlan(temperature_c=(lo, hi))
    turn_t = CalibrationPlan(method="turntable", temperature_c=(lo, hi))
    frac = f"{DEFAULT_TEMPERATURE_RESIDUAL:.0%}"
    cal_how = (
        f"six-position, {six.dwell_s:g} s per position, references to "
        f"{math.degrees(six.reference_accuracy_rad):g} deg"
    )
    settings = (
        _Setting(
            "raw",
            "raw, 25 degC",
            "raw: at 25 degC, one sample at 50 Hz, uncalibrated",
            False,
            None,
            None,
        ),
        _Setting(
            "cal25",
            f"calibrated, {avg:g} s, 25 degC",
            f"calibrated ({cal_how}) and averaged for {avg:g} s, at 25 degC",
            False,
            avg,
            six,
        ),
        _Setting(
            "cal25-hot",
            f"calibrated at 25 degC, {avg:g} s, {trange}",
            f"over {trange}, with that calibration made at 25 degC only (the datasheet's "
            f"whole bias and scale drift left) and averaged for {avg:g} s",
            True,
            avg,
            six,
        ),
        _Setting(
            "calT",
            f"calibrated over {trange}, {avg:g} s",
            f"over {trange}, calibrated over {trange} (the six-position calibration repeated "
            f"across the range, a linear temperature model leaving {frac} of the datasheet's "
            f"drift, assumed) and averaged for {avg:g} s",
            True,
            avg,
            six_t,
        ),
        _Setting(
            "turnT",
            f"turntable-calibrated over {trange}, {avg:g} s",
            f"over {trange}, with the paper's turntable calibration (202 positions) repeated "
            f"over {trange} instead (the same {frac} of the drift left) and averaged for "
            f"{avg:g} s",
            True,
            avg,
            turn_t,
        ),
    )
    env = Envelope(math.radians(inp.pitch_range_deg))
    env_hot = Envelope(
        math.radians(inp.pitch_range_deg), temperature_min_c=lo, temperature_max_c=hi
    )
    target = math.radians(inp.target_deg)
    parts = list(cat.values())
    if inp.part is not None and all(p.name != cat.get(inp.part).name for p in parts):
        parts.append(cat.get(inp.part))
    results: dict[str, list[Any]] = {}
    floor: dict[str, float] = {}
    complete: set[str] = set()
    for st in settings:
        study.progress(f"selection: every catalog part, {st.column}")
        todo = parts
        if st.hot:
            # A part whose error at 25 degC, less its calibration row, already exceeds the
            # target fails every hotter setting too (drift only adds; the rest is the
            # same): a bound, kept for the table, instead of its budget.
            # The five lowest bounds are kept whatever they are, so that the closest part
            # of each setting is computed, not bounded.
            low = sorted(v for k, v in floor.items() if k in complete)[:5]
            keep = low[-1] if low else 0.0
            todo = [p for p in parts if floor.get(p.name, 0.0) <= max(target, keep)]
        results[st.key] = select_parts(
            todo,
            env_hot if st.hot else env,
            target,
            averaging_s=st.averaging_s,
            calibration=st.plan,
            compare_raw=False,
        )
        if st.key in ("cal25", "calT"):
            # calT's bound holds for turnT too: the same drift, another calibration row.
            for c in results[st.key]:
                if c.complete:
                    complete.add(c.part)
                row = next((t for t in c.budget.terms if t.name == "calibration"), None)
                cal = 0.0 if row is None else max(row.pitch_rad, row.roll_rad)
                floor[c.part] = c.error_rad - cal
    # What it takes: the largest drift fraction at which the best part of the last
    # setting (every figure known) meets the target.
    need: tuple[str, float] | None = None
    best = next((c for c in results["turnT"] if c.complete), None)
    if best is not None and best.meets is not True:
        part = cat.get(best.part)

        def meets(f: float) -> bool:
            plan = CalibrationPlan(
                method="turntable", temperature_c=(lo, hi), temperature_residual=f
            )
            c = select_parts(
                [part], env_hot, target, averaging_s=avg, calibration=plan, compare_raw=False
            )[0]
            return c.meets is True

        if meets(0.0):
            a, b = 0.0, DEFAULT_TEMPERATURE_RESIDUAL
            for _ in range(8):
                mid = 0.5 * (a + b)
                a, b = (mid, b) if meets(mid) else (a, mid)
            need = (best.part, a)
        else:
            need = (best.part, -1.0)
    out = {
        "settings": settings,
        "results": results,
        "need": need,
        "trange": trange,
        "envelopes": (env, env_hot),
        "target": target,
        "floor": floor,
    }
    study.cache["selection"] = out
    return out


def _short_missing(c: Any) -> str:
    """A candidate's missing figures by their short names (noise, offset_tc, ...)."""
    from ..sensor.catalog import BUDGET_FIGURES

    short = {keys[0]: term for term, keys in BUDGET_FIGURES.items()}
    return ", ".join(short.get(m, m) for m in c.missing)


def _outcome(ranked: Sequence[Any]) -> str:
    """'four do: A (x deg), ...' or 'none (best X, y deg, dominant z)'."""
    meet = [c for c in ranked if c.meets is True]
    if meet:
        return f"{_count(len(meet))} {'does' if len(meet) == 1 else 'do'}: {_names(meet)}"
    best = next((c for c in ranked if c.complete), None)
    if best is None:
        return "none"
    return f"none (best {best.part}, {_err_text(best)}, mostly {_plain(best.dominant_term)})"


#: Budget terms in plain words, for sentences.
_PLAIN_TERMS = {
    "bias": "bias",
    "bias_tc": "bias drift",
    "scale": "scale error",
    "scale_tc": "scale drift",
    "misalignment": "misalignment",
    "nonlinearity": "nonlinearity",
    "quantization": "quantisation",
    "noise": "noise",
    "calibration": "the calibration's own uncertainty",
}


def _plain(term: str) -> str:
    return _PLAIN_TERMS.get(term, term)


def _selection_lead(study: Study, sel: dict[str, Any]) -> tuple[str, ...]:
    """The answer of the selection in plain sentences, each with its setting: first the
    question's own (the target over the temperature range), then how it gets there."""
    inp = study.inputs
    res = sel["results"]
    st = {x.key: x for x in sel["settings"]}
    tr = sel["trange"]
    goal = f"{inp.target_deg:g} deg over ±{inp.pitch_range_deg:g} deg pitch (every roll)"
    avg = f"averaged for {inp.averaging_s:g} s"
    out = []
    hot = [c for k in ("calT", "turnT") for c in res[k] if c.meets is True]
    if hot:
        key = "calT" if any(c.meets is True for c in res["calT"]) else "turnT"
        out.append(f"{goal} and {tr}: {st[key].text}, " + _outcome(res[key]) + ".")
    else:
        best = next((c for c in res["turnT"] if c.complete), None)
        text = f"{goal} and {tr}: no part meets it as modelled here"
        if best is not None:
            text += (
                f"; the closest is {best.part}, {_err_text(best)} with the paper's turntable "
                f"calibration repeated over {tr} and {avg}"
            )
        need = sel["need"]
        if need is not None and need[1] >= 0:
            text += (
                f", and it meets {inp.target_deg:g} deg if its temperature model leaves at most "
                f"{need[1]:.0%} of the datasheet's drift ({_pct_assumed()} assumed here; "
                "measure it: inclino calibrate --temperature-degree)"
            )
        elif need is not None:
            text += "; not even a perfect temperature model would bring it within the target"
        out.append(text + ".")
    out.append(f"Raw (25 degC, one sample at 50 Hz, uncalibrated): {_outcome(res['raw'])}.")
    out.append(
        f"Calibrated ({st['cal25'].text.split('(', 1)[1].split(')', 1)[0]}) and {avg}, at "
        f"25 degC: {_outcome(res['cal25'])}."
    )
    out.append(
        f"Over {tr} with that calibration made at 25 degC only (the datasheet's whole drift "
        f"left): {_outcome(res['cal25-hot'])}. Calibrated over {tr} (six-position "
        f"repeated across the range, a linear temperature model leaving {_pct_assumed()} of "
        f"the drift, assumed), {avg}: {_outcome(res['calT'])}; with the turntable "
        f"calibration instead: {_outcome(res['turnT'])}."
    )
    unknown = [c for c in res["raw"] if c.meets is None]
    if unknown:
        out.append(
            f"{_count(len(unknown)).capitalize()} of the {len(res['raw'])} parts cannot be "
            "told: their datasheets lack a figure the budget needs (e.g. "
            f"{unknown[0].part}: {_short_missing(unknown[0])}); they rank last."
        )
    out.append(
        "Errors above are worst cases at 3 sigma, every datasheet term at its worst sign, "
        "atan2 pitch. Elsewhere every angle error is measured - true, except Figs 3 and 5, "
        "drawn in the paper's sign (true - measured) and labelled so."
    )
    return tuple(out)


def _pct_assumed() -> str:
    from ..design.selection import DEFAULT_TEMPERATURE_RESIDUAL

    return f"{DEFAULT_TEMPERATURE_RESIDUAL:.0%}"


def _selection(study: Study) -> Section:
    from ..design.budget import Envelope, plot_budget
    from ..design.selection import CalibrationPlan, requirements, select_parts
    from ..sensor.catalog import load_catalog

    inp = study.inputs
    cat = load_catalog()
    env = Envelope(math.radians(inp.pitch_range_deg))
    target = math.radians(inp.target_deg)
    study.progress(f"selection: the paper's question for the {PAPER_PART}")
    paper_env = Envelope(math.radians(60.0))
    paper_acc = math.radians(PAPER_ACCURACY_DEG)
    adxl = cat.get(PAPER_PART)
    raw = select_parts([adxl], paper_env, paper_acc, pitch_formula="asin")[0]
    plan = CalibrationPlan()  # six-position, as `inclino select --calibrated`
    cal = select_parts([adxl], paper_env, paper_acc, pitch_formula="asin", calibration=plan)[0]
    rows = [
        _candidate_row(f"paper's setting: ±60 deg, {PAPER_ACCURACY_DEG} deg, asin", raw),
        _candidate_row("the same, calibrated (six-position, at 25 degC)", cal),
    ]
    sel = _selection_study(study)
    items: list[Figure | Table] = [
        Table(
            "selection-paper",
            f"The paper's question: its {PAPER_PART} against its own predicted error",
            (
                "question",
                "part",
                "verdict",
                "pitch error (deg)",
                "roll error (deg)",
                "dominant term",
                "figures missing",
            ),
            tuple(rows),
            "Worst case over the envelope at 3 sigma (every term at its worst sign and attitude), "
            "25 degC, one sample at 50 Hz. 'cannot tell': within the target on the figures "
            "known, but some are missing.",
        )
    ]
    study.progress("selection: error budget figure")
    budget = raw.budget
    import matplotlib.pyplot as plt

    fig = plot_budget(budget, stacked=True)
    try:
        svg = figure_svg(fig, name="budget-paper")
    finally:
        plt.close(fig)
    items.append(
        Figure(
            "budget-paper",
            f"Error budget of the {PAPER_PART} in the paper's setting",
            svg=svg,
            data_json=budget.to_dict(),
            caption="Each term's largest contribution over ±60 deg pitch and "
            "every roll (bars), and each term and both totals against "
            "pitch at its worst roll; asin pitch, 25 degC, one sample.",
        )
    )
    settings, res = sel["settings"], sel["results"]
    by_setting = {st.key: {c.part: c for c in res[st.key]} for st in settings}
    done = {c.part for c in res["calT"]}
    pruned = sorted(
        (c for c in res["cal25"] if c.part not in done), key=lambda c: sel["floor"][c.part]
    )
    told = [c for c in res["calT"] if c.meets is not None]
    ranking = told + pruned + [c for c in res["calT"] if c.meets is None]
    rank_rows = []
    for i, c in enumerate(ranking, 1):
        rank_rows.append(
            (
                i,
                c.part,
                *(
                    _cell(by_setting[st.key][c.part])
                    if c.part in by_setting[st.key]
                    else f"fails > {math.degrees(sel['floor'][c.part]):.3f}"
                    for st in settings
                ),
                c.dominant_term,
                ", ".join(c.missing) or "-",
            )
        )
    items.append(
        Table(
            "selection-ranking",
            f"Every catalog part against {inp.target_deg:g} deg over "
            f"±{inp.pitch_range_deg:g} deg pitch, in each setting",
            (
                "rank",
                "part",
                *(st.column for st in settings),
                f"dominant ({settings[3].column})",
                "figures missing (counted as 0)",
            ),
            tuple(rank_rows),
            "Verdict and worst-case error (deg, the larger of pitch and roll) at 3 sigma, "
            "atan2 pitch, every roll; ranked in the setting "
            f"'{settings[3].column}': parts that meet, then those that fail, then those "
            "that cannot be told; 'fails > x': its error at 25 degC less its calibration "
            "already exceeds the target, so it fails over the range too (x: that bound, "
            "its budget not taken). Settings: "
            + "; ".join(f"{st.column}: {st.text}" for st in settings)
            + ". The calibration's own uncertainty is predicted from each part's noise "
            "(`inclino select --calibrated --averaging 1 --calibration-temperature MIN:MAX`).",
        )
    )
    study.progress("selection: requirements for the target")
    req = requirements(env, target).to_dict()
    sh = req["shared"]
    items.append(
        Table(
            "requirements",
            f"What a part must meet for {inp.target_deg:g} deg over ±{inp.pitch_range_deg:g} deg",
            ("term", "alone", "all four together"),
            (
                ("bias (mg)", req["bias_g"] * 1e3, sh["bias_g"] * 1e3),
                ("noise, 1 sd of a reading (mg)", req["noise_g"] * 1e3, sh["noise_g"] * 1e3),
                ("scale error (%)", req["scale_error"] * 100, sh["scale_error"] * 100),
                (
                    "misalignment (deg)",
                    req["misalignment_deg"],
                    math.degrees(sh["misalignment_rad"]),
                ),
            ),
            "Each term alone at the limit of the target, and each with an equal share when all "
            "four are present; 25 degC, worst case at 3 sigma, atan2 pitch.",
        )
    )
    n_meet = {st.key: sum(c.meets is True for c in res[st.key]) for st in settings}
    n_tell = sum(c.meets is None for c in res["raw"])
    return Section(
        "selection",
        "Sensor selection",
        (
            "The paper says its model lays a foundation for sensor selection and does none. "
            "Each catalog part becomes a sensor model from its datasheet figures, gets an error "
            "budget over the attitude envelope, and is ranked. A figure the datasheet lacks is "
            "a term of 0, never a guess, so such a part gets 'cannot tell' rather than a yes, "
            "and ranks after every part with a verdict.",
            f"The paper's question: its {PAPER_PART} {raw.verdict} the paper's own predicted "
            f"error ({PAPER_ACCURACY_DEG} deg) once the datasheet's terms are in (dominant: "
            f"{raw.dominant_term}); calibrated it {cal.verdict}.",
        ),
        tuple(items),
        (
            (
                f"selection: {PAPER_PART}, paper's setting",
                f"{raw.verdict} (dominant "
                f"{raw.dominant_term}); calibrated: {cal.verdict} (dominant {cal.dominant_term})",
            ),
            (
                f"selection: {inp.target_deg:g} deg over ±{inp.pitch_range_deg:g} deg",
                "; ".join(f"{st.column}: {n_meet[st.key]} meet" for st in settings)
                + f"; {n_tell} of {len(res['raw'])} cannot tell",
            ),
        ),
        _selection_lead(study, sel),
    )


def _your_part(study: Study) -> Section | None:
    """The user's part (``--part``) against the target in every setting, with its budget in
    the setting of the question (calibrated over the temperature range, averaged)."""
    inp = study.inputs
    if inp.part is None:
        return None
    from ..design.budget import plot_budget
    from ..sensor.catalog import load_catalog

    name = load_catalog().get(inp.part).name
    sel = _selection_study(study)
    settings = sel["settings"]
    from ..design.selection import select_parts

    env, env_hot = sel["envelopes"]
    part = load_catalog().get(inp.part)
    mine = {
        st.key: select_parts(
            [part],
            env_hot if st.hot else env,
            sel["target"],
            averaging_s=st.averaging_s,
            calibration=st.plan,
        )[0]
        for st in settings
    }
    whose = "The paper's part" if name == PAPER_PART else "Your part"
    rows = tuple(
        (
            st.column,
            mine[st.key].verdict,
            math.degrees(mine[st.key].pitch_error_rad),
            math.degrees(mine[st.key].roll_error_rad),
            mine[st.key].dominant_term,
            ", ".join(mine[st.key].missing) or "none",
            mine[st.key].note or "",
        )
        for st in settings
    )
    key = "calT"
    c = mine[key]
    import matplotlib.pyplot as plt

    fig = plot_budget(c.budget, stacked=True)
    try:
        svg = figure_svg(fig, name="budget-part")
    finally:
        plt.close(fig)
    clauses = "; ".join(
        f"{st.column}: {mine[st.key].verdict} ({_err_text(mine[st.key])})"
        for st in settings
        if st.key in ("raw", "cal25", "calT")
    )
    lead = (
        f"{whose}, {name}, against {inp.target_deg:g} deg: {clauses}"
        + (f"; its datasheet lacks {_short_missing(c)}" if c.missing else "")
        + " (its own section below).",
    )
    return Section(
        "your-part",
        f"{whose}: {name} against {inp.target_deg:g} deg",
        (
            f"{name} in every setting of the selection, and its error budget in the setting "
            f"'{settings[3].column}'.",
        ),
        (
            Table(
                "part-settings",
                f"{name} against {inp.target_deg:g} deg over ±{inp.pitch_range_deg:g} deg",
                (
                    "setting",
                    "verdict",
                    "pitch error (deg)",
                    "roll error (deg)",
                    "dominant term",
                    "figures missing",
                    "note",
                ),
                rows,
                "Worst case at 3 sigma, atan2 pitch, every roll. Settings: "
                + "; ".join(f"{st.column}: {st.text}" for st in settings)
                + ".",
            ),
            Figure(
                "budget-part",
                f"Error budget of the {name}: {settings[3].column}",
                svg=svg,
                data_json=c.budget.to_dict(),
                caption=f"Each term's largest contribution over ±{inp.pitch_range_deg:g} deg "
                f"pitch, every roll and {sel['trange']} (bars), and each term and both totals "
                "against pitch at its worst roll.",
            ),
        ),
        (),
        lead,
    )


#: The sections of a study report, in order.
SECTION_BUILDERS: tuple[SectionBuilder, ...] = (
    SectionBuilder("sensor", "The sensor", _sensor),
    # the user's own data first (and so a bad file fails before the long steps)
    SectionBuilder("recording", "Your recording", _recording),
    SectionBuilder("calibration", "Your calibration", _calibration),
    SectionBuilder("error-model", "The paper's simulation (Figs 3-6)", _paper_figures),
    SectionBuilder("noise", "Noise and averaging", _noise),
    SectionBuilder("experiment", "The turntable experiment (Figs 7-9)", _experiment),
    SectionBuilder("fit", "The sensor's parameters fitted to the experiment", _fit),
    SectionBuilder("calibration-demo", "Calibration and compensation", _experiment_calibration),
    SectionBuilder("selection", "Sensor selection", _selection),
    SectionBuilder("your-part", "Your part", _your_part),
)


def build_sections(
    inputs: StudyInputs, builders: Sequence[SectionBuilder] = SECTION_BUILDERS
) -> list[Section]:
    """Run the builders in order.

    Returns
    -------
    list of Section
        The sections made (a builder whose inputs are absent makes none).

    Raises
    ------
    Exception
        Whatever a section raises: no error is hidden.
    """
    if inputs.work_dir is not None:
        inputs.work_dir.mkdir(parents=True, exist_ok=True)
        return _run(Study(inputs, inputs.work_dir), builders)
    with tempfile.TemporaryDirectory(prefix="inclino-report-") as tmp:
        return _run(Study(inputs, Path(tmp)), builders)


def _run(study: Study, builders: Sequence[SectionBuilder]) -> list[Section]:
    sections: list[Section] = []
    for b in builders:
        sec = b.build(study)
        if sec is not None:
            sections.append(sec)
    return sections
