"""Peak memory of every reading command on a long recording, CSV and Parquet.

    python bench/memory_peaks.py --rows 20000000 --dir build/memory

writes a turntable recording of ROWS rows (48 positions, two rounds of 24 orientations) as
CSV and Parquet into DIR (if not there yet), then runs each reading command on each file in
its own process and prints the peak resident set size of that process (its own ``VmHWM``
from ``/proc/self/status`` as it exits: ``ru_maxrss`` would include the parent's pages at
the fork), beside the peak of the same process doing nothing but its imports (``inclino
--help``). Commands that hold the whole recording refuse a file beyond
``INCLINO_MAX_ROWS`` (10 million rows by default): their line shows that refusal.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

POSITIONS = 48
BLOCK_ROWS = 1_000_000


def _block(start: int, rows: int, total: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    from inclino.tilt import gravity_body

    idx = np.arange(start, start + rows)
    pos = idx * POSITIONS // total  # a fixed number of positions: experiment fit's size
    # grows with the square of the positions, not with the samples
    k = pos % 24
    pitch = np.array([-60.0, -30.0, 0.0, 30.0, 60.0, 85.0])[k % 6]
    roll = np.array([0.0, 90.0, 180.0, 270.0])[k // 6]
    a = gravity_body(np.radians(pitch), np.radians(roll)) + 1e-3 * rng.standard_normal((rows, 3))
    return {
        "position": pos,
        "ref_pitch_deg": pitch,
        "ref_roll_deg": roll,
        "t": np.round(idx * 0.01, 2),
        "ax": np.round(a[:, 0], 6),
        "ay": np.round(a[:, 1], 6),
        "az": np.round(a[:, 2], 6),
    }


def write_files(folder: Path, rows: int) -> tuple[Path, Path]:
    import pyarrow as pa
    import pyarrow.csv as pcsv

    from inclino.io.recording import RecordingWriter

    folder.mkdir(parents=True, exist_ok=True)
    csv, parquet = folder / f"turntable-{rows}.csv", folder / f"turntable-{rows}.parquet"
    if not csv.exists():
        rng = np.random.default_rng(0)
        tmp = csv.with_suffix(".partial")
        with open(tmp, "wb") as fh:
            fh.write(b"# format_version: 1\n# unit: g\n")
            for i, s in enumerate(range(0, rows, BLOCK_ROWS)):
                table = pa.table(_block(s, min(BLOCK_ROWS, rows - s), rows, rng))
                pcsv.write_csv(table, fh, pcsv.WriteOptions(include_header=i == 0))
        tmp.rename(csv)
    if not parquet.exists():
        rng = np.random.default_rng(0)
        cols = ("position", "ref_pitch_deg", "ref_roll_deg", "t", "ax", "ay", "az")
        with RecordingWriter(parquet, columns=cols, unit="g", force=True) as w:
            for s in range(0, rows, BLOCK_ROWS):
                w.write(_block(s, min(BLOCK_ROWS, rows - s), rows, rng))
    return csv, parquet


_CHILD = r"""
import atexit, sys
def _hwm():
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM:"):
                sys.stderr.write(f"\nVmHWM_KB {line.split()[1]}\n")
atexit.register(_hwm)
from inclino.cli.main import main
sys.exit(main(sys.argv[1:]))
"""


def peak(argv: list[str], env: dict[str, str] | None = None) -> tuple[int, float, float, str]:
    """(exit code, peak RSS in MB, seconds, last stderr line) of ``inclino ARGV``."""
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env={**os.environ, **(env or {})},
        check=False,
    )
    err = proc.stderr.decode("utf-8", "replace")
    lines = [ln for ln in err.splitlines() if ln.strip()]
    kb = [float(ln.split()[1]) for ln in lines if ln.startswith("VmHWM_KB ")]
    rest = [ln for ln in lines if not ln.startswith("VmHWM_KB ")]
    mb = kb[-1] / 1024 if kb else float("nan")
    return proc.returncode, mb, time.perf_counter() - t0, (rest or [""])[-1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rows", type=int, default=20_000_000)
    ap.add_argument("--dir", type=Path, default=Path("build/memory"))
    ap.add_argument("--only", default=None, help="Run only the commands containing this text.")
    args = ap.parse_args()
    csv, parquet = write_files(args.dir, args.rows)
    cal = args.dir / "cal.json"
    cal.write_text(
        json.dumps(
            {
                "format_version": 1,
                "unit_in": "g",
                "unit_out": "g",
                "bias": [0.001, 0.0, -0.001],
                "matrix": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                "method": "bench",
            }
        )
    )
    commands = {
        "imports only (--help)": ["experiment", "analyze", "--help"],
        "experiment analyze": ["experiment", "analyze", "{f}", "--json"],
        "experiment fit": ["experiment", "fit", "{f}", "--json"],
        "calibrate --method turntable": ["calibrate", "{f}", "--method", "turntable", "--json"],
        "calibrate --method six-position": ["calibrate", "{f}", "--method", "six-position"],
        "calibrate --method multi-position": ["calibrate", "{f}", "--method", "multi-position"],
        "compensate": ["compensate", "{f}", "--calibration", str(cal), "--out", "{o}", "--force"],
        "characterize": ["characterize", "{f}", "--rate", "100"],
        "report --recording": [
            "report",
            "--bias",
            "0.012",
            "--noise",
            "0.001",
            "--recording",
            "{f}",
            "--out",
            "{d}",
            "--force",
            "--samples",
            "100",
        ],  # fmt: skip
    }
    print(f"{args.rows:,} rows; CSV {csv.stat().st_size / 2**20:,.0f} MB, Parquet "
          f"{parquet.stat().st_size / 2**20:,.0f} MB")  # fmt: skip
    print(f"{'command':36} {'format':8} {'exit':>4} {'peak MB':>8} {'s':>6}  last stderr line")
    for name, argv in commands.items():
        if args.only and args.only not in name:
            continue
        for f in (csv, parquet):
            out = args.dir / f"out-{f.suffix[1:]}"
            a = [x.format(f=f, o=out.with_suffix(f.suffix), d=out) for x in argv]
            code, mb, secs, last = peak(a)
            fmt = f.suffix[1:]
            print(f"{name:36} {fmt:8} {code:4d} {mb:8.0f} {secs:6.0f}  {last[:110]}", flush=True)
            if name.startswith("imports"):
                break
    return 0


if __name__ == "__main__":
    sys.exit(main())
