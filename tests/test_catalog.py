"""The catalog of real parts: the packaged file's schema, the loader's validation, lookup."""

from __future__ import annotations

import copy
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import pytest

from inclino.errors import InputError
from inclino.sensor.catalog import (
    BUDGET_FIGURES,
    FIGURE_KEYS,
    FIGURE_KINDS,
    SOURCE_KINDS,
    Figure,
    PartSpec,
    load_catalog,
    parse_catalog,
)

REQUIRED_PARTS = (
    "ADXL325",
    "ADXL335",
    "ADXL345",
    "ADXL355",
    "ADXL357",
    "ADXL362",
    "LIS3DH",
    "LIS2DW12",
    "IIS2ICLX",
    "LSM6DSO",
    "BMI160",
    "BMI270",
    "BMA456",
    "MPU-6050",
    "ICM-20948",
    "ICM-42688-P",
    "MMA8451Q",
    "SCA3300",
    "SCL3300",
)


def _raw() -> dict[str, Any]:
    text = resources.files("inclino").joinpath("data/catalog.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


@pytest.fixture(scope="module")
def catalog():
    return load_catalog()


# ----------------------------------------------------------------- the packaged catalog


def test_packaged_catalog_loads_and_every_figure_has_unit_kind_source(catalog):
    assert len(catalog) >= 5
    for part in catalog.values():
        assert isinstance(part, PartSpec)
        assert part.kind in ("analog", "digital") and part.axes in (2, 3)
        assert part.datasheet.title and part.datasheet.revision
        for key, fig in part.figures.items():
            assert key in FIGURE_KEYS
            assert fig.unit == FIGURE_KEYS[key].unit
            assert fig.kind in FIGURE_KINDS
            assert fig.source_kind in SOURCE_KINDS
            assert fig.source.strip()
            values = fig.value if isinstance(fig.value, tuple) else (fig.value,)
            assert all(math.isfinite(v) for v in values)


def test_raw_file_every_figure_names_kind_and_source():
    """Independent of the loader: every non-identity key of every part is a sourced figure."""
    identity = {"name", "maker", "kind", "interface", "axes", "datasheet", "notes", "aliases"}
    raw = _raw()
    assert raw["schema_version"] == 1
    for part in raw["part"]:
        for key, fig in part.items():
            if key in identity:
                continue
            assert key in FIGURE_KEYS, (part["name"], key)
            assert {"value", "kind", "source"} <= set(fig), (part["name"], key)


def test_required_parts_present(catalog):
    present = {p.name for p in catalog.values()}
    missing = [n for n in REQUIRED_PARTS if n not in present]
    if len(catalog) >= 20:  # the full catalog: every part of the brief, several makers
        assert not missing
        assert len({p.maker for p in catalog.values()}) >= 4
    assert "ADXL325" in present  # the paper's part, always


def test_paper_part_is_analog_with_its_datasheet_sensitivity(catalog):
    part = catalog.get("ADXL325")
    assert part.kind == "analog"
    sens = part.figure("sensitivity_mv_per_g")
    assert sens is not None and sens.value == 174.0  # ADXL325: 174 mV/g typ at Vs = 3 V
    assert part.figure("range_g").value == (5.0,)


def test_adxl345_reference_values(catalog):
    part = catalog.get("adxl345")
    assert part.figure("range_g").value == (2.0, 4.0, 8.0, 16.0)
    assert part.figure("sensitivity_lsb_per_g").value == (
        256.0,
        256.0,
        256.0,
        256.0,
    )  # full resolution
    assert part.figure("noise_density_ug_per_rthz").per_axis() == (290.0, 290.0, 430.0)


def test_aligned_lists_match_range_and_axes_lists_match_axes(catalog):
    for part in catalog.values():
        n_ranges = len(part.figure("range_g").value) if part.figure("range_g") else None
        for key, fig in part.figures.items():
            shape = FIGURE_KEYS[key].shape
            if shape == "axes" and isinstance(fig.value, tuple):
                assert len(fig.value) == part.axes, (part.name, key)
            if shape == "aligned" and isinstance(fig.value, tuple):
                assert len(fig.value) == n_ranges, (part.name, key)
            if shape == "interval":
                assert len(fig.value) == 2 and fig.value[0] <= fig.value[1]


def test_missing_lists_exactly_the_absent_budget_figures(catalog):
    for part in catalog.values():
        missing = set(part.missing())
        for term, keys in BUDGET_FIGURES.items():
            if term == "resolution":
                usable = (
                    ("sensitivity_mv_per_g",)
                    if part.kind == "analog"
                    else ("resolution_bits", "sensitivity_lsb_per_g")
                )
            else:
                usable = keys
            present = any(part.figure(k) is not None for k in usable)
            assert (keys[0] in missing) == (not present), (part.name, term)


def test_figure_rejects_unknown_key(catalog):
    with pytest.raises(KeyError):
        catalog.get("ADXL345").figure("noise_density")


# ---------------------------------------------------------------------------- lookup


def test_lookup_ignores_case_and_punctuation(catalog):
    assert catalog.get("adxl-345").name == "ADXL345"
    assert catalog.get(" ADXL345 ").name == "ADXL345"


def test_unknown_name_raises_input_error_with_close_names(catalog):
    with pytest.raises(InputError, match="ADXL345"):
        catalog.get("ADXL346")
    with pytest.raises(InputError, match="inclino catalog"):
        catalog.get("zzzz")


# ------------------------------------------------------------------------ validation


def _minimal() -> dict[str, Any]:
    return {
        "schema_version": 1,
        "part": [
            {
                "name": "TEST1",
                "maker": "Acme",
                "kind": "digital",
                "interface": "SPI",
                "axes": 3,
                "datasheet": {"title": "TEST1 data sheet", "revision": "Rev. A"},
                "range_g": {"value": [2, 4], "kind": "typ", "source": "Table 1"},
                "sensitivity_lsb_per_g": {"value": [1000, 500], "kind": "typ", "source": "T1"},
                "noise_density_ug_per_rthz": {"value": 100, "kind": "typ", "source": "T1"},
            }
        ],
    }


def test_minimal_document_parses():
    cat = parse_catalog(_minimal(), source="t.toml")
    part = cat["TEST1"]
    assert part.figure("noise_density_ug_per_rthz") == Figure(
        value=100.0, unit="ug/sqrt(Hz)", kind="typ", source="T1"
    )
    assert part.figure("zero_g_offset_mg") is None
    assert "zero_g_offset_mg" in part.missing()
    assert "noise_density_ug_per_rthz" not in part.missing()


def _broken(edit) -> dict[str, Any]:
    doc = copy.deepcopy(_minimal())
    edit(doc["part"][0])
    return doc


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda p: p.update(noise_ug={"value": 1, "kind": "typ", "source": "x"}), "noise_ug"),
        (lambda p: p["noise_density_ug_per_rthz"].pop("source"), "source"),
        (lambda p: p["noise_density_ug_per_rthz"].pop("kind"), "kind"),
        (lambda p: p["noise_density_ug_per_rthz"].update(kind="nominal"), "kind"),
        (lambda p: p["noise_density_ug_per_rthz"].update(value=[1, 2]), "per-axis"),
        (lambda p: p["noise_density_ug_per_rthz"].update(value=float("nan")), "finite"),
        (lambda p: p["noise_density_ug_per_rthz"].update(value=1e9), "plausible"),
        (lambda p: p["noise_density_ug_per_rthz"].update(value="100"), "number"),
        (lambda p: p["noise_density_ug_per_rthz"].update(value=True), "number"),
        (lambda p: p["noise_density_ug_per_rthz"].update(source=""), "source"),
        (lambda p: p["noise_density_ug_per_rthz"].update(source_kind="blog"), "source_kind"),
        (lambda p: p["noise_density_ug_per_rthz"].update(extra=1), "extra"),
        (lambda p: p["sensitivity_lsb_per_g"].update(value=[1000]), "range_g"),
        (lambda p: p["range_g"].update(value=[4, 2]), "increasing"),
        (
            lambda p: p.update(odr_hz={"value": [100, 10], "kind": "typ", "source": "x"}),
            "min <= max",
        ),
        (lambda p: p.update(noise_rms_mg={"value": 1, "kind": "typ", "source": "x"}), "condition"),
        (
            lambda p: p.update(resolution_bits={"value": 12.5, "kind": "typ", "source": "x"}),
            "whole",
        ),
        (
            lambda p: p.update(sensitivity_mv_per_g={"value": 300, "kind": "typ", "source": "x"}),
            "digital",
        ),
        (lambda p: p.update(axes=4), "axes"),
        (lambda p: p.update(kind="mems"), "kind"),
        (lambda p: p.pop("maker"), "maker"),
        (lambda p: p["datasheet"].pop("revision"), "revision"),
    ],
)
def test_validation_names_part_and_key(edit, message):
    with pytest.raises(InputError) as info:
        parse_catalog(_broken(edit), source="bad.toml")
    text = str(info.value)
    assert "bad.toml" in text and "TEST1" in text
    assert message in text


