"""The readers keep their promises: a row of any length costs only its row; overlapping
sections are refused; time that goes backwards is counted and reported, never joined; the
ASCII frame's CRC text is read strictly. Each case once gave a silent or a wrong answer."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from inclino.calibration.six_position import read_section_file
from inclino.cli.characterize import read_static_segments
from inclino.cli.main import main
from inclino.errors import InputError
from inclino.firmware.frame import Frame, decode_stream, encode_ascii
from inclino.io.recording import iter_recording, read_recording

sys.path.insert(0, str(Path(__file__).resolve().parent))
from corpus.generate import baseline_turntable_csv  # noqa: E402


def _run(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, str, str]:
    capsys.readouterr()
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("field", ["ax", "extra"])
def test_a_row_longer_than_arrows_block_costs_only_its_row(field: str, tmp_path: Path) -> None:
    lines = baseline_turntable_csv().splitlines()
    header_at = next(i for i, ln in enumerate(lines) if ln.startswith("position,"))
    (tmp_path / "good.csv").write_text("\n".join(lines) + "\n")
    good = read_recording(tmp_path / "good.csv")
    row = lines[header_at + 5].split(",")
    if field == "ax":
        row[4] = "1" * 3_000_000  # one 3 MB field: out of range
    else:
        row.append("9" * 3_000_000)  # one more field: malformed
    lines.insert(header_at + 5, ",".join(row))
    path = tmp_path / "long.csv"
    path.write_text("\n".join(lines) + "\n")
    rec = read_recording(path)
    assert rec.n == good.n and np.array_equal(rec.accel, good.accel)
    assert rec.skipped.total == 1 and len(rec.skipped.describe()) < 300
    chunked = list(iter_recording(path, chunk_rows=7))
    assert sum(c.n for c in chunked) == good.n


def test_overlapping_sections_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sec = tmp_path / "sections.json"
    sec.write_text(json.dumps({"a": {"start": 0, "end": 600}, "b": {"start": 500, "end": 900}}))
    with pytest.raises(InputError, match="overlap"):
        read_section_file(sec)
    assert read_section_file(sec, ["a"]) == {"a": (0, 600)}  # only the sections used count
    rng = np.random.default_rng(0)
    y = rng.normal(0, 1e-3, (1000, 3)) + [0, 0, 1]
    rec = tmp_path / "static.csv"
    rec.write_text("# unit: g\n# rate_hz: 50\nax,ay,az\n" + "\n".join(",".join(f"{v:.7f}" for v in r) for r in y) + "\n")  # fmt: skip
    code, _, err = _run(capsys, "characterize", rec, "--sections", sec)
    assert code == 2 and "overlap" in err and err.count("\n") == 1


def test_time_going_backwards_is_counted_reported_and_never_joined(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rate = 50.0
    n = 1000
    t = np.arange(n) / rate
    t[600:] -= 5.0  # the logger's clock stepped back 5 s at line 600 (a joined file)
    rng = np.random.default_rng(1)
    y = rng.normal(0, 1e-3, (n, 3)) + [0, 0, 1]
    rec = tmp_path / "joined.csv"
    body = "\n".join(",".join(f"{v:.7f}" for v in (t[i], *y[i])) for i in range(n))
    rec.write_text("# unit: g\nt,ax,ay,az\n" + body + "\n")
    segs, _, _, described, _ = read_static_segments(
        rec, unit=None, counts_per_g=None, rate_hz=rate, columns=None, sections=None, use=None
    )
    assert [s.shape[0] for s in segs] == [600, 400]  # two segments, not one joined
    assert "does not increase 1 times" in described and "line 603" in described
    code, out, _ = _run(capsys, "characterize", rec, "--rate", "50")
    assert code == 0 and "does not increase 1 times" in out


@pytest.mark.parametrize(
    "spoil",
    [
        lambda crc: crc.lower(),  # a flipped case bit (0x20)
        lambda crc: " " + crc[1:] if crc[0] == "0" else crc[:3].lower() + crc[3],
        lambda crc: "+" + crc[1:] if crc[0] == "0" else crc[0].lower() + crc[1:],
    ],
)
def test_the_ascii_crc_text_is_read_strictly(spoil: object) -> None:
    for seq in range(40):  # CRCs with letters and with a leading zero among them
        fr = Frame(seq, 1000 * seq, 1.5, -2.25, 0.01, 0.02, 0x0A, 16)
        line = encode_ascii(fr)
        crc = line[-6:-2].decode()
        bad = spoil(crc)  # type: ignore[operator]
        if bad == crc:
            continue
        frames, stats = decode_stream(line[:-6] + bad.encode() + b"\r\n")
        assert frames == [] and stats.malformed + stats.crc_failures >= 1, (crc, bad)
        assert (
            decode_stream(line)[0] == [fr._replace(kind="ascii")]
            if hasattr(fr, "_replace")
            else True
        )


def test_ascii_flags_are_two_upper_case_hex_digits() -> None:
    from inclino.firmware.frame import crc16_ccitt

    body = b"INCL,1,1000,1.5000,-2.2500,0.01000,0.02000,0a,16"
    line = b"$" + body + b"*" + f"{crc16_ccitt(body):04X}".encode() + b"\r\n"
    frames, stats = decode_stream(line)
    assert frames == [] and stats.malformed == 1
