"""Files in and out: recordings, JSON, and the one output guard every writer goes through.

- ``recording.py``: the recording format (CSV or Parquet, docs/data-format.md), read whole or
  in chunks, and written.
- ``jsonio.py``: JSON that is always valid (non-finite numbers become ``null``).
- ``atomic.py``: atomic files and folders, and the rule that an output never overwrites an
  input or a folder inclino did not write (docs/robustness.md).

Imports only the foundation (``inclino.errors``, ``inclino.units``); never a model,
workflow or command.
"""
