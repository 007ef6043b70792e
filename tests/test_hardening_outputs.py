"""One output guard for every command that writes (src/inclino/io/atomic.py): a command's
inputs are never written over, through links and '..'; folder outputs are swapped in whole;
--force is the same rule everywhere and is checked before any work; a replaced file keeps its
permissions; SIGTERM unwinds like Ctrl-C. Each test is a finding that once lost data."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
import tty
from pathlib import Path

import numpy as np
import pytest

from inclino.cli.main import main
from inclino.errors import InputError
from inclino.firmware.frame import Frame, encode_frame
from inclino.io.atomic import FOLDER_MARKER, atomic_folder, write_text_atomic

sys.path.insert(0, str(Path(__file__).resolve().parent))
from corpus.generate import baseline_turntable_csv  # noqa: E402


def _run(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".") and p.name != ".")


def _static_csv(path: Path, n: int = 4096, rate_hz: float = 50.0) -> Path:
    rng = np.random.default_rng(3)
    y = rng.normal(0.0, 1e-3, (n, 3))
    y[:, 2] += 1.0
    t = np.arange(n) / rate_hz
    rows = "\n".join(",".join(f"{v:.9g}" for v in (t[i], *y[i])) for i in range(n))
    path.write_text("# unit: g\nt,ax,ay,az\n" + rows + "\n")
    return path


# ------------------------------------------------------------------ inputs never written


def test_simulate_never_writes_over_its_protocol(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    proto = tmp_path / "p.csv"
    proto.write_text("# dwell_samples: 10\npitch_deg,roll_deg\n0,0\n30,0\n")
    link = tmp_path / "link.csv"
    link.symlink_to(proto)
    before = proto.read_bytes()
    for out in (proto, link, tmp_path / "sub" / ".." / "p.csv"):
        (tmp_path / "sub").mkdir(exist_ok=True)
        args = ("experiment", "simulate", "--protocol", proto, "--sensor", "paper", "--out", out)
        code, _, err = _run(capsys, *args, "--force")
        assert code == 2 and "is an input of this run" in err, err
        assert proto.read_bytes() == before


def test_simulate_needs_force_to_replace_a_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run.csv"
    out.write_text("my recording")
    args = ("experiment", "simulate", "--protocol", "paper-pitch", "--sensor", "paper")
    code, _, err = _run(capsys, *args, "--samples-per-position", "5", "--out", out)
    assert code == 2 and "already exists; use --force" in err and out.read_text() == "my recording"
    assert _run(capsys, *args, "--samples-per-position", "5", "--out", out, "--force")[0] == 0
    assert out.read_text().startswith("#")


def test_analyze_out_never_replaces_the_folder_that_holds_its_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    an = tmp_path / "an"
    an.mkdir()
    rec = an / "fig8.csv"
    rec.write_text(baseline_turntable_csv())
    before = rec.read_bytes()
    for out in (an, tmp_path / "an" / "x" / ".."):
        code, _, err = _run(capsys, "experiment", "analyze", rec, "--out", out, "--force")
        assert code == 2 and "an input of this run" in err, err
        assert rec.read_bytes() == before
    # through a link to the folder
    (tmp_path / "alias").symlink_to(an)
    code, _, err = _run(capsys, "experiment", "analyze", rec, "--out", tmp_path / "alias")
    assert code == 2 and "an input of this run" in err and rec.read_bytes() == before


@pytest.mark.parametrize("which", ["part", "sections"])
def test_characterize_never_replaces_its_part_or_sections(
    which: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rec = _static_csv(tmp_path / "static.csv")
    o1 = tmp_path / "o1"
    assert _run(capsys, "characterize", rec, "--name", "mine", "--out", o1)[0] == 0
    if which == "part":
        target = o1 / "mine.toml"
        extra: tuple[object, ...] = ("--part", target, "--name", "mine")
    else:
        target = o1 / "characterization.json"
        target.write_text(json.dumps({"all": {"start": 0, "end": 4096}}))
        extra = ("--sections", target)
    before = target.read_bytes()
    code, _, err = _run(capsys, "characterize", rec, *extra, "--out", o1, "--force")
    assert code == 2 and "an input of this run" in err, err
    assert target.read_bytes() == before


# ------------------------------------------------------------------ folders swapped whole


def test_an_interrupted_folder_output_leaves_the_old_set(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    rec = tmp_path / "rec.csv"
    rec.write_text(baseline_turntable_csv())
    out = tmp_path / "figs"
    assert _run(capsys, "experiment", "analyze", rec, "--out", out)[0] == 0
    old = {p.name: p.read_bytes() for p in out.iterdir()}
    assert FOLDER_MARKER in old and "positions.json" in old

    import inclino.cli.experiment as cli_experiment

    def interrupted(path: Path, *a: object, **k: object) -> Path:
        raise KeyboardInterrupt  # Ctrl-C after the figures, before positions.json

    monkeypatch.setattr(cli_experiment, "write_text_atomic", interrupted)
    code, _, _ = _run(capsys, "experiment", "analyze", rec, "--sensor", "paper", "--out", out,
                      "--force")  # fmt: skip
    assert code == 130
    assert {p.name: p.read_bytes() for p in out.iterdir()} == old  # the old set, whole
    assert _hidden(tmp_path) == []


def test_force_replaces_a_folder_whole_and_only_an_inclino_one(tmp_path: Path) -> None:
    out = tmp_path / "set"
    with atomic_folder(out) as tmp:
        (tmp / "a.csv").write_text("1")
        (tmp / "b.csv").write_text("1")
    with pytest.raises(InputError, match="not empty; use --force"):
        with atomic_folder(out):
            pass
    with atomic_folder(out, force=True) as tmp:
        (tmp / "a.csv").write_text("2")
    assert sorted(p.name for p in out.iterdir()) == [FOLDER_MARKER, "a.csv"]  # no stale b.csv
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("years of work")
    with pytest.raises(InputError, match="inclino did not write"):
        with atomic_folder(mine, force=True):
            pass
    assert (mine / "thesis.tex").read_text() == "years of work" and _hidden(tmp_path) == []


def test_report_never_replaces_a_users_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    u = tmp_path / "U"
    u.mkdir()
    (u / "report.html").write_text("my own page")
    (u / "notes.txt").write_text("mine")
    args = ("report", "--bias", "0.012", "--noise", "0.001", "--out", u)
    code, _, err = _run(capsys, *args)
    assert code == 2 and "use --force" in err
    code, _, err = _run(capsys, *args, "--force")
    assert code == 2 and "inclino did not write" in err
    assert (u / "report.html").read_text() == "my own page" and (u / "notes.txt").exists()


def test_paper_refuses_before_computing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import inclino.paper

    def no_work(*a: object, **k: object) -> None:
        raise AssertionError("the figures were computed before the output was checked")

    out = tmp_path / "paper"
    out.mkdir()
    (out / "fig3.png").write_text("an earlier figure")
    monkeypatch.setattr(inclino.paper, "paper_study", no_work)
    code, _, err = _run(capsys, "paper", "--out", out)
    assert code == 2 and "use --force" in err


@pytest.mark.parametrize("cmd", ["demo", "characterize", "simulate", "analyze", "fit", "live"])
def test_every_writing_command_has_the_same_force_option(cmd: str) -> None:
    from click.testing import CliRunner

    from inclino.cli.main import cli

    args = {"simulate": ["experiment", "simulate"], "analyze": ["experiment", "analyze"],
            "fit": ["experiment", "fit"]}.get(cmd, [cmd])  # fmt: skip
    res = CliRunner().invoke(cli, [*args, "--help"])
    assert "--force" in res.output and "never an input" in " ".join(res.output.split())


# ------------------------------------------------------------------ permissions, signals


def test_force_over_a_0600_file_keeps_0600(tmp_path: Path) -> None:
    out = tmp_path / "cal.json"
    out.write_text("old")
    out.chmod(0o600)
    write_text_atomic(out, "new", force=True)
    assert out.read_text() == "new" and (out.stat().st_mode & 0o777) == 0o600


def test_sigterm_is_handled_like_ctrl_c_and_leaves_no_temporary(tmp_path: Path) -> None:
    out = tmp_path / "big.csv"
    cmd = [sys.executable, "-m", "inclino.cli.main", "experiment", "simulate", "--protocol",
           "paper-roll", "--sensor", "paper", "--samples-per-position", "200000", "--out",
           str(out)]  # fmt: skip
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE) as child:
        deadline = time.monotonic() + 120
        while not _hidden(tmp_path) and time.monotonic() < deadline and child.poll() is None:
            time.sleep(0.02)
        assert _hidden(tmp_path), "the run never started writing"
        child.send_signal(signal.SIGTERM)
        _, err = child.communicate(timeout=60)
    assert child.returncode == 143, err
    assert b"Traceback" not in err and b"terminated" in err
    assert not out.exists() and _hidden(tmp_path) == []


# ------------------------------------------------------------------ decode keeps its frames


def test_decode_keeps_the_frames_when_the_device_goes_away(
    capsys: pytest.CaptureFixture[str],
) -> None:
    pytest.importorskip("serial")
    master, slave = os.openpty()
    tty.setraw(slave)
    data = b"".join(encode_frame(Frame(s, 1000 * s, 1.0, 2.0, 0.01, 0.02, 0, 16)) for s in range(5))
    name = os.ttyname(slave)
    os.close(slave)

    def device() -> None:  # sends five frames, then is unplugged
        time.sleep(0.5)
        os.write(master, data)
        time.sleep(0.5)
        os.close(master)

    t = threading.Thread(target=device)
    t.start()
    try:
        code, out, err = _run(capsys, "decode", "--port", name, "--json")
    finally:
        t.join()
    doc = json.loads(out)
    assert [f["seq"] for f in doc["frames"]] == [0, 1, 2, 3, 4], err
    assert "port_lost" in doc and "went away" in err and code == 0