def test_duplicate_names_rejected():
    doc = _minimal()
    doc["part"].append(copy.deepcopy(doc["part"][0]))
    doc["part"][1]["name"] = "test-1"  # same part once case and punctuation are ignored
    with pytest.raises(InputError, match="already used"):
        parse_catalog(doc)


def test_two_axis_part_takes_two_per_axis_values():
    doc = _broken(lambda p: p.update(axes=2))
    with pytest.raises(InputError, match="2 numbers"):
        parse_catalog(
            _broken(
                lambda p: (p.update(axes=2), p["noise_density_ug_per_rthz"].update(value=[1, 2, 3]))
            )
        )
    doc["part"][0]["noise_density_ug_per_rthz"]["value"] = [10, 20]
    assert parse_catalog(doc)["TEST1"].figure("noise_density_ug_per_rthz").per_axis(2) == (10, 20)


def test_schema_version_and_file_errors(tmp_path: Path):
    with pytest.raises(InputError, match="schema_version"):
        parse_catalog({"part": _minimal()["part"]})
    bad = tmp_path / "bad.toml"
    bad.write_text("schema_version = 1\n[[part]\n", encoding="utf-8")
    with pytest.raises(InputError, match="not valid TOML"):
        load_catalog(bad)
    with pytest.raises(InputError, match="cannot read"):
        load_catalog(tmp_path / "absent.toml")


