"""The turntable experiment (paper Section 4, Figs 7-9), as a workflow.

- :mod:`inclino.protocol` (re-exported here): the paper's pitch and roll sweeps, user
  protocols, dwell;
- :mod:`.turntable`: the virtual turntable that writes recordings through a sensor model;
- :mod:`.analysis`: per-position error statistics with confidence intervals, beside the
  model's prediction, with tests of consistency;
- :mod:`.fit`: the sensor's (and the table's) error parameters fitted to a recording, with
  what the protocol can and cannot identify;
- :mod:`.figures`: Figs 7-9 in the paper's manner.

May import the foundation, ``inclino.tilt``, the models (``sensor``, ``calibration``,
``noise``, ``inclino.protocol``) and ``inclino.design``; never ``report``, ``fleet`` or ``cli``.
"""

from __future__ import annotations

from ..protocol import Protocol, get_protocol, load_protocol, paper_pitch, paper_roll
from .analysis import (
    ExperimentAnalysis,
    ModelComparison,
    PositionStats,
    analyze_recording,
    compare_with_model,
    position_stats,
)
from .turntable import SimulatedRun, Turntable, simulate_recording

__all__ = [
    "ExperimentAnalysis",
    "ModelComparison",
    "PositionStats",
    "Protocol",
    "SimulatedRun",
    "Turntable",
    "analyze_recording",
    "compare_with_model",
    "get_protocol",
    "load_protocol",
    "paper_pitch",
    "paper_roll",
    "position_stats",
    "simulate_recording",
]
