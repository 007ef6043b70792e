"""What a study report is made from: :class:`StudyInputs` (plain data and two callables)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..random import RngLike
from ..sensor.error_source import AccelErrorSource, GaussianAccelError

__all__ = ["Progress", "StudyInputs"]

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
