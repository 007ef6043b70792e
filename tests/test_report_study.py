"""A report is a built study plus a rendering: building draws nothing, rendering computes
nothing (no workflow call, no random draw, no fit)."""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from inclino.demo import demo_sensor
from inclino.design.selection import CalibrationPlan, select_parts
from inclino.report import SECTION_BUILDERS, Study, StudyInputs, build_study, render_study_report
from inclino.report.compute.experiment import injected_parameters
from inclino.report.compute.selection import drift_needed
from inclino.report.compute.sensor import error_at_rest, is_noiseless
from inclino.sensor.catalog import load_catalog
from inclino.sensor.error_source import GaussianAccelError

#: What computes: the workflows' and models' public functions a study is built with.
WORKFLOWS = (
    "paper_study",
    "propagate",
    "simulate_recording",
    "analyze_recording",
    "iter_recording",
    "read_recording",
    "experiment_figures",
    "fit_experiment",
    "calibrate_turntable",
    "residual_error_model",
    "select_parts",
    "requirements",
    "error_budget",
    "overlapping_adev",
    "characterize",
    "load_catalog",
    "load_sensor",
    "spawn",
    "as_generator",
)

#: What draws.
PLOTTING = ("plot_figure", "plot_experiment_figure", "plot_budget", "adev_figure", "figure_svg")


def _refuse(name: str) -> Callable[..., Any]:
    def refused(*_a: Any, **_k: Any) -> Any:
        raise AssertionError(f"{name} called")

    return refused


def _patch_everywhere(mp: pytest.MonkeyPatch, names: tuple[str, ...]) -> int:
    """Make every function of these names raise, in every inclino module that holds it
    (its own module and every module that imported it by name)."""
    n = 0
    for mod_name, mod in list(sys.modules.items()):
        if mod is None or not (mod_name == "inclino" or mod_name.startswith("inclino.")):
            continue
        for name in names:
            if callable(getattr(mod, name, None)):
                mp.setattr(mod, name, _refuse(name))
                n += 1
    return n


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Study]:
    """Every section's part, built with each drawing function refusing to run."""
    sensor, label = demo_sensor()
    inputs = StudyInputs(
        sensor=sensor,
        sensor_label=label,
        part="ADXL325",
        samples=200,
        experiment_samples=30,
        work_dir=tmp_path_factory.mktemp("study"),
    )
    import inclino.report.sections  # noqa: F401  (every drawing module loaded, then refused)

    with pytest.MonkeyPatch.context() as mp:
        assert _patch_everywhere(mp, PLOTTING) >= len(PLOTTING)
        built = build_study(inputs)
    yield built


def test_building_a_study_draws_nothing(study: Study) -> None:
    # the fixture built it with every plotting function refusing; every part is there
    for part in ("sensor", "paper", "noise", "experiment", "fit", "compensation"):
        assert getattr(study, part) is not None, part
    assert study.selection is not None and study.part is not None
    assert study.recording is None and study.calibration is None  # no file given


