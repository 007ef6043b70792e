"""Noise and drift of a real sensor from a static recording.

- ``allan.py``: the overlapping Allan deviation with its confidence intervals, and noise
  simulation (white, flicker, random walk).
- ``characterize.py``: :func:`~inclino.noise.characterize.characterize`, the public entry
  (a static recording's three axes characterised), and its result.
- ``fit.py``: the three-term Allan model (noise density, bias instability, random walk)
  fitted to one axis, each term with its confidence interval.
- ``segments.py``: the static segments of a recording that the characterisation may use.
- ``model.py``: the sensor model the fitted terms give.
- ``averaging.py``: tilt error against averaging time, and the time that meets a target.
- ``figure.py``: the characterisation figure.
- ``recording.py``: a recording file to its characterisation, what ``inclino characterize``
  does, as an API.

May import the foundation, ``inclino.io``, ``inclino.tilt``, ``inclino.sensor`` and
``inclino.calibration``; never ``design``, ``report``, ``fleet`` or ``cli``.
"""