def test_load_catalog_from_file_roundtrip(tmp_path: Path):
    text = resources.files("inclino").joinpath("data/catalog.toml").read_text(encoding="utf-8")
    path = tmp_path / "copy.toml"
    path.write_text(text, encoding="utf-8")
    assert list(load_catalog(path)) == list(load_catalog())


# ------------------------------------------------------- file values survive the loader


def _as_floats(v: Any) -> Any:
    return [float(x) for x in v] if isinstance(v, list) else float(v)


def test_every_value_reaches_the_part_unchanged(catalog):
    """Independent of the loader's code path: the TOML numbers equal the PartSpec's."""
    for raw in _raw()["part"]:
        part = catalog[raw["name"]]
        for key, fig in part.to_dict()["figures"].items():
            assert fig["value"] == _as_floats(raw[key]["value"]), (part.name, key)
            assert fig["source"] == raw[key]["source"].strip()
            assert fig["source_kind"] == raw[key].get("source_kind", "datasheet")


def test_mpu6050_table_6_2_reference_values(catalog):
    """PS-MPU-6000A-00 Rev. 3.4, section 6.2: the values as printed."""
    part = catalog.get("MPU6050")
    assert part.figure("sensitivity_lsb_per_g").value == (16384.0, 8192.0, 4096.0, 2048.0)
    assert part.figure("zero_g_offset_mg").per_axis() == (50.0, 50.0, 80.0)
    assert part.figure("noise_density_ug_per_rthz").value == 400.0
    assert part.figure("cross_axis_pct").value == 2.0
    assert part.missing() == ()


def test_paper_part_gaps_are_reported_not_filled(catalog):
    part = catalog.get("ADXL325")
    for key in ("noise_density_ug_per_rthz", "zero_g_offset_mg", "cross_axis_pct"):
        assert part.figure(key) is None
        assert key in part.missing()


