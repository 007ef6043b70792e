"""A long recording analysed with bounded memory: the CSV is generated on the fly into a
FIFO (nothing is stored), far larger than what the analysis may hold, and the peak RSS of
the analysing process is measured (its own VmHWM, and getrusage of the child)."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from inclino.tilt import gravity_body

#: Rows streamed: 5 million rows of seven columns, about 200 MB of CSV. Held whole, the
#: columns alone (float64, with the row numbers) take ROWS * 7 * 8 bytes = 280 MB.
ROWS = 5_000_000
BLOCK_ROWS = 20_000
#: The analysis may grow by this much above its imports, whatever the length of the file.
BOUND_MB = 160.0

_CHILD = r"""
import json, sys
def status(key):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024.0
from inclino.cli.main import main
import inclino.experiment.analysis, inclino.io.recording, pyarrow.csv, scipy.stats  # the imports
base = status("VmRSS")
code = main(["experiment", "analyze", sys.argv[1], "--sensor", "paper", "--json"])
sys.stderr.write(json.dumps({"code": code, "base_mb": base, "peak_mb": status("VmHWM")}) + "\n")
"""


def _blocks(rng: np.random.Generator) -> Iterator[bytes]:
    """The paper's pitch sweep (17 positions), each position a few blocks of noisy rows."""
    yield b"# format_version: 1\n# unit: g\nposition,ref_pitch_deg,ref_roll_deg,t,ax,ay,az\n"
    pitch_deg = np.arange(-80.0, 81.0, 10.0)
    per_position = ROWS // pitch_deg.size // BLOCK_ROWS
    row = 0
    for p, th in enumerate(pitch_deg):
        a = gravity_body(np.radians(th), 0.0) + 1e-3 * rng.standard_normal((BLOCK_ROWS, 3))
        tail = "".join(f",{x:.6f},{y:.6f},{z:.6f}\n" for x, y, z in a).split("\n")[:-1]
        for _ in range(per_position):  # the same noise block again, with a new time column
            t = (row + np.arange(BLOCK_ROWS)) * 0.01
            yield "".join(
                f"{p},{th:.1f},0.0,{ti:.2f}{rest}\n" for ti, rest in zip(t, tail)
            ).encode()
            row += BLOCK_ROWS


@pytest.mark.skipif(
    not hasattr(os, "mkfifo") or not Path("/proc/self/status").exists(),
    reason="needs a FIFO and /proc",
)
def test_a_long_recording_is_analysed_with_bounded_memory(tmp_path: Path) -> None:
    fifo = tmp_path / "long.csv"
    os.mkfifo(fifo)
    child = subprocess.Popen(
        [sys.executable, "-c", _CHILD, str(fifo)], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    sent = [0]

    def feed() -> None:
        try:
            with open(fifo, "wb") as fh:
                for b in _blocks(np.random.default_rng(0)):
                    fh.write(b)
                    sent[0] += len(b)
        except BrokenPipeError:  # the child gave up: its exit code says why
            pass

    writer = threading.Thread(target=feed, daemon=True)
    writer.start()
    out, err = child.communicate(timeout=300)
    writer.join(timeout=10)
    assert child.returncode == 0, err.decode()[-2000:]
    stats = json.loads(err.decode().strip().splitlines()[-1])
    assert stats["code"] == 0
    positions = json.loads(out)
    assert len(positions) == 17
    # Every row streamed was analysed (none lost at a chunk boundary).
    assert sum(p["n"] for p in positions) == 17 * (ROWS // 17 // BLOCK_ROWS) * BLOCK_ROWS
    peak_mb = stats["peak_mb"]  # the child's own high-water mark
    rusage_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # >= it
    whole_mb = ROWS * 7 * 8 / 2**20
    print(
        f"streamed {sent[0] / 2**20:.0f} MB of CSV ({ROWS} rows); child RSS after imports "
        f"{stats['base_mb']:.0f} MB, peak {peak_mb:.0f} MB (getrusage of the children "
        f"{rusage_mb:.0f} MB); the whole file's columns alone would take {whole_mb:.0f} MB"
    )
    assert sent[0] > 150 * 2**20
    # Bounded: the growth above the imports is far below what holding the file would take.
    assert peak_mb - stats["base_mb"] < BOUND_MB < whole_mb
