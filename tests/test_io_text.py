"""inclino.io.text: the one reader of UTF-8 text files."""

from __future__ import annotations

from pathlib import Path

import pytest

from inclino.errors import InputError
from inclino.io.text import read_utf8_text


def test_reads_utf8_and_drops_a_byte_order_mark(tmp_path: Path) -> None:
    p = tmp_path / "a.toml"
    p.write_bytes("\ufeffname = 'Gr\u00fc\u00dfe'\n".encode())
    assert read_utf8_text(p, what="x", hint="y") == "name = 'Gr\u00fc\u00dfe'\n"


def test_not_utf8_names_the_byte_offset_and_hint(tmp_path: Path) -> None:
    p = tmp_path / "b.json"
    p.write_bytes(b'{"a": "caf\xe9"}')
    with pytest.raises(InputError) as info:
        read_utf8_text(p, what="calibration", hint="is it a calibration JSON?")
    assert str(info.value) == (
        f"{p}: not UTF-8 text (byte 0xe9 at offset 10): is it a calibration JSON?"
    )


def test_missing_file_and_folder(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"^cannot read the catalog .*missing\.toml: "):
        read_utf8_text(tmp_path / "missing.toml", what="the catalog", hint="")
    with pytest.raises(InputError, match=r"^cannot read sections short: "):
        read_utf8_text(tmp_path, what="sections", hint="", label="short")
