"""The virtual turntable: a protocol run through an accelerometer error model, to a recording.

At each position the table sets the reference attitude (theta_ref, gamma_ref) up to its own
error: a fixed offset (the table's zero) plus a random setting error drawn once per
position, N(0, accuracy^2) on each axis independently. The sensor then reads the specific
force at the attitude actually reached (paper Eq. 2) through its error model,
``error.sample(a_true, rng)``, for the dwell of the position. The recording keeps the
reference angles (what the table says), as a real one would.

Memory is bounded: samples are generated and written ``chunk_samples`` at a time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..io.recording import EXPERIMENT_COLUMNS, RecordingWriter
from ..protocol import Protocol
from ..random import RngLike, spawn
from ..sensor.error_source import AccelErrorSource
from ..tilt import PitchFormula, RollFormula, gravity_body

__all__ = ["RECORDING_COLUMNS", "SimulatedRun", "Turntable", "simulate_recording"]

#: Columns the virtual turntable writes.
RECORDING_COLUMNS: tuple[str, ...] = EXPERIMENT_COLUMNS + ("t", "ax", "ay", "az")
#: Samples generated and written at a time.
DEFAULT_CHUNK_SAMPLES: int = 1 << 16

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Turntable:
    """A turntable's own angle error.

    Attributes
    ----------
    accuracy_rad : float
        1-sigma random setting error of pitch and of roll (rad), drawn once per position.
    pitch_offset_rad, roll_offset_rad : float
        Fixed error of the table's zero in pitch and roll (rad): attitude reached =
        reference + offset + random error.
    """

    accuracy_rad: float = 0.0
    pitch_offset_rad: float = 0.0
    roll_offset_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("accuracy_rad", "pitch_offset_rad", "roll_offset_rad"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValueError(f"{name} must be finite, got {v}")
        if self.accuracy_rad < 0:
            raise ValueError(f"accuracy must be >= 0, got {self.accuracy_rad}")

    @classmethod
    def from_degrees(
        cls, accuracy_deg: float = 0.0, pitch_offset_deg: float = 0.0, roll_offset_deg: float = 0.0
    ) -> Turntable:
        return cls(
            math.radians(accuracy_deg),
            math.radians(pitch_offset_deg),
            math.radians(roll_offset_deg),
        )

    def attitudes(self, protocol: Protocol, rng: RngLike = None) -> tuple[Array, Array]:
        """Attitudes actually reached at each position (rad), shape (k,) each."""
        gen = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
        k = len(protocol)
        dp = self.pitch_offset_rad + self.accuracy_rad * gen.standard_normal(k)
        dr = self.roll_offset_rad + self.accuracy_rad * gen.standard_normal(k)
        return protocol.pitch_rad + dp, protocol.roll_rad + dr


@dataclass(frozen=True)
class SimulatedRun:
    """What :func:`simulate_recording` wrote.

    Attributes
    ----------
    path : Path
    protocol : Protocol
    true_pitch_rad, true_roll_rad : ndarray, shape (k,)
        Attitudes the table actually reached.
    rows : int
        Samples written.
    """

    path: Path
    protocol: Protocol
    true_pitch_rad: Array
    true_roll_rad: Array
    rows: int


def simulate_recording(
    protocol: Protocol,
    error: AccelErrorSource,
    out: str | Path,
    *,
    table: Turntable | None = None,
    rng: RngLike = None,
    pitch_formula: PitchFormula = "atan2",
    roll_formula: RollFormula = "atan2",
    metadata: Mapping[str, Any] | None = None,
    chunk_samples: int = DEFAULT_CHUNK_SAMPLES,
    force: bool = True,
    inputs: Sequence[str | Path] = (),
) -> SimulatedRun:
    """Run ``protocol`` on a virtual turntable and write the recording (g_n, CSV or Parquet).

    Parameters
    ----------
    protocol : Protocol
    error : AccelErrorSource
        The sensor: ``GaussianAccelError`` or a full sensor model.
    out : str or Path
        ``.csv`` or ``.parquet``.
    table : Turntable, optional
        The table's own error (default: perfect).
    rng : seed or Generator
        One seed reproduces the table errors and every sample.
    pitch_formula, roll_formula : str
        The formulas the inclinometer under test uses; written to the metadata, so that
        the analysis computes angles the same way.
    metadata : mapping, optional
        More metadata (e.g. the sensor's description). A sensor with a full scale
        (``range_g``) writes it as ``full_scale_g``, so that the analysis skips (and
        counts) saturated samples.
    chunk_samples : int
        Samples generated and written at a time (bounds memory).
    force, inputs
        As in :func:`inclino.io.atomic.check_output`: replace an existing ``out`` only with
        ``force``; never write over one of ``inputs`` (the protocol or sensor file).

    Returns
    -------
    SimulatedRun
    """
    tbl = table or Turntable()
    if chunk_samples < 1:
        raise ValueError("chunk_samples must be >= 1")
    table_rng, sensor_rng = spawn(rng, 2)
    pitch, roll = tbl.attitudes(protocol, table_rng)
    a_true = gravity_body(pitch, roll)  # (k, 3), Eq. 2
    dwell = protocol.dwell_samples
    start = np.concatenate([[0], np.cumsum(dwell)])
    total = int(start[-1])
    meta: dict[str, Any] = {
        "protocol": protocol.name,
        "samples_per_position": int(dwell[0]) if np.all(dwell == dwell[0]) else "varies",
        "sample_rate_hz": protocol.sample_rate_hz,
        "table_accuracy_deg": math.degrees(tbl.accuracy_rad),
        "pitch_formula": pitch_formula,
        "roll_formula": roll_formula,
        "source": "inclino virtual turntable",
    }
    range_g = getattr(error, "range_g", None)  # a sensor model's full scale, if it has one
    if isinstance(range_g, (int, float)) and range_g > 0:
        meta["full_scale_g"] = float(range_g)
    if tbl.pitch_offset_rad or tbl.roll_offset_rad:
        meta["table_pitch_offset_deg"] = math.degrees(tbl.pitch_offset_rad)
        meta["table_roll_offset_deg"] = math.degrees(tbl.roll_offset_rad)
    meta.update(metadata or {})
    ref_pitch_deg = protocol.pitch_deg
    ref_roll_deg = protocol.roll_deg
    with RecordingWriter(
        out, columns=RECORDING_COLUMNS, unit="g", metadata=meta, force=force, inputs=inputs
    ) as w:
        for s0 in range(0, total, chunk_samples):
            s1 = min(s0 + chunk_samples, total)
            idx = np.arange(s0, s1)
            pos = np.searchsorted(start, idx, side="right") - 1  # position of each sample
            reading = error.sample(a_true[pos], sensor_rng)
            w.write(
                {
                    "position": pos,
                    "ref_pitch_deg": ref_pitch_deg[pos],
                    "ref_roll_deg": ref_roll_deg[pos],
                    "t": idx / protocol.sample_rate_hz,
                    "ax": reading[:, 0],
                    "ay": reading[:, 1],
                    "az": reading[:, 2],
                }
            )
    return SimulatedRun(Path(out), protocol, pitch, roll, total)