def test_analog_resolution_is_met_by_mv_per_g_and_digital_by_lsb_or_bits():
    doc = _minimal()
    analog = copy.deepcopy(doc["part"][0])
    analog.update(name="A1", kind="analog")
    analog.pop("sensitivity_lsb_per_g")
    doc["part"].append(analog)
    cat = parse_catalog(doc)
    assert "resolution_bits" not in cat["TEST1"].missing()  # digital, LSB/g given
    assert "resolution_bits" in cat["A1"].missing()  # analog without mV/g
    analog["sensitivity_mv_per_g"] = {"value": 300, "kind": "typ", "source": "T1"}
    assert "resolution_bits" not in parse_catalog(doc)["A1"].missing()


def test_figures_not_from_a_datasheet_are_labelled(catalog):
    """A number whose source names a distributor, forum or driver says so in source_kind."""
    markers = {
        "secondary": (
            "novapart",
            "forum",
            "wiki",
            "fredscave",
            "vdocuments",
            "summarised",
            "transcribed",
        ),
        "driver": ("drivers/iio", "driver"),
    }
    for part in catalog.values():
        for key, fig in part.figures.items():
            text = fig.source.lower()
            if any(m in text for m in markers["secondary"]) and "data sheet rev" not in text:
                assert fig.source_kind in ("secondary", "driver"), (part.name, key)
            if text.startswith("linux"):
                assert fig.source_kind == "driver", (part.name, key)


def test_sca3300_table_2_reference_values(catalog):
    """SCA3300-D01 Doc.No. 3165 Rev. 3, Table 2: ranges and sensitivities per mode."""
    part = catalog.get("sca3300-d01")
    assert part.figure("range_g").value == (1.5, 3.0, 6.0)
    assert part.figure("sensitivity_lsb_per_g").value == (5400.0, 2700.0, 1350.0)
    assert part.figure("zero_g_offset_mg").value == 20.0
    assert part.figure("zero_g_offset_mg").kind == "max"
    assert part.missing() == ()


def test_adxl355_table_2_reference_values(catalog):
    """ADXL354/ADXL355 Rev. D, Table 2: 256,000 LSB/g at ±2 g, 22.5 µg/√Hz, 0.15 mg/°C max."""
    part = catalog.get("ADXL355")
    assert part.figure("sensitivity_lsb_per_g").value == (256000.0, 128000.0, 64000.0)
    assert part.figure("noise_density_ug_per_rthz").value == 22.5
    assert part.figure("zero_g_offset_tc_mg_per_c").value == 0.15
    assert part.missing() == ()


def test_sensitivity_is_consistent_with_range_and_bits(catalog):
    """Where LSB/g, bits and range are all given, the word holds the full scale (±5 %)."""
    for part in catalog.values():
        rng, lsb, bits = (
            part.figure(k) for k in ("range_g", "sensitivity_lsb_per_g", "resolution_bits")
        )
        if rng is None or lsb is None or bits is None or not isinstance(rng.value, tuple):
            continue
        n = len(rng.value)
        for i, fs in enumerate(rng.value):
            s = lsb.value[i] if isinstance(lsb.value, tuple) else (lsb.value if i == 0 else None)
            b = bits.value[i] if isinstance(bits.value, tuple) else bits.value
            if s is None or (not isinstance(lsb.value, tuple) and n > 1):
                continue
            assert 2 ** (b - 1) / s >= 0.95 * fs, (part.name, fs, s, b)


def test_adxl345_rev_g_table_1(catalog):
    """ADXL345 data sheet Rev. G, Table 1: offset tempco ±0.4 (x, y) / ±1.2 (z) mg/°C typ,
    sensitivity tempco ±0.01 %/°C, cross-axis ±1 %, nonlinearity ±0.5 % FS."""
    part = catalog.get("ADXL345")
    assert part.figure("zero_g_offset_tc_mg_per_c").value == (0.4, 0.4, 1.2)
    assert part.figure("sensitivity_tc_pct_per_c").value == 0.01
    assert part.figure("cross_axis_pct").value == 1.0
    assert part.figure("nonlinearity_pct_fs").value == 0.5
    assert part.figure("misalignment_deg").value == 0.1
    for key in ("zero_g_offset_tc_mg_per_c", "cross_axis_pct", "nonlinearity_pct_fs"):
        assert "Rev. G, Table 1" in part.figure(key).source
    assert part.missing() == ()


