"""Property tests (Hypothesis) of the readers, the frame decoder and the JSON/TOML loaders.

What holds for every input: a loader answers with a value or an InputError (never another
exception, never a warning: pytest makes warnings errors); what it reads back is what was
written; a bad cell costs its row and is counted, never a silently wrong number.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from inclino.calibration import CalibrationResult
from inclino.calibration.six_position import SIX_POSITIONS, read_sections
from inclino.errors import InputError
from inclino.firmware.frame import Frame, FrameDecoder, decode_stream, encode_ascii, encode_frame
from inclino.io.jsonio import whole_count
from inclino.io.recording import Recording, iter_recording, read_recording, write_recording
from inclino.sensor.catalog import parse_catalog
from inclino.sensor.io import sensor_from_toml, sensor_to_toml
from inclino.sensor.model import SensorModel

SETTINGS = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

# ----------------------------------------------------------------------------- JSON values

json_scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(10**20), 10**20)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8)
)
json_values = st.recursive(
    json_scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)


def _valid_calibration() -> dict:
    cal = CalibrationResult(
        bias=np.array([0.01, -0.02, 0.03]),
        matrix=np.eye(3) * 1.01,
        unit_in="g",
        unit_out="g",
        method="turntable",
        gravity=1.0,
        residual_rms=1e-3,
        parameter_covariance=np.eye(12) * 1e-10,
        n_samples=100,
        n_intervals=10,
    )
    return json.loads(cal.to_json())


# ----------------------------------------------------------------------------- recordings

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@SETTINGS
@given(n=st.integers(1, 40), data=st.data(), suffix=st.sampled_from([".csv", ".parquet"]))
def test_recording_round_trip_is_exact(
    tmp_path: Path, n: int, data: st.DataObject, suffix: str
) -> None:
    accel = np.array(
        data.draw(st.lists(st.tuples(finite, finite, finite), min_size=n, max_size=n)),
        dtype=np.float64,
    ).reshape(n, 3)
    t = np.cumsum(np.array(data.draw(st.lists(st.floats(0.001, 1.0), min_size=n, max_size=n))))
    rec = Recording(accel=accel, unit="g", row=np.arange(1, n + 1), t=t)
    path = tmp_path / f"r{data.draw(st.integers(0, 10**9))}{suffix}"
    write_recording(path, rec)
    back = read_recording(path, check_unit=False)
    assert np.array_equal(back.accel, accel) and np.array_equal(back.t, t)
    assert not back.skipped


BAD_CELLS = [
    "inf",
    "-inf",
    "Infinity",
    "nan",
    "NaN",
    "1e999",
    "-1e400",
    "abc",
    "",
    "1.2.3",
    "0x10",
    "--1",
    "1e",
    "\u00a0",
]


@SETTINGS
@given(n=st.integers(2, 30), data=st.data())
def test_a_bad_cell_costs_its_row_and_is_counted(
    tmp_path: Path, n: int, data: st.DataObject
) -> None:
    """Rows with one bad cell each are skipped, counted, and never reach the numbers."""
    good = np.round(np.random.default_rng(n).normal([0, 0, 1], 0.01, (n, 3)), 6)
    cells = [[repr(float(v)) for v in row] for row in good]
    bad_rows = sorted(data.draw(st.sets(st.integers(0, n - 1), min_size=1, max_size=n - 1)))
    for i in bad_rows:
        cells[i][data.draw(st.integers(0, 2))] = data.draw(st.sampled_from(BAD_CELLS))
    path = tmp_path / f"bad{data.draw(st.integers(0, 10**9))}.csv"
    path.write_text("ax,ay,az\n" + "".join(",".join(r) + "\n" for r in cells), encoding="utf-8")
    rec = read_recording(path)
    keep = np.setdiff1d(np.arange(n), bad_rows)
    assert rec.skipped.total == len(bad_rows), rec.skipped.describe()
    assert np.array_equal(rec.accel, good[keep])
    assert np.array_equal(rec.row, keep + 2)  # line numbers: the header is line 1


@SETTINGS
@given(text=st.text(max_size=300), chunk=st.integers(1, 50))
def test_the_reader_answers_any_text_with_a_recording_or_an_input_error(
    tmp_path: Path, text: str, chunk: int
) -> None:
    path = tmp_path / "any.csv"
    path.write_text("ax,ay,az\n" + text, encoding="utf-8", errors="replace")
    try:
        chunks = list(iter_recording(path, chunk_rows=chunk, check_unit=False))
    except InputError as exc:
        assert "\n" not in str(exc).strip()
        return
    rec = Recording.concatenate(chunks)
    assert np.all(np.isfinite(rec.accel)) and np.all(np.diff(rec.row) > 0)


# ----------------------------------------------------------------------------- frames

u16 = st.integers(0, 0xFFFF)
f32 = st.floats(width=32, allow_nan=False, allow_infinity=False, min_value=-1e3, max_value=1e3)
frames = st.builds(
    Frame,
    seq=u16,
    timestamp_us=st.integers(0, 2**32 - 1),
    pitch_deg=f32,
    roll_deg=f32,
    sigma_pitch_deg=st.floats(0, 10, width=32),
    sigma_roll_deg=st.floats(0, 10, width=32),
    flags=st.integers(0, 255),
    n_samples=u16,
)


@settings(max_examples=200, deadline=None)
@given(fr=frames)
def test_binary_frame_round_trip(fr: Frame) -> None:
    (back,), stats = decode_stream(encode_frame(fr))
    assert back == fr and stats.frames == 1 and stats.bytes_discarded == 0


@settings(max_examples=200, deadline=None)
@given(fr=frames)
def test_ascii_frame_round_trip_to_its_printed_precision(fr: Frame) -> None:
    line = encode_ascii(fr)
    (back,), _ = decode_stream(line)
    assert encode_ascii(back) == line and back.seq == fr.seq and back.flags == fr.flags


@settings(max_examples=150, deadline=None)
@given(
    frs=st.lists(frames, min_size=1, max_size=6),
    garbage=st.lists(st.binary(max_size=40), min_size=7, max_size=7),
    cuts=st.lists(st.integers(1, 64), min_size=1, max_size=8),
    ascii_mask=st.integers(0, 63),
)
def test_every_frame_survives_garbage_and_any_chunking(
    frs: list[Frame], garbage: list[bytes], cuts: list[int], ascii_mask: int
) -> None:
    wires = [encode_ascii(f) if ascii_mask >> k & 1 else encode_frame(f) for k, f in enumerate(frs)]
    stream = garbage[0] + b"".join(w + g for w, g in zip(wires, garbage[1:]))
    dec = FrameDecoder()
    out: list[Frame] = []
    i = k = 0
    while i < len(stream):
        step = cuts[k % len(cuts)]
        out += dec.feed(stream[i : i + step])
        i, k = i + step, k + 1
    out += dec.finish()
    found = [encode_ascii(f) if f.kind == "ascii" else encode_frame(f) for f in out]
    pos = 0
    for w in wires:  # in order, each one found
        assert w in found[pos:], "a valid frame was lost"
        pos = found.index(w, pos) + 1


@settings(max_examples=200, deadline=None)
@given(data=st.binary(max_size=600))
def test_the_decoder_never_raises_and_accounts_for_every_byte(data: bytes) -> None:
    frames_out, stats = decode_stream(data)
    used = sum(30 if f.kind == "binary" else len(encode_ascii(f)) for f in frames_out)
    assert stats.frames == len(frames_out)
    assert stats.bytes_discarded <= len(data) and used <= len(data)


# ----------------------------------------------------------------------------- calibration

matrices = st.lists(st.floats(-0.05, 0.05), min_size=9, max_size=9).map(
    lambda v: np.eye(3) + np.array(v).reshape(3, 3)
)


@settings(max_examples=100, deadline=None)
@given(
    m=matrices,
    b=st.lists(st.floats(-100, 100), min_size=3, max_size=3),
    unit=st.sampled_from(["g", "mps2", "counts"]),
)
def test_calibration_json_round_trip(m: np.ndarray, b: list[float], unit: str) -> None:
    cal = CalibrationResult(
        bias=np.array(b),
        matrix=m,
        unit_in=unit,
        unit_out="mps2" if unit == "mps2" else "g",
        method="turntable",
        gravity=1.0,
        residual_rms=0.0,
        parameter_covariance=np.eye(12),
    )
    back = CalibrationResult.from_json(cal.to_json())
    assert np.array_equal(back.bias, cal.bias) and np.array_equal(back.matrix, cal.matrix)
    assert back.unit_in == unit and back.format_version == cal.format_version


@settings(max_examples=200, deadline=None)
@given(value=json_values)
def test_calibration_loader_answers_any_json_with_an_input_error(value: object) -> None:
    with pytest.raises(InputError):
        CalibrationResult.from_json(json.dumps(value))


@settings(max_examples=300, deadline=None)
@given(key=st.sampled_from(sorted(_valid_calibration())), value=json_values)
# found by this property: int(inf) raised OverflowError through the CLI
@example(key="n_intervals", value=math.inf)
@example(key="n_intervals", value=math.nan)
@example(key="n_samples", value=-math.inf)
@example(key="n_samples", value=2.5)
@example(key="n_intervals", value=True)
def test_a_calibration_with_one_key_changed_is_valid_or_refused(key: str, value: object) -> None:
    d = _valid_calibration()
    d[key] = value
    try:
        cal = CalibrationResult.from_json(json.dumps(d))
    except InputError as exc:
        assert "\n" not in str(exc).strip()
        return
    # Accepted: then it is a usable calibration (finite, invertible, positive gravity,
    # whole counts).
    assert isinstance(cal.n_samples, int) and cal.n_samples >= 0
    assert cal.n_intervals is None or (isinstance(cal.n_intervals, int) and cal.n_intervals >= 0)
    assert np.all(np.isfinite(cal.bias)) and np.all(np.isfinite(cal.matrix))
    assert math.isfinite(cal.gravity) and cal.gravity > 0
    assert np.all(np.isfinite(cal.apply(np.array([[0.0, 0.0, 1.0]]), unit=cal.unit_in)))


@settings(max_examples=200, deadline=None)
@given(value=json_values)
@example(value=True)  # found: 'bool' object has no attribute 'get'
@example(value=[0.1, 0.2])
def test_a_calibration_with_any_parameter_std_is_valid_or_refused(value: object) -> None:
    d = _valid_calibration()
    del d["parameter_covariance"]
    d["parameter_std"] = value
    try:
        cal = CalibrationResult.from_json(json.dumps(d))
    except InputError as exc:
        assert "\n" not in str(exc).strip()
        return
    assert cal.parameter_covariance.shape == (12, 12)


@pytest.mark.parametrize("value", [6, 6.0, 0])
def test_whole_count_accepts_whole_numbers(value: object) -> None:
    assert whole_count(value, "n") == int(value) and isinstance(whole_count(value, "n"), int)


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan, 2.5, -1, True, "6", None, [6]])
def test_whole_count_refuses_everything_else_in_one_line(value: object) -> None:
    with pytest.raises(InputError, match="^n must") as exc:
        whole_count(value, "n")
    assert "\n" not in str(exc.value)


@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(value=json_values)
def test_sections_loader_answers_any_json_with_sections_or_an_input_error(
    tmp_path: Path, value: object
) -> None:
    p = tmp_path / "sections.json"
    p.write_text(json.dumps(value))
    try:
        sections = read_sections(p)
    except InputError:
        return
    assert set(sections) == set(SIX_POSITIONS)
    assert all(
        isinstance(s, int) and isinstance(e, int) and 0 <= s < e for s, e in sections.values()
    )


@settings(
    max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    bounds=st.lists(st.tuples(st.integers(0, 10**6), st.integers(1, 10**6)), min_size=6, max_size=6)
)
def test_valid_sections_read_back(tmp_path: Path, bounds: list[tuple[int, int]]) -> None:
    # valid sections do not overlap: each starts a gap after the previous one's end
    ends = np.cumsum([g + d for g, d in bounds])
    bounds = [(int(e - d), int(e)) for e, (_g, d) in zip(ends, bounds, strict=True)]
    p = tmp_path / "sections.json"
    p.write_text(
        json.dumps({name: {"start": s, "end": e} for name, (s, e) in zip(SIX_POSITIONS, bounds)})
    )
    assert list(read_sections(p).values()) == bounds


# ----------------------------------------------------------------------------- TOML files

toml_scalars = (
    st.booleans()
    | st.integers(-(10**6), 10**6)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=6)
)
toml_values = st.recursive(toml_scalars, lambda inner: st.lists(inner, max_size=4), max_leaves=8)


def _toml(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return (
            "nan"
            if math.isnan(value)
            else ("inf" if value > 0 else "-inf")
            if math.isinf(value)
            else repr(value)
        )
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    assert isinstance(value, list)
    return "[" + ", ".join(_toml(v) for v in value) + "]"


SENSOR_KEYS = [
    "name",
    "bias_g",
    "scale_error",
    "noise_density_g_per_rthz",
    "bandwidth_hz",
    "range_g",
    "misalignment",
    "lsb_per_g",
    "output_bits",
    "temperature_c",
    "notes",
    "bias_tc_g_per_c",
    "averaging_s",
    "enbw_factor",
]


@settings(max_examples=300, deadline=None)
@given(entries=st.dictionaries(st.sampled_from(SENSOR_KEYS), toml_values, max_size=5))
# a fractional count was read as its integer part, NaN raised a ValueError's own text
@example(entries={"lsb_per_g": 1000.0, "output_bits": 12.5})
@example(entries={"lsb_per_g": 1000.0, "output_bits": math.nan})
def test_sensor_loader_answers_any_table_with_a_model_or_an_input_error(
    entries: dict[str, object],
) -> None:
    text = 'format = "inclino-sensor-model"\nformat_version = 1\n[sensor]\n' + "".join(
        f"{k} = {_toml(v)}\n" for k, v in entries.items()
    )
    try:
        model = sensor_from_toml(text, source="s.toml")
    except InputError as exc:
        assert str(exc).startswith("s.toml")
        return
    assert (
        np.all(np.isfinite(model.bias_g)) and model.bandwidth_hz is None or model.bandwidth_hz > 0
    )
    bits = entries.get("output_bits")
    assert bits is None or (model.output_bits == bits and float(bits).is_integer())
    # What was read writes back and reads again to the same model.
    again = sensor_from_toml(sensor_to_toml(model), source="again")
    assert sensor_to_toml(again) == sensor_to_toml(model)


@settings(max_examples=60, deadline=None)
@given(
    bias=st.lists(st.floats(-1, 1), min_size=3, max_size=3),
    noise=st.lists(st.floats(0, 1e-3), min_size=3, max_size=3),
    bw=st.floats(0.1, 1000),
)
def test_sensor_toml_round_trip(bias: list[float], noise: list[float], bw: float) -> None:
    model = SensorModel(name="p <b>", bias_g=bias, noise_density_g_per_rthz=noise, bandwidth_hz=bw)
    back = sensor_from_toml(sensor_to_toml(model))
    assert np.array_equal(back.bias_g, model.bias_g) and back.bandwidth_hz == bw
    assert back.name == "p <b>"


@settings(max_examples=200, deadline=None)
@given(value=json_values)
def test_catalog_parser_answers_any_data_with_a_catalog_or_an_input_error(value: object) -> None:
    data = value if isinstance(value, dict) else {"schema_version": 1, "part": value}
    try:
        parse_catalog(data, source="c.toml")
    except InputError:
        pass
