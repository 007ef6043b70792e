"""Real accelerometers: the sensor and A/D model, catalog parts as models, model files.

- :class:`SensorModel` (``model.py``): bias and its drift, scale error and its drift,
  misalignment / cross-axis, nonlinearity, noise (density over a bandwidth, Allan terms),
  saturation and the digital chain (output word or A/D converter); it is an
  :class:`~inclino.sensor.error_source.AccelErrorSource`, so :func:`inclino.propagate` takes it.
- :class:`Quantizer` (``quantization.py``): the staircase and the quantised Gaussian's mean
  and variance.
- :func:`sensor_from_part` (``from_part.py``): a catalog part's figures as a model.
- :func:`load_sensor` / :func:`save_sensor` (``io.py``): a part name or a TOML model file.

May import the foundation only (``inclino.units`` holds the Allan floor factor
``BIAS_INSTABILITY_FACTOR`` it shares with ``noise``); never ``tilt``, ``noise``,
``calibration``, ``design``, ``report``, ``fleet`` or ``cli``.
"""

from __future__ import annotations

from .from_part import sensor_from_part
from .io import load_sensor, save_sensor, sensor_from_toml, sensor_to_toml
from .model import TERMS, AdcChain, SensorModel, SensorReading
from .quantization import Quantizer

__all__ = [
    "AdcChain",
    "Quantizer",
    "SensorModel",
    "SensorReading",
    "TERMS",
    "load_sensor",
    "save_sensor",
    "sensor_from_part",
    "sensor_from_toml",
    "sensor_to_toml",
]