def test_rendering_a_built_study_computes_nothing(
    study: Study, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert _patch_everywhere(monkeypatch, WORKFLOWS) >= len(WORKFLOWS)
    for cls in {type(study.inputs.error), type(study.inputs.test_sensor)}:
        for method in ("sample", "mean_reading", "noise_covariance"):
            monkeypatch.setattr(cls, method, _refuse(f"{cls.__name__}.{method}"))
    monkeypatch.setattr(np.random, "default_rng", _refuse("default_rng"))
    report = render_study_report(study)
    made = [s.key for s in report.sections]
    assert made == [b.key for b in SECTION_BUILDERS if b.key not in ("recording", "calibration")]
    assert all(s.items for s in report.sections)
    figures = [it for s in report.sections for it in s.items if hasattr(it, "svg")]
    assert len(figures) > 10 and all(f.svg.startswith("<svg") for f in figures)


def test_the_patch_would_catch_a_render_that_computes(
    study: Study, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The check above can fail: a section that calls a workflow while rendering raises."""
    from inclino.design import selection as selection_module
    from inclino.report.sections import SectionBuilder

    def computing(s: Study) -> None:
        selection_module.select_parts([], s.selection.envelope, 0.1)  # type: ignore[union-attr]

    _patch_everywhere(monkeypatch, WORKFLOWS)
    with pytest.raises(AssertionError, match="select_parts called"):
        render_study_report(study, builders=(SectionBuilder("x", "X", computing),))


def test_building_a_study_imports_no_plotting(tmp_path: Path) -> None:
    code = textwrap.dedent(
        f"""
        import sys
        from pathlib import Path
        from inclino.demo import demo_sensor
        from inclino.report import StudyInputs, build_study
        sensor, label = demo_sensor()
        inputs = StudyInputs(sensor=sensor, part="ADXL325", samples=100,
                             experiment_samples=30, work_dir=Path({str(tmp_path)!r}))
        keys = ("sensor", "error-model", "noise", "experiment", "fit", "calibration-demo")
        study = build_study(inputs, keys)
        assert study.compensation is not None
        drawn = sorted(m for m in sys.modules if m.split(".")[0] == "matplotlib")
        print(len(drawn), drawn[:3])
        """
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=600
    )
    assert out.stdout.strip() == "0 []", out.stdout + out.stderr


def test_error_at_rest_is_the_bias_and_noise_in_mg() -> None:
    rows = error_at_rest(GaussianAccelError.from_std([0.012, -0.002, 0.0], [0.001, 0.002, 0.0]))
    assert [r.axis for r in rows] == ["x", "y", "z"]
    assert [r.mean_error_mg for r in rows] == pytest.approx([12.0, -2.0, 0.0])
    assert [r.noise_std_mg for r in rows] == pytest.approx([1.0, 2.0, 0.0])
    assert not is_noiseless(GaussianAccelError.paper())
    assert is_noiseless(GaussianAccelError.from_std(0.012, 0.0))


def test_injected_parameters_name_a_sensor_models_terms() -> None:
    sensor, _ = demo_sensor()
    inj = injected_parameters(sensor)
    assert inj["bias_x"] == pytest.approx(0.012) and inj["bias_z"] == pytest.approx(0.012)
    assert {"scale_x", "scale_y", "scale_z"} <= set(inj)
    gaussian = injected_parameters(GaussianAccelError.paper())  # its bias, no scale
    assert gaussian == pytest.approx({"bias_x": 0.012, "bias_y": 0.012, "bias_z": 0.012})


def test_drift_needed_is_the_largest_fraction_that_meets() -> None:
    """At the fraction returned the part meets the target; one bisection step more, not."""
    inputs = StudyInputs()
    part = load_catalog().get("IIS2ICLX")
    f = drift_needed(part, inputs)
    assert 0.0 < f < 0.1
    lo, hi = inputs.temperature_c
    from inclino.design.budget import Envelope

    env = Envelope(math.radians(60.0), temperature_min_c=lo, temperature_max_c=hi)

    def meets(frac: float) -> bool | None:
        plan = CalibrationPlan(
            method="turntable", temperature_c=(lo, hi), temperature_residual=frac
        )
        c = select_parts([part], env, math.radians(0.1), averaging_s=1.0, calibration=plan)
        return c[0].meets

    assert meets(f) is True
    assert meets(f + 0.1 / 2**8 * 1.001) is not True


def test_a_study_is_frozen_and_typed(study: Study) -> None:
    sel = study.selection
    assert sel is not None
    assert [s.key for s in sel.settings] == ["raw", "cal25", "cal25-hot", "calT", "turnT"]
    assert sel.trange == "-20..60 degC" and sel.target_rad == pytest.approx(math.radians(0.1))
    assert set(sel.results) == {s.key for s in sel.settings}
    with pytest.raises(AttributeError):
        sel.trange = "x"  # type: ignore[misc]
    with pytest.raises(AttributeError):
        study.noise = None  # type: ignore[misc]


def test_error_models_of_a_part_or_a_gaussian() -> None:
    from inclino.report.sensors import error_models

    g = error_models(None, noise_g=[0.001, 0.002, 0.003])
    assert g.sensor is None and g.sensor_label == ""
    assert g.error_label == "Gaussian: bias 0.012 g, noise 0.001,0.002,0.003 g on each axis"
    assert [r.noise_std_mg for r in error_at_rest(g.error)] == pytest.approx([1.0, 2.0, 3.0])
    p = error_models("ADXL355", bias_g=0.002)
    assert p.sensor is p.error and p.error_label == p.sensor_label
    assert p.sensor_label == "ADXL355 from the catalog (sensor model), bias 0.002 g"
    assert injected_parameters(p.error)["bias_y"] == pytest.approx(0.002)
