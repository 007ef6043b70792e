"""Design of an inclinometer: sensor error to tilt error, the budget, the choice of part.

- ``propagation.py``: accelerometer error into pitch and roll error, four methods (the
  paper's first order, linear, unscented, Monte Carlo) behind :func:`propagate`.
- ``budget.py``: each term of a sensor model over an attitude envelope and temperatures.
- ``selection.py``: which catalog parts meet a tilt accuracy, and its inverse.

May import the foundation, ``inclino.tilt``, ``inclino.sensor``, ``inclino.calibration``
and ``inclino.experiment.protocol``; never ``report``, ``fleet`` or ``cli``.
"""
