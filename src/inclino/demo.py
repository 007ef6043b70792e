"""The demo: the paper's whole study on the embedded default, as one HTML report.

:func:`run_demo` calls the public API of each part of inclino in order (error model and
the paper's Figs 3-6 with exact and Monte Carlo, noise, sensor model, selection, turntable
experiment, calibration) and writes ``report.html`` with the data behind every figure and
table. A section that fails raises.

Default: the paper's part, ADXL325, from the catalog with the paper's settings: the
accelerometer error N(0.012 g_n, (0.001 g_n)^2) on each axis of its Section 3 for Figs 3-6;
for the virtual turntable experiment, the catalog's ADXL325 model (its range, sensitivity
and sensitivity tolerance) with the paper's bias and noise and a 16-bit A/D converter (the
paper's output noise of ±250 µg_n is about one LSB of a 16-bit converter at 174 mV/g and
3 V; the catalog model's default 12-bit converter has a 4.2 mg LSB, coarser than the
paper's noise).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .random import RngLike
from .report import ReportFiles, StudyInputs, build_study_report, write_report
from .sensor.error_source import PAPER_BIAS_G, PAPER_NOISE_G, AccelErrorSource, GaussianAccelError

__all__ = ["DEMO_PART", "DEMO_SAMPLES", "DemoResult", "demo_sensor", "run_demo"]

#: The paper's part (Bai, Zhang, Liu 2013, Section 4).
DEMO_PART = "ADXL325"
#: Bits of the A/D converter of the demo's sensor (see the module docstring).
DEMO_ADC_BITS = 16
#: Samples per turntable position in the demo's virtual experiment.
DEMO_EXPERIMENT_SAMPLES = 200
#: Monte Carlo draws per attitude in the demo: standard errors of about 0.7 % of sigma,
#: well inside the figures' line widths, in a few seconds on two cores.
DEMO_SAMPLES = 20_000


@dataclass(frozen=True)
class DemoResult:
    """What the demo did and where it went.

    Attributes
    ----------
    files : ReportFiles
    sections : tuple of str
        Titles of the sections made.
    summary : tuple of (str, str)
        Headline results.
    elapsed_s : float
        Wall-clock run time (s).
    """

    files: ReportFiles
    sections: tuple[str, ...]
    summary: tuple[tuple[str, str], ...]
    elapsed_s: float


def demo_sensor() -> tuple[AccelErrorSource, str]:
    """The demo's sensor: the catalog's ADXL325 with the paper's bias and noise."""
    from .sensor import load_sensor

    model: Any = load_sensor(DEMO_PART, adc_bits=DEMO_ADC_BITS)
    replaced = ("zero_g_offset_mg", "noise_density_ug_per_rthz", "noise_rms_mg")
    notes = tuple(
        n
        for n in model.notes
        if not any(n.startswith(k) or n.startswith(f"absent: {k}") for k in replaced)
    ) + (
        f"bias: the paper's {PAPER_BIAS_G:g} g on each axis (in place of the datasheet's "
        "zero-g offset)",
        f"noise: the paper's {PAPER_NOISE_G:g} g (1 sd) on each axis",
    )
    changes: dict[str, Any] = {
        "bias_g": np.full(3, PAPER_BIAS_G),
        "noise_rms_g": np.full(3, PAPER_NOISE_G),
        "noise_density_g_per_rthz": None,
        "notes": notes,
    }
    lsb = model.lsb_g
    label = (
        f"{DEMO_PART} from the catalog (range, sensitivity and its tolerance as a scale "
        f"error) with the paper's bias {PAPER_BIAS_G:g} g and noise {PAPER_NOISE_G:g} g "
        f"on each axis, through a {DEMO_ADC_BITS}-bit A/D converter"
        + (f" (LSB {lsb * 1e3:.3g} mg)" if lsb is not None else "")
    )
    return replace(model, **changes), label


def run_demo(
    out_dir: Path,
    *,
    samples: int = DEMO_SAMPLES,
    experiment_samples: int = DEMO_EXPERIMENT_SAMPLES,
    rng: RngLike = 0,
    progress: Callable[[str], None] | None = None,
) -> DemoResult:
    """Run the paper's study end to end and write the report into ``out_dir``.

    Parameters
    ----------
    out_dir : Path
        Created if needed; gets ``report.html``, ``report.json``, ``data/`` and
        ``recordings/`` (the simulated turntable recordings and their calibration).
    samples : int
        Monte Carlo draws per attitude.
    experiment_samples : int
        Samples per position of the virtual turntable experiment.
    rng : seed or Generator
        Seed of every random step (the demo is reproducible).
    progress : callable, optional
        Called with a short message before each step that takes more than a moment.

    Returns
    -------
    DemoResult
    """
    say = progress or (lambda _m: None)
    t0 = time.perf_counter()
    sensor, sensor_label = demo_sensor()
    inputs = StudyInputs(
        error=GaussianAccelError.paper(),
        error_label="the paper's N(0.012 g, 0.001 g) on each axis (Section 3)",
        sensor=sensor,
        sensor_label=sensor_label,
        part=DEMO_PART,
        samples=samples,
        experiment_samples=experiment_samples,
        rng=rng,
        progress=say,
        work_dir=out_dir / "recordings",
    )
    report = build_study_report(
        inputs,
        title="inclino demo: the paper's study, end to end",
        subtitle=(
            "Bai, Zhang, Liu (2013), 'Error modeling and analysis of inclinometer based "
            "on digital accelerometer': its error model and simulation, reproduced and "
            "carried further, for its part, the ADXL325."
        ),
        extra_inputs=(("made by", "inclino demo"),),
    )
    say("writing the report")
    built_s = time.perf_counter() - t0
    report = replace(
        report, inputs=(*report.inputs, ("run time", f"{built_s:.1f} s to compute and draw"))
    )
    files = write_report(report, out_dir)
    elapsed = time.perf_counter() - t0
    return DemoResult(
        files=files,
        sections=tuple(s.title for s in report.sections),
        summary=report.summary,
        elapsed_s=elapsed,
    )
