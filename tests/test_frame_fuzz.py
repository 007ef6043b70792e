"""Corrupted streams: bit flips, truncation, random bytes, and a pseudo-terminal standing in
for the serial port. The decoder must not crash and must recover every valid frame."""

from __future__ import annotations

import os
import threading
import time
import tty

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from inclino.firmware.frame import (
    FRAME_SIZE,
    Frame,
    FrameDecoder,
    decode_stream,
    encode_ascii,
    encode_frame,
)


def _frames(n: int, rng: np.random.Generator) -> list[Frame]:
    out = []
    for s in range(n):
        v = rng.uniform(-180, 180, 4)
        out.append(
            Frame(
                s,
                1000 * s,
                float(v[0] / 2),
                float(v[1]),
                abs(float(v[2])) / 1e3,
                abs(float(v[3])) / 1e3,
                int(rng.integers(0, 32)),
                16,
            )
        )
    return out


def _encoded(fr: Frame, ascii_form: bool) -> bytes:
    return encode_ascii(fr) if ascii_form else encode_frame(fr)


def _key(fr: Frame) -> tuple[str, int]:
    return fr.kind, fr.seq


def test_every_single_bit_flip_loses_only_its_frame() -> None:
    rng = np.random.default_rng(1)
    frs = _frames(3, rng)
    parts = [encode_frame(frs[0]), encode_ascii(frs[1]), encode_frame(frs[2])]
    stream = b"".join(parts)
    owner = np.repeat(np.arange(3), [len(p) for p in parts])
    for bit in range(8 * len(stream)):
        data = bytearray(stream)
        data[bit // 8] ^= 1 << (bit % 8)
        frames, stats = decode_stream(bytes(data))
        hit = int(owner[bit // 8])
        want = {
            (kind, frs[i].seq) for i, kind in enumerate(("binary", "ascii", "binary")) if i != hit
        }
        got = {_key(f) for f in frames}
        assert want <= got, (bit, got)
        assert len(frames) <= 3
        # the flipped frame is never returned with wrong content
        for f in frames:
            original = frs[f.seq]
            assert _encoded(f, f.kind == "ascii") == _encoded(original, f.kind == "ascii")


@given(st.data())
@settings(max_examples=150, deadline=None)
def test_garbage_between_frames_never_costs_a_frame(data: st.DataObject) -> None:
    n = data.draw(st.integers(1, 8))
    frs = _frames(n, np.random.default_rng(data.draw(st.integers(0, 2**32 - 1))))
    forms = data.draw(st.lists(st.booleans(), min_size=n, max_size=n))
    # garbage made of random bytes and of the decoder's own trigger bytes
    junk = st.lists(
        st.sampled_from(
            [b"\xa5", b"\x5a", b"\xa5\x5a", b"$", b"$INCL,", b"*", b"\n", b"\x00", b"\xff", b"\x01"]
        )
        | st.binary(max_size=8),
        max_size=12,
    ).map(b"".join)
    stream = b""
    for fr, asc in zip(frs, forms, strict=True):
        stream += data.draw(junk) + _encoded(fr, asc)
    stream += data.draw(junk)
    cut = data.draw(st.integers(1, 64))
    dec = FrameDecoder()
    got = []
    for i in range(0, len(stream), cut):
        got += dec.feed(stream[i : i + cut])
    got += dec.finish()
    want = [("ascii" if a else "binary", f.seq) for f, a in zip(frs, forms, strict=True)]
    # every valid frame is recovered, in order, and nothing else (a frame made of garbage
    # would need a matching CRC by chance)
    assert [_key(f) for f in got] == want


@given(st.binary(min_size=0, max_size=4096), st.integers(1, 512))
@settings(max_examples=200, deadline=None)
def test_random_bytes_never_crash(data: bytes, chunk: int) -> None:
    dec = FrameDecoder()
    for i in range(0, len(data), chunk):
        dec.feed(data[i : i + chunk])
    dec.finish()
    s = dec.stats
    assert s.bytes_discarded + FRAME_SIZE * s.binary_frames <= len(data)


def test_random_megabyte_yields_no_false_frames() -> None:
    rng = np.random.default_rng(7)
    noise = rng.integers(0, 256, 1 << 20, dtype=np.uint8).tobytes()
    frames, stats = decode_stream(noise)
    # a false binary frame needs the sync word, the version and the CRC by chance: 2^-40
    assert frames == [] and stats.bytes_discarded == len(noise)
    # ~16 sync words per MiB of noise fail their CRC
    assert stats.crc_failures + stats.malformed <= 64


def test_truncation_at_every_length() -> None:
    frs = _frames(4, np.random.default_rng(3))
    parts = [encode_frame(frs[0]), encode_ascii(frs[1]), encode_frame(frs[2]), encode_ascii(frs[3])]
    stream = b"".join(parts)
    ends = np.cumsum([len(p) for p in parts])
    for n in range(len(stream) + 1):
        frames, stats = decode_stream(stream[:n])
        complete = int(np.searchsorted(ends, n, side="right"))
        assert [f.seq for f in frames] == list(range(complete))
        if n not in ends and n > 0:
            assert stats.truncated + stats.bytes_discarded > 0


def test_a_frame_cut_short_then_a_whole_one() -> None:
    frs = _frames(3, np.random.default_rng(4))
    for cut in range(1, FRAME_SIZE):
        stream = encode_frame(frs[0]) + encode_frame(frs[1])[:cut] + encode_frame(frs[2])
        frames, stats = decode_stream(stream)
        assert [f.seq for f in frames] == [0, 2]
        assert stats.dropped_frames == 1


#: How long the pseudo-terminal test waits for its ~2 kB (it takes milliseconds when idle).
READ_DEADLINE_S = 60.0


def test_pseudo_terminal_as_the_serial_port() -> None:
    import serial  # pyserial, a dependency

    master, slave = os.openpty()
    tty.setraw(slave)  # no line discipline between the "UART" and the decoder
    name = os.ttyname(slave)
    frs = _frames(50, np.random.default_rng(5))
    stream = b"".join(b"\xa5\x00junk" + _encoded(f, i % 3 == 0) for i, f in enumerate(frs))

    def write() -> None:
        view = memoryview(stream)
        for i in range(0, len(view), 37):  # odd-sized writes, as a UART driver delivers them
            os.write(master, view[i : i + 37])

    # Read until every byte written has arrived, or a generous deadline: a read that times
    # out empty (a loaded machine may starve the writer for longer than one read's timeout)
    # is not the end of the stream.
    port = serial.Serial(name, baudrate=115200, timeout=0.2)
    try:
        writer = threading.Thread(target=write)
        writer.start()
        dec = FrameDecoder()
        got: list[Frame] = []
        received = 0
        deadline = time.monotonic() + READ_DEADLINE_S
        while received < len(stream) and time.monotonic() < deadline:
            chunk = port.read(min(256, len(stream) - received))
            received += len(chunk)
            got += dec.feed(chunk)
        writer.join()
        assert received == len(stream), f"{received} of {len(stream)} bytes in {READ_DEADLINE_S} s"
        got += dec.finish()
    finally:
        port.close()
        os.close(master)
        os.close(slave)
    assert [f.seq for f in got] == list(range(50))
    # nothing mangled by the terminal layer: only the 6 junk bytes before each frame are lost
    assert dec.stats.crc_failures == 0 and dec.stats.bytes_discarded == 6 * 50
