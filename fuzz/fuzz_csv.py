"""Coverage-guided fuzz target (atheris) for the recording reader's CSV path,
:mod:`inclino.io.recording`.

Run: ``make fuzz``, or ``python fuzz/fuzz_csv.py [CORPUS_DIR] [libFuzzer flags]``.

The input bytes are a CSV file (written to a temporary file: the reader reads paths). The
properties checked on every input, with and without the unit check:

1. The reader raises nothing but :class:`~inclino.errors.InputError` (one line for the
   user), whatever the bytes.
2. What it returns is usable: every acceleration and reference angle finite, reference
   pitch within [-90, 90] deg and roll within [-360, 360] deg, row numbers strictly
   increasing, one value per row in every column, and skipped rows counted (the kept and
   skipped rows never exceed the data lines).
3. Streaming in chunks of 7 rows gives the same samples as reading whole.
"""

from __future__ import annotations

import os
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

try:
    import atheris
except ImportError:  # pragma: no cover - the Hypothesis pass in tests/ needs only check()
    atheris = None

if atheris is not None:
    # The dependencies first, uninstrumented: instrumenting numpy and scipy takes half a
    # minute and their coverage is not what is fuzzed here.
    import click  # noqa: F401
    import numpy  # noqa: F401
    import pyarrow.csv  # noqa: F401
    import pyarrow.parquet  # noqa: F401
    import scipy.optimize  # noqa: F401
    import scipy.stats  # noqa: F401

    with atheris.instrument_imports(include=["inclino.io.recording"]):
        from inclino.errors import InputError
        from inclino.io.recording import EXPERIMENT_COLUMNS, Recording, iter_recording
else:
    from inclino.errors import InputError
    from inclino.io.recording import EXPERIMENT_COLUMNS, Recording, iter_recording

_DIR = Path(os.environ.get("INCLINO_FUZZ_TMP") or tempfile.mkdtemp(prefix="inclino-fuzz-"))
_PATH = _DIR / "input.csv"

SEEDS: tuple[bytes, ...] = (
    b"# format_version: 1\n# unit: g\nposition,ref_pitch_deg,ref_roll_deg,t,ax,ay,az\n"
    b"0,-80,0,0.0,0.9968,0.0121,0.1853\n0,-80,0,0.01,0.9969,0.0118,0.1862\n"
    b"1,-70,0,0.02,0.9514,0.0119,0.3539\n",
    b"# unit: mps2\n# full_scale_g: 2\nt,ax,ay,az,temperature_c\n0,0.1,0.2,9.8,25\n"
    b"0.01,0.1,0.2,9.81,25.1\n",
    b"# unit: counts\n# counts_per_g: 1000\n# zero_g_counts: 2048 2048 2048\nax,ay,az\n"
    b"2048,2048,3048\n2050,2047,3049\n",
)


def _read(check_unit: bool, chunk_rows: int, columns: tuple[str, ...]) -> Recording | None:
    try:
        chunks = list(
            iter_recording(_PATH, chunk_rows=chunk_rows, check_unit=check_unit, columns=columns)
        )
    except InputError as exc:
        assert str(exc) and "\n" not in str(exc).strip(), f"not one line: {exc!r}"
        return None
    return Recording.concatenate(chunks)


def _check_usable(rec: Recording, data_lines: int) -> None:
    n = rec.n
    assert rec.accel.shape == (n, 3)
    assert np.all(np.isfinite(rec.accel)), "a non-finite acceleration was kept"
    assert rec.row.shape == (n,) and np.all(np.diff(rec.row) > 0), "row numbers not increasing"
    for name in ("t", "temperature_c", "position", "ref_pitch_deg", "ref_roll_deg"):
        v = getattr(rec, name)
        assert v is None or v.shape == (n,), name
    if rec.ref_pitch_deg is not None:
        assert np.all(np.abs(rec.ref_pitch_deg) <= 90.0)
    if rec.ref_roll_deg is not None:
        assert np.all(np.abs(rec.ref_roll_deg) <= 360.0)
    assert n + rec.skipped.total <= data_lines, (n, rec.skipped.total, data_lines)


def check(data: bytes) -> None:
    """The properties above on one input (raises AssertionError on a finding)."""
    _PATH.write_bytes(data)
    # A data line is any line; the reader may skip blank and comment lines silently.
    data_lines = max(0, len(data.replace(b"\r\n", b"\n").replace(b"\r", b"\n").splitlines()))
    for check_unit in (True, False):
        whole = _read(check_unit, 1 << 16, ())
        if whole is not None:
            _check_usable(whole, data_lines)
    streamed = _read(False, 7, ())
    whole = _read(False, 1 << 16, ())
    assert (streamed is None) == (whole is None), "chunking changed whether the file is read"
    if whole is not None and streamed is not None:
        assert np.array_equal(streamed.accel, whole.accel)
        assert np.array_equal(streamed.row, whole.row)
        assert streamed.skipped.counts == whole.skipped.counts
    exp = _read(False, 1 << 16, EXPERIMENT_COLUMNS)
    if exp is not None:
        _check_usable(exp, data_lines)
        assert exp.n == 0 or (exp.position is not None and exp.ref_pitch_deg is not None)


def write_seeds(folder: Path) -> None:
    """Put the seed inputs into an empty corpus folder."""
    folder.mkdir(parents=True, exist_ok=True)
    if not any(folder.iterdir()):
        for i, seed in enumerate(SEEDS):
            (folder / f"seed{i}").write_bytes(seed)


def main(argv: list[str]) -> None:  # pragma: no cover - run by atheris
    if atheris is None:
        sys.exit("atheris is not installed: pip install -e '.[fuzz]' (or make fuzz)")
    for arg in argv[1:]:
        if not arg.startswith("-"):
            write_seeds(Path(arg))
    # A warning (overflow, invalid value) is a finding too: noise on the user's terminal
    # and the sign of a number computed from garbage.
    warnings.simplefilter("error")
    atheris.Setup(argv, check)
    atheris.Fuzz()


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv)
