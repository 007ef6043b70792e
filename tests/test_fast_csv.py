"""The CSV reader's fast path (clean chunks parsed straight to float64) against its
reference (every chunk parsed as strings and checked cell by cell), on random files with
every documented oddity: metadata and comment lines, blank lines, CRLF and lone CR line
ends, a BOM, wrong field counts, non-numeric, empty, NaN and 'nan(1)' cells, invalid UTF-8,
quoted numbers, unknown columns and a last line without its newline."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import inclino.io.recording as recording
from inclino.errors import InputError

CELLS = [
    "0",
    "1",
    "-0.5",
    "1e-3",
    ".5",
    "1.",
    "+1",
    " 1 ",
    "abc",
    "",
    "nan",
    "NaN",
    "nan(1)",
    "inf",
    "-inf",
    '"0.2"',
    "1\xa0",
    "\x0b1",
    "0x1",
    "1e400",
    "9.81",
    "0.99",
    "1.0",
]
HEADERS = ["position,ref_pitch_deg,ref_roll_deg,ax,ay,az", "t,ax,ay,az", "ax,ay,extra,az"]


def _line(rng: np.random.Generator, ncols: int) -> str:
    r = rng.random()
    if r < 0.03:
        return ""
    if r < 0.06:
        return "# comment: x"
    if r < 0.08:
        return "   "
    if r < 0.09:
        return "\t# c"
    k = ncols if rng.random() > 0.05 else int(rng.choice([ncols - 1, ncols + 1]))
    vals = []
    for j in range(k):
        if rng.random() < 0.9:
            vals.append(
                repr(float(np.round(rng.normal(0.3, 0.4), 4))) if j else str(rng.integers(0, 3))
            )
        else:
            vals.append(str(rng.choice(CELLS)))
    return ",".join(vals)


def _file(rng: np.random.Generator, clean: bool) -> bytes:
    hdr = str(rng.choice(HEADERS))
    nl = str(rng.choice(["\n", "\r\n", "\r"], p=[0.6, 0.3, 0.1]))
    lines = ["# unit: g", "# protocol: x", hdr]
    ncols = hdr.count(",") + 1
    for _ in range(int(rng.integers(0, 200))):
        lines.append(
            _line(rng, ncols)
            if not clean or rng.random() < 0.01
            else ",".join(repr(float(x)) for x in np.round(rng.normal(0.3, 0.4, ncols), 6))
        )
    text = nl.join(lines) + (nl if rng.random() < 0.7 else "")
    data = text.encode()
    if rng.random() < 0.1:
        data = b"\xef\xbb\xbf" + data
    if rng.random() < 0.1:
        i = int(rng.integers(len(data) // 2, len(data)))
        data = data[:i] + bytes([int(rng.choice([0xFF, 0xE2, 0x0D, 0x0A, 0x2C, 0x22]))]) + data[i:]
    return data


def _read(path: Path, **kw: Any) -> Any:
    try:
        return [
            (
                c.accel.tolist(),
                c.row.tolist(),
                None if c.t is None else c.t.tolist(),
                None if c.ref_pitch_deg is None else c.ref_pitch_deg.tolist(),
                dict(c.skipped.counts),
                dict(c.skipped.first),
            )
            for c in recording.iter_recording(path, **kw)
        ]
    except InputError as exc:
        return str(exc)


@pytest.mark.filterwarnings("ignore:invalid value encountered in cast:RuntimeWarning")
@pytest.mark.parametrize("clean", [False, True])
def test_fast_csv_path_matches_the_string_path(
    tmp_path: Path, clean: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    rng = np.random.default_rng(11 + clean)
    path = tmp_path / "r.csv"
    for _ in range(60):
        path.write_bytes(_file(rng, clean))
        kw: dict[str, Any] = dict(
            chunk_rows=int(rng.choice([1, 3, 7, 64, 65536])), check_unit=bool(rng.random() < 0.3)
        )
        if rng.random() < 0.3:
            kw["full_scale_g"] = 1.0
        fast = _read(path, **kw)
        monkeypatch.setattr(recording, "_CSV_TYPED", False)
        slow = _read(path, **kw)
        monkeypatch.setattr(recording, "_CSV_TYPED", True)
        assert fast == slow, path.read_bytes()[:300]


def test_blocks_split_lines_nowhere(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Blocks of a few bytes: every line end (\\r\\n split across blocks too) is found."""
    text = (
        "# unit: g\r\nax,ay,az\r\n"
        + "".join(f"0.{i},0.0,1.0" + ("\r\n" if i % 3 else "\r") for i in range(1, 40))
        + "# end\r\n\r\n"
    )
    path = tmp_path / "r.csv"
    path.write_bytes(text.encode())
    want = _read(path, chunk_rows=5)
    for block in (1, 2, 3, 5, 17):
        monkeypatch.setattr(recording, "_CSV_BLOCK_BYTES", block)
        assert _read(path, chunk_rows=5) == want
    rows = [r for c in want for r in c[1]]
    assert rows == list(range(3, 42))  # the file's own line numbers


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_chunks_without_skipped_rows_are_still_arrays_of_their_own(
    tmp_path: Path, suffix: str
) -> None:
    """A chunk with no skipped row is handed out without copies, yet each of its arrays
    is writeable and shares memory with no other array of the stream."""
    path = tmp_path / f"r{suffix}"
    n = 300
    cols = {
        "t": np.arange(n) * 0.01,
        "position": np.arange(n) // 100,
        "ref_pitch_deg": np.zeros(n),
        "ref_roll_deg": np.zeros(n),
        "ax": np.full(n, 0.01),
        "ay": np.zeros(n),
        "az": np.ones(n),
    }
    with recording.RecordingWriter(path, columns=tuple(cols)) as w:
        w.write(cols)
    chunks = list(recording.iter_recording(path, chunk_rows=128))
    arrays = [
        getattr(c, name)
        for c in chunks
        for name in ("accel", "row", "t", "position", "ref_pitch_deg", "ref_roll_deg")
    ]
    assert all(a.flags.writeable for a in arrays)
    for i, a in enumerate(arrays):
        assert not any(np.shares_memory(a, b) for b in arrays[i + 1 :])
    joined = recording.Recording.concatenate(chunks)
    np.testing.assert_array_equal(joined.t, cols["t"])
    np.testing.assert_array_equal(joined.accel[:, 2], cols["az"])
