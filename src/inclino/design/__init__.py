"""Design of an inclinometer: sensor error to tilt error, the budget, the choice of part.

- ``propagation/``: accelerometer error into pitch and roll error, four methods behind
  :func:`~inclino.design.propagation.propagate`: ``reference.py`` (the paper's Eqs 7-10,
  first and second order, per attitude), ``analytic.py`` and ``gaussian.py`` (the linear and
  exact methods over a grid, blocked), ``monte_carlo.py``, ``stats.py`` (the result).
- ``budget.py``: each term of a sensor model over an attitude envelope and temperatures.
- ``selection.py``: which catalog parts meet a tilt accuracy, and its inverse.
- ``rows.py``: tilt error statistics as rows in degrees, each naming its sign.
- ``candidates.py``: the inputs of a selection: the parts named, the calibration assumed.

May import the foundation, ``inclino.tilt``, ``inclino.sensor``, ``inclino.calibration``
and ``inclino.protocol`` (the turntable's positions); never ``experiment``, ``report``,
``fleet`` or ``cli``.
"""
