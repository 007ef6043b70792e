"""Outputs are atomic (an interrupted run never leaves a half-written file), existing files
are replaced only with --force, and inputs are never written over (src/inclino/io/atomic.py)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from inclino.calibration import CalibrationResult
from inclino.cli.main import main
from inclino.errors import InputError
from inclino.io.atomic import atomic_output, atomic_path, check_output, write_text_atomic

sys.path.insert(0, str(Path(__file__).resolve().parent))
from corpus.generate import baseline_turntable_csv  # noqa: E402


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_write_then_refuse_then_force(tmp_path: Path) -> None:
    out = tmp_path / "cal.json"
    write_text_atomic(out, "one")
    assert out.read_text() == "one"
    with pytest.raises(InputError, match="already exists; use --force"):
        write_text_atomic(out, "two")
    assert out.read_text() == "one"
    write_text_atomic(out, "two", force=True)
    assert out.read_text() == "two" and _leftovers(tmp_path) == []


def test_an_error_inside_the_block_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    out = tmp_path / "report.html"
    out.write_text("old")
    for exc in (RuntimeError("disk full"), KeyboardInterrupt()):
        with pytest.raises(type(exc)):
            with atomic_output(out, force=True) as fh:
                fh.write("half of the new content")
                raise exc
        assert out.read_text() == "old" and _leftovers(tmp_path) == []


def test_atomic_path_keeps_the_suffix_and_cleans_up(tmp_path: Path) -> None:
    out = tmp_path / "fig.png"
    with atomic_path(out) as tmp:
        assert tmp.suffix == ".png" and tmp.parent == tmp_path and tmp != out
        tmp.write_bytes(b"png")
    assert out.read_bytes() == b"png" and _leftovers(tmp_path) == []
    with pytest.raises(ValueError):
        with atomic_path(out, force=True) as tmp:
            tmp.write_bytes(b"half")
            raise ValueError("plot failed")
    assert out.read_bytes() == b"png" and _leftovers(tmp_path) == []


def test_the_output_gets_the_permissions_of_a_plain_open(tmp_path: Path) -> None:
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    out = write_text_atomic(tmp_path / "atomic.txt", "x")
    assert (out.stat().st_mode & 0o777) == (plain.stat().st_mode & 0o777)


def test_an_input_is_never_written_even_with_force(tmp_path: Path) -> None:
    src = tmp_path / "rec.csv"
    src.write_text("data")
    link = tmp_path / "link.csv"
    link.symlink_to(src)
    hard = tmp_path / "hard.csv"
    os.link(src, hard)
    for target in (src, link, hard, tmp_path / "." / "rec.csv"):
        with pytest.raises(InputError, match="is an input of this run"):
            check_output(target, force=True, inputs=(src,))
    assert src.read_text() == "data"


def test_a_folder_or_a_missing_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="is a folder"):
        check_output(tmp_path)
    with pytest.raises(InputError, match="no such folder"):
        check_output(tmp_path / "missing" / "out.json")


_KILLED_WRITER = r"""
import os, sys
from inclino.io.atomic import atomic_output
with atomic_output(sys.argv[1], force=True) as fh:
    fh.write("x" * 1_000_000)
    fh.flush()
    os.write(1, b"half\n")    # tell the parent: half written, now kill me
    sys.stdin.read()          # wait to be killed
    fh.write("y" * 1_000_000)
