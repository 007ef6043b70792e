"""Every reading command in bounded memory, whatever the size of its file.

Two kinds of command:

- streamed (experiment analyze and fit, calibrate --method turntable, compensate, decode):
  run on a file of a million rows and on one three times longer (Parquet: quick to write
  and read), the peak RSS above the imports (VmHWM of the child) may grow by less than
  STREAM_SLACK_MB, a fifth of what the extra rows would take held;
- held whole (calibrate six-position and multi-position, a turntable temperature model,
  characterize; report --recording on a static recording uses the same reader): with the
  budget knob INCLINO_MAX_ROWS at B rows, a file of 2 B rows is refused in one line
  before it is all in memory.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from inclino.firmware.frame import Frame, encode_frame
from inclino.tilt import gravity_body

pytestmark = pytest.mark.skipif(
    not Path("/proc/self/status").exists(), reason="needs /proc (VmHWM)"
)

_CHILD = r"""
import json, sys
def status(key):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024.0
from inclino.cli.main import main
import inclino.experiment.analysis, inclino.experiment.fit, inclino.io.recording, inclino.firmware.frame
import inclino.calibration, inclino.noise.characterize, pyarrow.csv, pyarrow.parquet, scipy.stats
import inclino.cli.calibrate, inclino.cli.characterize, inclino.cli.decode
base = status("VmRSS")
code = main(sys.argv[1:])
sys.stderr.write("\n" + json.dumps({"code": code, "growth_mb": status("VmHWM") - base}) + "\n")
"""

SHORT_ROWS = 1_000_000
POSITIONS = 48
#: Frames of the short capture (30 bytes each; a Frame object kept per frame takes ~200).
SHORT_FRAMES = 60_000
LONG_ROWS = 3 * SHORT_ROWS
#: Bytes per row the columns of a held recording take (7 float64 columns and the row number).
ROW_BYTES = 8 * 8
#: A streamed command may grow by at most this much more on the long file than on the short
#: (allocator and Arrow pool noise; the extra rows held would take 122 MB).
STREAM_SLACK_MB = 25.0


def _turntable(path: Path, rows: int) -> Path:
    """A turntable recording (Parquet) of POSITIONS positions (two rounds of 24
    orientations): the long file has longer positions, not more (the fit's size grows with
    the positions, not the samples)."""
    from inclino.io.recording import RecordingWriter

    rng = np.random.default_rng(0)
    cols = ("position", "ref_pitch_deg", "ref_roll_deg", "t", "ax", "ay", "az")
    with RecordingWriter(path, columns=cols, unit="g", force=True) as w:
        for s in range(0, rows, 500_000):
            idx = np.arange(s, min(s + 500_000, rows))
            pos = idx * POSITIONS // rows
            k = pos % 24
            pitch = np.array([-60.0, -30.0, 0.0, 30.0, 60.0, 85.0])[k % 6]
            roll = np.array([0.0, 90.0, 180.0, 270.0])[k // 6]
            a = gravity_body(np.radians(pitch), np.radians(roll))
            a = a + 1e-3 * rng.standard_normal(a.shape)
            w.write(
                {
                    "position": pos,
                    "ref_pitch_deg": pitch,
                    "ref_roll_deg": roll,
                    "t": idx * 0.01,
                    "ax": a[:, 0],
                    "ay": a[:, 1],
                    "az": a[:, 2],
                }
            )
    return path


def _frames(path: Path, n: int) -> Path:
    one = b"".join(
        encode_frame(Frame(s, 1000 * s, 1.0, 2.0, 0.01, 0.02, 0, 16)) for s in range(1000)
    )
    path.write_bytes(one * (n // 1000))
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("memory")
    out = {
        "short": _turntable(d / "short.parquet", SHORT_ROWS),
        "long": _turntable(d / "long.parquet", LONG_ROWS),
        "frames_short": _frames(d / "short.bin", SHORT_FRAMES),
        "frames_long": _frames(d / "long.bin", 3 * SHORT_FRAMES),
        "cal": d / "cal.json",
        "dir": d,
    }
    cal = {
        "format_version": 1,
        "unit_in": "g",
        "unit_out": "g",
        "bias": [0.001, 0.0, -0.001],
        "matrix": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        "method": "test",
    }
    out["cal"].write_text(json.dumps(cal))
    return out


def _growth(args: list[str], env: dict[str, str] | None = None) -> tuple[int, float, str]:
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, *args],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, **(env or {})},
    )
    stats = json.loads(proc.stderr.strip().splitlines()[-1])
    return int(stats["code"]), float(stats["growth_mb"]), proc.stderr


STREAMED = {
    "experiment analyze": ["experiment", "analyze", "{rec}", "--json"],
    "experiment fit": ["experiment", "fit", "{rec}", "--json"],
    "calibrate turntable": ["calibrate", "{rec}", "--method", "turntable", "--json"],
    "compensate": ["compensate", "{rec}", "--calibration", "{cal}", "--out", "{out}", "--force"],
    "decode --summary": ["decode", "{frames}", "--summary"],
    "decode --json": ["decode", "{frames}", "--json"],
}


@pytest.mark.parametrize("name", list(STREAMED))
def test_a_streamed_command_does_not_grow_with_its_file(name: str, files: dict[str, Path]) -> None:
    growth = {}
    for size in ("short", "long"):
        args = [
            a.format(
                rec=files[size],
                cal=files["cal"],
                out=files["dir"] / f"comp-{size}.parquet",
                frames=files[f"frames_{size}"],
            )
            for a in STREAMED[name]
        ]
        code, growth[size], err = _growth(args)
        assert code == 0, err[-2000:]
    extra_mb = (LONG_ROWS - SHORT_ROWS) * ROW_BYTES / 2**20  # what holding the rest would take
    print(
        f"{name}: growth {growth['short']:.1f} MB -> {growth['long']:.1f} MB (+{extra_mb:.0f} MB held)"
    )
    assert growth["long"] - growth["short"] < STREAM_SLACK_MB < extra_mb


HELD = {
    "calibrate six-position": ["calibrate", "{rec}", "--method", "six-position"],
    "calibrate multi-position": ["calibrate", "{rec}", "--method", "multi-position"],
    "calibrate turntable --temperature-degree": [
        "calibrate",
        "{rec}",
        "--method",
        "turntable",
        "--temperature-degree",
        "1",
    ],  # fmt: skip
    "characterize": ["characterize", "{rec}", "--rate", "100"],
}


@pytest.mark.parametrize("name", list(HELD))
def test_a_command_that_holds_its_file_refuses_twice_its_budget(
    name: str, files: dict[str, Path]
) -> None:
    budget = LONG_ROWS // 2  # the long file is twice the budget
    args = [
        a.format(rec=files["long"], out=files["dir"] / f"report-{name[:3]}") for a in HELD[name]
    ]
    code, growth, err = _growth(args, env={"INCLINO_MAX_ROWS": str(budget)})
    lines = [ln for ln in err.splitlines() if ln.startswith("inclino: error:")]
    assert code == 2 and len(lines) == 1 and f"more than {budget:,} rows" in lines[0], err[-2000:]
    held_mb = budget * ROW_BYTES / 2**20
    print(f"{name}: refused after {growth:.1f} MB (the budget's rows take {held_mb:.0f} MB)")
    assert growth < 3 * held_mb + 60
