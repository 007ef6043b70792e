"""The host's side of the instrument's firmware (the C core under ``firmware/``).

- ``frame.py``: the output interface, the binary frame and the ASCII line, both ways.
- ``header.py``: a calibration as the firmware's C header or binary blob.
- ``chain.py``: the chain of the paper's Fig. 1 simulated with the real C core (ctypes).
- ``live.py``: the instrument, live, from a byte stream.

May import the foundation, ``inclino.io``, ``inclino.tilt``, ``inclino.sensor``,
``inclino.calibration`` and ``inclino.design``; never ``report``, ``fleet`` or ``cli``.
"""