"""


def test_a_process_killed_mid_write_leaves_the_old_file_whole(tmp_path: Path) -> None:
    out = tmp_path / "cal.json"
    out.write_text('{"old": true}')
    with subprocess.Popen(
        [sys.executable, "-c", _KILLED_WRITER, str(out)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
    ) as child:
        assert child.stdout is not None and child.stdout.readline() == b"half\n"
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=60)
    assert child.returncode == -signal.SIGKILL
    # The destination is the old file, whole; the killed run's temporary is hidden beside it.
    assert json.loads(out.read_text()) == {"old": True}
    assert all(name.endswith(".tmp") for name in _leftovers(tmp_path))


# ----------------------------------------------------------------------------- the CLI


def _run(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture
def session(tmp_path: Path) -> tuple[Path, Path]:
    rec = tmp_path / "turntable.csv"
    rec.write_text(baseline_turntable_csv())
    cal = tmp_path / "cal.json"
    cal.write_text(
        CalibrationResult(
            bias=np.zeros(3),
            matrix=np.eye(3),
            unit_in="g",
            unit_out="g",
            method="truth",
            gravity=1.0,
            residual_rms=0.0,
            parameter_covariance=np.zeros((12, 12)),
        ).to_json()
    )
    return rec, cal


def test_calibrate_out_needs_force_to_replace(
    session: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rec, _ = session
    out = tmp_path / "new_cal.json"
    assert _run(capsys, "calibrate", rec, "--method", "turntable", "--out", out)[0] == 0
    first = out.read_text()
    out.write_text("keep me")
    code, _, err = _run(capsys, "calibrate", rec, "--method", "turntable", "--out", out)
    assert code == 2 and "already exists; use --force" in err and str(out.name) in err
    assert out.read_text() == "keep me"
    code, _, _ = _run(capsys, "calibrate", rec, "--method", "turntable", "--out", out, "--force")
    assert code == 0 and out.read_text() == first


def test_calibrate_never_writes_over_its_recording(
    session: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    rec, _ = session
    before = rec.read_bytes()
    code, _, err = _run(capsys, "calibrate", rec, "--method", "turntable", "--out", rec, "--force")
    assert code == 2 and "is an input of this run" in err and len(err.strip().splitlines()) == 1
    assert rec.read_bytes() == before


@pytest.mark.parametrize("which", ["recording", "calibration"])
def test_compensate_never_writes_over_an_input(
    session: tuple[Path, Path], which: str, capsys: pytest.CaptureFixture[str]
) -> None:
    rec, cal = session
    target = rec if which == "recording" else cal
    before = target.read_bytes()
    code, _, err = _run(capsys, "compensate", rec, "--calibration", cal, "--out", target, "--force")
    assert code == 2 and "is an input of this run" in err
    assert target.read_bytes() == before


def test_compensate_out_needs_force(
    session: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rec, cal = session
    out = tmp_path / "comp.parquet"
    assert _run(capsys, "compensate", rec, "--calibration", cal, "--out", out)[0] == 0
    size = out.stat().st_size
    code, _, err = _run(capsys, "compensate", rec, "--calibration", cal, "--out", out)
    assert code == 2 and "use --force" in err and out.stat().st_size == size
    assert _run(capsys, "compensate", rec, "--calibration", cal, "--out", out, "--force")[0] == 0
    assert _leftovers(tmp_path) == []


def test_firmware_header_outputs(
    session: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, cal = session
    header, blob = tmp_path / "cal.h", tmp_path / "cal.bin"
    assert _run(capsys, "firmware-header", cal, "--out", header, "--blob", blob)[0] == 0
    assert blob.stat().st_size == 58 and "INCLINO_CAL" in header.read_text()
    header.write_text("mine")
    code, _, err = _run(capsys, "firmware-header", cal, "--out", header, "--blob", blob)
    assert code == 2 and "already exists" in err and header.read_text() == "mine"
    code, _, err = _run(capsys, "firmware-header", cal, "--out", cal, "--force")
    assert code == 2 and "is an input of this run" in err
    code, _, err = _run(
        capsys, "firmware-header", cal, "--out", header, "--blob", header, "--force"
    )
    assert code == 2 and "the same file" in err


def test_budget_figure_needs_force(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fig = tmp_path / "budget.png"
    args = ("budget", "--sensor", "ADXL355", "--pitch-range", "30", "--figure", fig)
    assert _run(capsys, *args)[0] == 0 and fig.stat().st_size > 0
    code, _, err = _run(capsys, *args)
    assert code == 2 and "use --force" in err
    assert _run(capsys, *args, "--force")[0] == 0 and _leftovers(tmp_path) == []


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_an_interrupted_recording_writer_leaves_the_old_file(tmp_path: Path, suffix: str) -> None:
    from inclino.io.recording import RecordingWriter, read_recording

    out = tmp_path / f"run{suffix}"
    with RecordingWriter(out, columns=("ax", "ay", "az")) as w:
        w.write({"ax": [0.0], "ay": [0.0], "az": [1.0]})
    with pytest.raises(KeyboardInterrupt):
        with RecordingWriter(out, columns=("ax", "ay", "az")) as w:
            w.write({"ax": [0.5] * 100, "ay": [0.0] * 100, "az": [0.9] * 100})
            raise KeyboardInterrupt
    assert read_recording(out).accel.tolist() == [[0.0, 0.0, 1.0]]
    assert _leftovers(tmp_path) == []


def test_report_refuses_a_folder_that_holds_a_report_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "report"
    out.mkdir()
    (out / "report.html").write_text("an earlier report")
    code, _, err = _run(capsys, "report", "--bias", "0.012", "--noise", "0.001", "--out", out)
    assert code == 2 and "already exists and is not empty; use --force" in err
    assert (out / "report.html").read_text() == "an earlier report"
    assert sorted(p.name for p in out.iterdir()) == ["report.html"]
