"""The output frame: encoder, ASCII form and the decoder's counters on known streams."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from inclino.firmware.frame import (
    FRAME_SIZE,
    Frame,
    FrameDecoder,
    crc16_ccitt,
    decode_stream,
    encode_ascii,
    encode_frame,
)
from inclino.flags import TiltFlag


def _frame(seq: int = 0, **kw: float) -> Frame:
    base = {
        "pitch_deg": 12.5,
        "roll_deg": -170.25,
        "sigma_pitch_deg": 0.0573,
        "sigma_roll_deg": 0.1146,
    }
    base.update(kw)
    return Frame(
        seq,
        1000 * seq,
        base["pitch_deg"],
        base["roll_deg"],
        base["sigma_pitch_deg"],
        base["sigma_roll_deg"],
        int(TiltFlag.NEAR_SINGULAR),
        16,
    )


f32 = st.floats(width=32, allow_nan=True, allow_infinity=True)
frames = st.builds(
    Frame,
    seq=st.integers(0, 65535),
    timestamp_us=st.integers(0, 2**32 - 1),
    pitch_deg=f32,
    roll_deg=f32,
    sigma_pitch_deg=f32,
    sigma_roll_deg=f32,
    flags=st.integers(0, 255),
    n_samples=st.integers(0, 65535),
)


def test_crc_check_value() -> None:
    # the CRC catalogue's check value of CRC-16/CCITT-FALSE (CRC-16/IBM-3740)
    assert crc16_ccitt(b"123456789") == 0x29B1
    assert crc16_ccitt(b"56789", crc16_ccitt(b"1234")) == 0x29B1


def test_binary_layout_byte_by_byte() -> None:
    fr = Frame(0xBEEF, 0x12345678, 12.5, -170.25, 0.0573, math.nan, 0x18, 64)
    b = encode_frame(fr)
    assert len(b) == FRAME_SIZE == 30
    assert b[:4] == bytes([0xA5, 0x5A, 0x01, 0x18])
    assert b[4:6] == bytes([0xEF, 0xBE]) and b[6:10] == bytes([0x78, 0x56, 0x34, 0x12])
    assert b[10:14] == bytes([0x00, 0x00, 0x48, 0x41])  # 12.5f
    assert b[22:26] == bytes([0x00, 0x00, 0xC0, 0x7F])  # canonical quiet NaN
    assert b[26:28] == bytes([64, 0])
    assert struct.unpack("<H", b[28:])[0] == crc16_ccitt(b[2:28])


def test_ascii_line() -> None:
    fr = Frame(48879, 305419896, 12.5, -170.25, 0.0573, math.nan, 0x18, 64)
    line = encode_ascii(fr)
    body = b"INCL,48879,305419896,12.5000,-170.2500,0.05730,nan,18,64"
    assert line == b"$" + body + b"*" + f"{crc16_ccitt(body):04X}".encode() + b"\r\n"


def test_ascii_rounding_is_half_to_even_in_float32() -> None:
    # 0.03125 * 1e4 = 312.5 -> 312, 0.09375 * 1e4 = 937.5 -> 938; tiny negatives lose the sign
    line = encode_ascii(Frame(1, 2, 0.03125, 0.09375, -0.000004, 1e12, 0, 1))
    assert line.startswith(b"$INCL,1,2,0.0312,0.0938,0.00000,inf,00,1*")


def test_nan_is_canonical_whatever_its_bits() -> None:
    neg_nan = struct.unpack("<f", struct.pack("<I", 0xFFC00001))[0]
    assert encode_frame(_frame(pitch_deg=neg_nan)) == encode_frame(_frame(pitch_deg=math.nan))


def test_out_of_range_fields_are_refused() -> None:
    with pytest.raises(ValueError):
        encode_frame(Frame(65536, 0, 0.0, 0.0, 0.0, 0.0, 0, 1))
    with pytest.raises(ValueError):
        encode_frame(Frame(0, 0, 0.0, 0.0, 0.0, 0.0, 256, 1))


@given(frames)
@settings(max_examples=200, deadline=None)
def test_binary_round_trip(fr: Frame) -> None:
    (got,), stats = decode_stream(encode_frame(fr))
    assert encode_frame(got) == encode_frame(fr) and stats.frames == 1
    for a, b in ((got.pitch_deg, fr.pitch_deg), (got.sigma_roll_deg, fr.sigma_roll_deg)):
        assert (math.isnan(a) and math.isnan(b)) or a == b


@given(frames)
@settings(max_examples=200, deadline=None)
def test_ascii_round_trip_to_the_printed_digits(fr: Frame) -> None:
    (got,), stats = decode_stream(encode_ascii(fr))
    assert stats.ascii_frames == 1
    assert (got.seq, got.timestamp_us, got.flags, got.n_samples) == (
        fr.seq,
        fr.timestamp_us,
        fr.flags,
        fr.n_samples,
    )
    assert encode_ascii(got) == encode_ascii(fr)  # the printed digits are a fixed point
    if math.isfinite(fr.pitch_deg) and abs(fr.pitch_deg) < 1e5:
        assert (
            abs(got.pitch_deg - fr.pitch_deg)
            <= 0.5e-4
            + 1e-9 * abs(fr.pitch_deg)
            + abs(float(np.spacing(np.float32(fr.pitch_deg * 1e4)))) * 1e-4
        )


def test_dropped_sequence_numbers_and_wrap() -> None:
    seqs = [65533, 65534, 65535, 0, 1, 4, 5, 5, 9]
    data = b"".join(encode_frame(_frame(s % 65536)) for s in seqs)
    frames, stats = decode_stream(data)
    assert [f.seq for f in frames] == seqs
    assert stats.dropped_frames == 2 + 3  # 2, 3 and 6, 7, 8
    assert stats.sequence_restarts == 1  # the repeated 5
    assert stats.crc_failures == 0 and stats.bytes_discarded == 0


def test_both_forms_of_every_block_drop_nothing() -> None:
    data = b"".join(encode_frame(_frame(s)) + encode_ascii(_frame(s)) for s in range(5))
    frames, stats = decode_stream(data)
    assert stats.binary_frames == stats.ascii_frames == 5
    assert stats.dropped_frames == 0 and stats.sequence_restarts == 0


def test_alternating_forms_share_one_sequence() -> None:
    # binary for even numbers, ASCII for odd ones, back to back: one stream, nothing dropped
    enc = [encode_ascii if s % 2 else encode_frame for s in range(10)]
    frames, stats = decode_stream(b"".join(e(_frame(s)) for s, e in enumerate(enc)))
    assert [f.seq for f in frames] == list(range(10))
    assert stats.binary_frames == stats.ascii_frames == 5
    assert stats.dropped_frames == 0 and stats.sequence_restarts == 0


def test_a_mixed_stream_counts_each_lost_number_once() -> None:
    # 3 and 6, 7 lost; 4 came in both forms; 5 in ASCII only: 3 numbers dropped
    parts = [
        encode_frame(_frame(0)),
        encode_ascii(_frame(1)),
        encode_frame(_frame(2)),
        encode_frame(_frame(4)),
        encode_ascii(_frame(4)),
        encode_ascii(_frame(5)),
        encode_frame(_frame(8)),
        encode_frame(_frame(8)),  # the same form again: a repeat, counted as a restart
    ]
    frames, stats = decode_stream(b"".join(parts))
    assert [f.seq for f in frames] == [0, 1, 2, 4, 4, 5, 8, 8]
    assert stats.dropped_frames == 3 and stats.sequence_restarts == 1


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(st.booleans(), st.sampled_from(["binary", "ascii", "both"])),
        min_size=1,
        max_size=60,
    )
)
def test_dropped_counts_each_missing_number_once_whatever_the_forms(
    plan: list[tuple[bool, str]],
) -> None:
    # number k is sent (in one form, the other, or both in a row) or lost
    data = b""
    sent = []
    for k, (kept, form) in enumerate(plan):
        if not kept:
            continue
        sent.append(k)
        if form in ("binary", "both"):
            data += encode_frame(_frame(k))
        if form in ("ascii", "both"):
            data += encode_ascii(_frame(k))
    _, stats = decode_stream(data)
    want = (sent[-1] - sent[0] + 1 - len(sent)) if sent else 0
    assert stats.dropped_frames == want and stats.sequence_restarts == 0


def test_a_corrupted_frame_counts_one_crc_failure() -> None:
    good = [encode_frame(_frame(s)) for s in range(3)]
    bad = bytearray(good[1])
    bad[12] ^= 0x10
    frames, stats = decode_stream(good[0] + bytes(bad) + good[2])
    assert [f.seq for f in frames] == [0, 2]
    assert stats.crc_failures == 1 and stats.dropped_frames == 1
    assert stats.bytes_discarded == FRAME_SIZE


def test_ascii_crc_failure_and_malformed_lines() -> None:
    line = bytearray(encode_ascii(_frame(1)))
    line[12] = ord("9") if line[12] != ord("9") else ord("8")
    junk = b"$INCL,no star here\r\n" + b"$INCL," + b"x" * 200
    frames, stats = decode_stream(bytes(line) + junk + encode_ascii(_frame(2)))
    assert [f.seq for f in frames] == [2]
    assert stats.crc_failures == 1 and stats.malformed == 2


def test_feeding_byte_by_byte_gives_the_same_frames() -> None:
    data = (
        b"\x00\xa5"
        + b"".join(encode_frame(_frame(s)) + encode_ascii(_frame(s + 100)) for s in range(4))
        + b"\xa5\x5a\x01"
    )
    whole, st_whole = decode_stream(data)
    dec = FrameDecoder()
    pieces = []
    for i in range(len(data)):
        pieces += dec.feed(data[i : i + 1])
    pieces += dec.finish()
    assert [encode_frame(f) for f in pieces] == [encode_frame(f) for f in whole]
    assert dec.stats == st_whole
    assert st_whole.truncated == 1 and st_whole.bytes_discarded == 5


def test_long_garbage_is_scanned_in_linear_time() -> None:
    # a megabyte without a sync word, then a frame: found, and every byte before it counted
    data = bytes(1 << 20) + encode_frame(_frame(7))
    frames, stats = decode_stream(data)
    assert [f.seq for f in frames] == [7] and stats.bytes_discarded == 1 << 20
