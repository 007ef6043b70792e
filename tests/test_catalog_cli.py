"""``inclino catalog`` and ``inclino catalog show``: tables, JSON, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from inclino.cli.main import main
from inclino.sensor.catalog import load_catalog


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_list_json_has_every_part_with_missing(capsys):
    code, out, _ = _run(capsys, "catalog", "--json")
    assert code == 0
    rows = json.loads(out)
    catalog = load_catalog()
    assert [r["name"] for r in rows] == list(catalog)
    for r in rows:
        assert r["missing"] == list(catalog[r["name"]].missing())
        assert {"maker", "kind", "interface", "axes", "datasheet", "figures"} <= set(r)


def test_list_table_names_parts_and_lacks(capsys):
    code, out, _ = _run(capsys, "catalog")
    assert code == 0
    assert "ADXL325" in out and "lacks" in out


def test_show_json_carries_sources(capsys):
    code, out, _ = _run(capsys, "catalog", "show", "adxl345", "--json")
    assert code == 0
    part = json.loads(out)
    assert part["name"] == "ADXL345"
    nd = part["figures"]["noise_density_ug_per_rthz"]
    assert nd["value"] == [290, 290, 430] and nd["unit"] == "ug/sqrt(Hz)" and nd["source"]
    assert all(f["source"] and f["kind"] for f in part["figures"].values())


def test_show_table_prints_sources_and_lacks(capsys):
    code, out, _ = _run(capsys, "catalog", "show", "ADXL325")
    assert code == 0
    assert "sensitivity_mv_per_g" in out and "174" in out and "lacks" in out


def test_unknown_part_is_one_line_exit_2(capsys):
    code, out, err = _run(capsys, "catalog", "show", "ADXL999")
    assert code == 2 and out == ""
    assert err.startswith("inclino: error: no part 'ADXL999'") and err.count("\n") == 1


def test_bad_catalog_file_is_one_line_exit_2(capsys, tmp_path: Path):
    bad = tmp_path / "mine.toml"
    bad.write_text(
        'schema_version = 1\n[[part]]\nname = "X1"\nmaker = "M"\nkind = "digital"\n'
        'interface = "SPI"\naxes = 3\ndatasheet = {title = "t", revision = "r"}\n'
        'noise_density_ug_per_rthz = {value = 100, kind = "typ"}\n',
        encoding="utf-8",
    )
    code, _, err = _run(capsys, "catalog", "--file", str(bad))
    assert code == 2
    assert "X1" in err and "noise_density_ug_per_rthz" in err and "source" in err
    code, _, err = _run(capsys, "catalog", "show", "X1", "--file", str(bad))
    assert code == 2 and "source" in err
