"""The recording format: readers, writer, units, metadata, skipped rows, bounded chunks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from inclino.errors import InputError
from inclino.io.recording import (
    EXPERIMENT_COLUMNS,
    Recording,
    RecordingWriter,
    iter_recording,
    read_recording,
    recording_metadata,
    write_recording,
)
from inclino.units import G_N_MPS2

HAND = """\
# unit: g
# protocol: hand
position,ref_pitch_deg,ref_roll_deg,t,ax,ay,az
0,0,0,0.0,0.01,0.0,1.0
0,0,0,0.1,0.01,abc,1.0

0,0,0,0.2,0.01,0.0
1,95,0,0.3,0.0,0.0,1.0
1,10,0,0.4,nan,0.0,1.0
1.5,10,0,0.4,0,0.0,1.0
1,10,0,0.5,-0.17,0.0,0.98
1,10,400,0.6,-0.17,0.0,0.98
1,10,0,0.7,-0.17,,0.98
"""


@pytest.fixture
def hand_csv(tmp_path: Path) -> Path:
    p = tmp_path / "hand.csv"
    p.write_text(HAND)
    return p


def test_hand_written_csv_rows_and_skips(hand_csv: Path) -> None:
    rec = read_recording(hand_csv, columns=EXPERIMENT_COLUMNS)
    assert rec.n == 2
    assert rec.row.tolist() == [4, 11]  # the file's own line numbers
    assert rec.position is not None and rec.position.tolist() == [0, 1]
    assert rec.ref_pitch_deg is not None and rec.ref_pitch_deg.tolist() == [0.0, 10.0]
    assert rec.t is not None and rec.t.tolist() == [0.0, 0.5]
    np.testing.assert_array_equal(rec.accel, [[0.01, 0.0, 1.0], [-0.17, 0.0, 0.98]])
    assert rec.metadata["protocol"] == "hand"
    assert rec.unit == "g" and rec.unit_source == "metadata"
    s = rec.skipped
    assert s.counts == {
        "non_numeric": 1,
        "malformed": 1,
        "ref_pitch_out_of_range": 1,
        "missing": 2,
        "position_not_integer": 1,
        "ref_roll_out_of_range": 1,
    }
    assert s.total == 7
    assert s.first["non_numeric"] == "line 5, column ay: 'abc'"
    assert s.first["missing"] == "line 9, column ax"
    assert s.first["malformed"].startswith("line 7:")
    assert s.first["ref_pitch_out_of_range"] == "line 8, column ref_pitch_deg: 95.0"
    text = s.describe()
    assert text.startswith("7 rows skipped: 1 with the wrong number of fields")


def test_chunks_are_bounded_and_add_up(hand_csv: Path) -> None:
    chunks = list(iter_recording(hand_csv, chunk_rows=3))
    assert all(c.n <= 3 for c in chunks)
    whole = read_recording(hand_csv)
    joined = Recording.concatenate(chunks)
    np.testing.assert_array_equal(joined.accel, whole.accel)
    np.testing.assert_array_equal(joined.row, whole.row)
    assert joined.skipped.counts == whole.skipped.counts
    assert joined.skipped.first == whole.skipped.first


def test_missing_column_names_it_and_lists_the_file(tmp_path: Path) -> None:
    p = tmp_path / "r.csv"
    p.write_text("t,ax,ay\n0,0,0\n")
    with pytest.raises(InputError, match=r"r\.csv: missing column az; the file has: t, ax, ay"):
        read_recording(p)
    p.write_text("ax,ay,az\n0,0,1\n")
    with pytest.raises(InputError, match="missing columns position, ref_pitch_deg"):
        read_recording(p, columns=EXPERIMENT_COLUMNS)


def test_mps2_read_as_g_is_refused_with_a_hint(tmp_path: Path) -> None:
    p = tmp_path / "r.csv"
    p.write_text("ax,ay,az\n0.1,0.2,9.8\n0.1,0.2,9.81\n")
    with pytest.raises(InputError, match=r"9\.8.* g in unit 'g'.*look like m/s\^2"):
        read_recording(p)
    rec = read_recording(p, unit="mps2")
    np.testing.assert_allclose(rec.accel_g()[:, 2], np.array([9.8, 9.81]) / G_N_MPS2)
    assert rec.unit_source == "argument"


def test_unit_conflict_with_metadata_is_refused(hand_csv: Path) -> None:
    with pytest.raises(InputError, match="file says unit 'g' but 'mps2'"):
        read_recording(hand_csv, unit="mps2")


def test_counts_conversion_from_metadata_and_arguments(tmp_path: Path) -> None:
    p = tmp_path / "c.csv"
    p.write_text(
        "# unit: counts\n# counts_per_g: 1000\n# zero_g_counts: 2048 2050 2040\n"
        "ax,ay,az\n2048,2050,3040\n2148,2050,3035\n"
    )
    rec = read_recording(p)
    np.testing.assert_allclose(rec.accel_g(), [[0, 0, 1.0], [0.1, 0, 0.995]])
    np.testing.assert_array_equal(rec.accel[0], [2048, 2050, 3040])  # file's unit kept
    q = tmp_path / "c2.csv"
    q.write_text("ax,ay,az\n512,512,768\n")
    with pytest.raises(InputError, match="needs counts per g"):
        read_recording(q, unit="counts")
    rec2 = read_recording(q, unit="counts", counts_per_g=256, zero_g_counts=512)
    np.testing.assert_allclose(rec2.accel_g(), [[0, 0, 1.0]])


def test_saturated_samples_are_skipped(tmp_path: Path) -> None:
    p = tmp_path / "s.csv"
    p.write_text("# full_scale_g: 2\nax,ay,az\n0,0,1\n2.0,0,1\n0,-2.5,1\n0,0,1\n")
    rec = read_recording(p)
    assert rec.n == 2
    assert rec.skipped.counts == {"saturated": 2}
    assert rec.skipped.first["saturated"] == "line 4, column ax: 2.0"


def test_no_usable_row_is_an_error(tmp_path: Path) -> None:
    p = tmp_path / "r.csv"
    p.write_text("ax,ay,az\nx,0,1\n")
    with pytest.raises(InputError, match="no usable samples .*non-numeric"):
        read_recording(p)
    p.write_text("ax,ay,az\n")
    with pytest.raises(InputError, match="header but no rows"):
        read_recording(p)
    p.write_text("")
    with pytest.raises(InputError, match="no header"):
        read_recording(p)
    with pytest.raises(InputError, match="no such file"):
        read_recording(tmp_path / "absent.csv")


def test_rename_reads_a_foreign_recording(shared_data: Path) -> None:
    path = shared_data / "imucal-ferraris" / "example_ferraris_session.csv"
    rec = read_recording(path, unit="mps2", rename={"acc_x": "ax", "acc_y": "ay", "acc_z": "az"})
    assert rec.n == 10376 and not rec.skipped
    norm = np.linalg.norm(rec.accel_g(), axis=1)
    assert 0.9 < np.median(norm) < 1.1  # at rest most of the time


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_writer_round_trip(tmp_path: Path, suffix: str) -> None:
    rng = np.random.default_rng(4)
    n = 1000
    cols = {
        "position": np.repeat(np.arange(10), 100),
        "ref_pitch_deg": np.repeat(np.linspace(-80, 80, 10), 100),
        "ref_roll_deg": np.zeros(n),
        "t": np.arange(n) * 0.01,
        "temperature_c": 25 + rng.standard_normal(n),
        "ax": rng.standard_normal(n) * 0.01,
        "ay": rng.standard_normal(n) * 0.01,
        "az": 1 + rng.standard_normal(n) * 0.01,
    }
    p = tmp_path / f"r{suffix}"
    with RecordingWriter(p, columns=tuple(cols), unit="g", metadata={"sensor": "x"}) as w:
        w.write({k: v[:300] for k, v in cols.items()})
        w.write({k: v[300:] for k, v in cols.items()})
    assert recording_metadata(p)["sensor"] == "x"
    chunks = list(iter_recording(p, chunk_rows=128, columns=EXPERIMENT_COLUMNS))
    assert max(c.n for c in chunks) <= 128
    rec = Recording.concatenate(chunks)
    for k, v in cols.items():
        got = rec.columns()[k]
        np.testing.assert_array_equal(got, v)  # exact: shortest repr round-trips
    assert rec.row.tolist() == (
        list(range(1, n + 1)) if suffix == ".parquet" else list(range(5, n + 5))
    )
    q = tmp_path / f"copy{suffix}"
    write_recording(q, rec)
    back = read_recording(q)
    np.testing.assert_array_equal(back.accel, rec.accel)
    assert back.metadata["sensor"] == "x"


def test_parquet_string_columns_are_validated(tmp_path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table(
        {"ax": ["0", "bad", "0"], "ay": [0.0, 0.0, float("nan")], "az": [1.0, 1.0, 1.0]}
    )
    table = table.replace_schema_metadata({"unit": "g"})
    p = tmp_path / "s.parquet"
    pq.write_table(table, p)
    rec = read_recording(p)
    assert rec.n == 1
    assert rec.skipped.first == {
        "non_numeric": "row 2, column ax: 'bad'",
        "missing": "row 3, column ay",
    }


def test_counts_recording_round_trips_its_scale(tmp_path: Path) -> None:
    rec = Recording(
        accel=np.array([[100.0, 0.0, 1100.0]]),
        unit="counts",
        row=np.array([1]),
        counts_per_g=1000.0,
        zero_g_counts=np.array([100.0, 0.0, 100.0]),
    )
    p = write_recording(tmp_path / "c.parquet", rec)
    back = read_recording(p)
    np.testing.assert_allclose(back.accel_g(), [[0.0, 0.0, 1.0]])


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=1, max_size=20))
def test_csv_numbers_round_trip_exactly(
    tmp_path_factory: pytest.TempPathFactory, values: list[float]
) -> None:
    v = np.asarray(values)
    p = tmp_path_factory.mktemp("rt") / "r.csv"
    with RecordingWriter(p, columns=("t", "ax", "ay", "az")) as w:
        w.write({"t": v, "ax": np.zeros_like(v), "ay": np.zeros_like(v), "az": np.ones_like(v)})
    rec = read_recording(p)
    assert rec.t is not None
    np.testing.assert_array_equal(rec.t, v)


def test_parquet_is_read_with_bounded_memory(tmp_path: Path) -> None:
    """The Arrow memory held while streaming stays within a few row groups (one is 65536
    rows x 7 columns x 8 bytes = 3.7 MB; reading and decoding need about 1.7 of them),
    whatever the file's length. Here 6 row groups: ParquetFile.iter_batches, which keeps
    what it decoded, peaks at about 19 MB on this file and fails this test."""
    import pyarrow as pa

    n = 6 * 65536
    p = tmp_path / "big.parquet"
    cols = ("position", "ref_pitch_deg", "ref_roll_deg", "t", "ax", "ay", "az")
    rng = np.random.default_rng(0)
    with RecordingWriter(p, columns=cols) as w:
        zeros = np.zeros(n)
        w.write(
            {
                "position": np.zeros(n, dtype=np.int64),
                "ref_pitch_deg": zeros,
                "ref_roll_deg": zeros,
                "t": np.arange(n) * 0.01,
                "ax": rng.normal(0, 1e-3, n),
                "ay": rng.normal(0, 1e-3, n),
                "az": 1 + rng.normal(0, 1e-3, n),
            }
        )
    base = pa.total_allocated_bytes()
    peak = 0
    rows = 0
    for chunk in iter_recording(p, chunk_rows=10_000):
        peak = max(peak, pa.total_allocated_bytes() - base)
        rows += chunk.n
    assert rows == n
    assert peak < 3 * 65536 * 7 * 8
