"""The error models of a study from a user's choice: a catalog part and/or a Gaussian
bias and noise (what ``inclino report --part/--bias/--noise`` asks for)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from ..sensor.error_source import PAPER_BIAS_G, PAPER_NOISE_G, AccelErrorSource, GaussianAccelError
from ..sensor.model import SensorModel

__all__ = ["ErrorModels", "error_models", "format_g", "part_sensor"]


def format_g(v: ArrayLike) -> str:
    """One value when every axis has it ("0.012"), else "x,y,z" (%g each)."""
    vals = [float(x) for x in np.asarray(v).ravel()]
    return f"{vals[0]:g}" if len(set(vals)) == 1 else ",".join(f"{x:g}" for x in vals)


def part_sensor(
    part: str, bias_g: ArrayLike | None = None, noise_g: ArrayLike | None = None
) -> tuple[SensorModel, str]:
    """The catalog part as a sensor model, its bias (g) and noise (1 sd, g) replaced
    when given (the noise then white, without a noise density), and its label."""
    from ..sensor import load_sensor

    model = load_sensor(part)
    label = f"{part} from the catalog (sensor model)"
    if bias_g is not None:
        model = replace(model, bias_g=np.asarray(bias_g, dtype=np.float64))
        label += f", bias {format_g(bias_g)} g"
    if noise_g is not None:
        noise = np.asarray(noise_g, dtype=np.float64)
        model = replace(model, noise_rms_g=noise, noise_density_g_per_rthz=None)
        label += f", noise {format_g(noise_g)} g"
    return model, label


@dataclass(frozen=True)
class ErrorModels:
    """The error model of the paper's simulation and the experiment's sensor, labelled
    (the fields of :class:`~inclino.report.inputs.StudyInputs` of the same names)."""

    error: AccelErrorSource
    error_label: str
    sensor: AccelErrorSource | None
    sensor_label: str


def error_models(
    part: str | None, bias_g: ArrayLike | None = None, noise_g: ArrayLike | None = None
) -> ErrorModels:
    """With a part: its sensor model (bias and noise replaced when given) drives every
    section. Without: a Gaussian N(bias_g, noise_g^2) on each axis, the paper's
    (0.012 g, 0.001 g) for what is not given, drives the paper's simulation and the
    experiment."""
    if part is not None:
        sensor, label = part_sensor(part, bias_g, noise_g)
        return ErrorModels(sensor, label, sensor, label)
    bias = bias_g if bias_g is not None else PAPER_BIAS_G
    noise = noise_g if noise_g is not None else PAPER_NOISE_G
    gaussian = GaussianAccelError.from_std(bias, noise)
    label = (
        f"Gaussian: bias {format_g(gaussian.bias_g)} g, noise "
        f"{format_g(gaussian.noise_std_g)} g on each axis"
    )
    return ErrorModels(gaussian, label, None, "")
