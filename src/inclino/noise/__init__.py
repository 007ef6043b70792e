"""Noise and drift of a real sensor from a static recording.

- ``allan.py``: the overlapping Allan deviation with its confidence intervals, and noise
  simulation (white, flicker, random walk).
- ``characterize.py``: the Allan model fit (noise density, bias instability, random walk),
  the sensor model it gives and the averaging time it calls for.
- ``figure.py``: the characterisation figure.

May import the foundation, ``inclino.io``, ``inclino.tilt``, ``inclino.sensor`` and
``inclino.calibration``; never ``design``, ``report``, ``fleet`` or ``cli``.
"""
