"""Coverage-guided fuzz target (atheris) for the output-frame decoder, :mod:`inclino.firmware.frame`.

Run: ``make fuzz`` (every target for FUZZ_SECONDS), or
``python fuzz/fuzz_decoder.py [libFuzzer flags, e.g. -runs=5000 -max_total_time=60]``.

Each input is split in three by its first bytes: garbage before, the fields of one frame,
garbage after. The properties checked on every input:

1. No exception, whatever the bytes.
2. Chunking does not matter: the stream fed whole, and fed in pieces cut where the input
   says, gives the same frames and the same counters.
3. A valid frame (binary or ASCII, fields chosen by the input) between any garbage is
   found: a corrupted candidate before it costs one byte, never the frame behind it.

The CRC-16 makes a random frame pass by chance with probability 2^-16, so property 3 builds
its frame from the input's fields instead of waiting for the fuzzer to guess a CRC.
"""

from __future__ import annotations

import struct
import sys
import warnings
from pathlib import Path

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

    with atheris.instrument_imports(include=["inclino.firmware.frame"]):
        from inclino.firmware.frame import Frame, FrameDecoder, encode_ascii, encode_frame
else:
    from inclino.firmware.frame import Frame, FrameDecoder, encode_ascii, encode_frame


def _decode(pieces: list[bytes]) -> tuple[list[Frame], object]:
    dec = FrameDecoder()
    frames: list[Frame] = []
    for p in pieces:
        frames += dec.feed(p)
    frames += dec.finish()
    return frames, dec.stats


def _frame_from(fields: bytes) -> Frame:
    raw = (fields + bytes(26))[:26]
    seq, t, p, r, sp, sr, flags, n = struct.unpack("<HIffffHH", raw)
    return Frame(
        seq=seq,
        timestamp_us=t,
        pitch_deg=p,
        roll_deg=r,
        sigma_pitch_deg=sp,
        sigma_roll_deg=sr,
        flags=flags & 0xFF,
        n_samples=n,
    )


def check(data: bytes) -> None:
    """The properties above on one input (raises AssertionError on a finding)."""
    if len(data) < 3:
        _decode([data])
        return
    n_before, n_after, cut = data[0], data[1], data[2]
    body = data[3:]
    before, fields, after = (
        body[:n_before],
        body[n_before : n_before + 26],
        body[n_before + 26 : n_before + 26 + n_after],
    )
    # 1 and 2 on the raw input.
    whole_frames, whole_stats = _decode([body])
    step = max(1, cut)
    pieces = [body[i : i + step] for i in range(0, len(body), step)]
    split_frames, split_stats = _decode(pieces)
    # repr, not ==: a frame may carry NaN angles, and NaN != NaN
    assert list(map(repr, split_frames)) == list(map(repr, whole_frames)), (
        "chunking changed the frames"
    )
    assert split_stats == whole_stats, f"chunking changed the counters: {whole_stats} {split_stats}"
    # 3: a frame built from the input's fields, between its garbage.
    frame = _frame_from(fields)
    try:
        wire = encode_ascii(frame) if cut & 1 else encode_frame(frame)
    except ValueError:
        return  # a field the encoder refuses (e.g. an angle beyond the ASCII form)
    frames, _ = _decode([before + wire + after])
    encode = encode_ascii if cut & 1 else encode_frame
    assert any(encode(f) == wire for f in frames), (
        f"a valid frame was lost between garbage: {before!r} | {wire!r} | {after!r}"
    )


def write_seeds(folder: Path) -> None:
    """Put seed inputs (a few frames of each form, with garbage) into an empty folder."""
    folder.mkdir(parents=True, exist_ok=True)
    if any(folder.iterdir()):
        return
    for i in range(4):
        fr = Frame(
            seq=i,
            timestamp_us=1000 * i,
            pitch_deg=12.5 * i,
            roll_deg=-3.0,
            sigma_pitch_deg=0.01,
            sigma_roll_deg=0.02,
            flags=i,
            n_samples=16,
        )
        fields = struct.pack(
            "<HIffffHH",
            fr.seq,
            fr.timestamp_us,
            fr.pitch_deg,
            fr.roll_deg,
            fr.sigma_pitch_deg,
            fr.sigma_roll_deg,
            fr.flags,
            fr.n_samples,
        )
        garbage = b"\xa5\x5a$INCL,1,2*" * i
        stream = encode_frame(fr) + encode_ascii(fr) + garbage
        (folder / f"seed{i}").write_bytes(
            bytes([len(stream), len(garbage), 2 * i + 1]) + stream + fields + garbage
        )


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