def test_iis2iclx_ds13005_table_2(catalog):
    """IIS2ICLX DS13005 Rev 7, Table 2 (max where it gives one): sensitivity ±2 %, tempco
    0.012 %/°C (0.01 typ), offset ±8 mg, offset tempco 0.075 mg/°C (0.020 typ),
    nonlinearity 0.1 % FS, noise 30 µg/√Hz (15 typ). It gives no cross-axis figure."""
    part = catalog.get("IIS2ICLX")
    expected = {
        "sensitivity_tolerance_pct": 2.0,
        "sensitivity_tc_pct_per_c": 0.012,
        "zero_g_offset_mg": 8.0,
        "zero_g_offset_tc_mg_per_c": 0.075,
        "nonlinearity_pct_fs": 0.1,
        "noise_density_ug_per_rthz": 30.0,
    }
    for key, value in expected.items():
        assert part.figure(key).value == value, key
        assert "DS13005 Rev 7, Table 2" in part.figure(key).source, key
    assert part.missing() == ("cross_axis_pct",)


def test_velocity_random_walk_agrees_with_the_noise_density(catalog):
    """Where a part gives both, the velocity random walk is its noise density in m/s/√h
    (ND g_n 60, or ND g_n 60 / sqrt 2 one-sided) within a factor 2: the ADXL356's
    drawing prints µm/s/√h for what its 80 µg/√Hz makes mm/s/√h."""
    seen = 0
    for part in catalog.values():
        vrw = part.figure("velocity_random_walk_mps_per_rth")
        nd = part.figure("noise_density_ug_per_rthz")
        if vrw is None or nd is None:
            continue
        seen += 1
        implied = max(nd.per_axis(part.axes)) * 1e-6 * 9.80665 * 60.0
        ratio = max(vrw.per_axis(part.axes)) / implied
        assert 0.5 / math.sqrt(2) < ratio < 2.0, (part.name, ratio)
    assert seen >= 1


def test_sca3300_nonlinearity_is_absolute_per_range(catalog):
    """SCA3300 Rev. 3, Table 2: ±1 mg from the end-point line over ±1 g in every mode, i.e.
    0.5 mg from the best line (a quadratic's); the model's quadratic is k2 = 2 NL / span^2
    = 1e-3 /g on each range (the old % FS figure gave 8.9e-4 on the ±1.5 g range and
    would give 2.2e-4 on the ±6 g one)."""
    from inclino.sensor import sensor_from_part

    part = catalog.get("SCA3300")
    assert part.figure("nonlinearity_pct_fs") is None
    assert part.figure("nonlinearity_mg").value == (0.5, 0.5, 0.5)
    assert part.missing() == ()
    for fs in (1.5, 3.0, 6.0):
        model = sensor_from_part(part, range_g=fs)
        assert model.range_g == fs
        assert list(model.nonlinearity_g_per_g2) == pytest.approx([1e-3] * 3, rel=1e-12)
        assert any("nonlinearity_mg" in n and "±1 g" in n for n in model.notes)


def test_nonlinearity_mg_without_a_span_holds_over_the_full_scale():
    from inclino.sensor import sensor_from_part
    from inclino.sensor.catalog import Datasheet

    figures = {
        "range_g": Figure(value=(2.0, 4.0), kind="typ", source="t", unit="g"),
        "nonlinearity_mg": Figure(value=(2.0, 8.0), kind="max", source="t", unit="mg"),
    }
    part = PartSpec(
        name="t",
        maker="t",
        kind="digital",
        interface="SPI",
        axes=3,
        datasheet=Datasheet(title="t", revision="0"),
        figures=figures,
    )
    # ±4 g: 8 mg over ±4 g -> k2 = 2 x 8e-3 / 16.
    model = sensor_from_part(part, range_g=4.0)
    assert list(model.nonlinearity_g_per_g2) == pytest.approx([1e-3] * 3, rel=1e-12)
    assert "nonlinearity" not in [k.split("_")[0] for k in part.missing()]
