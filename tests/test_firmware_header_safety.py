"""The header `firmware-header` writes is built from validated tokens only: a hostile
calibration (its method string, its file name) or a hostile --name changes nothing but the
comment's text; gcc compiles every header and its preprocessed tokens are the baseline's."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from inclino.cli.main import main
from inclino.errors import InputError
from inclino.firmware.header import MAX_COMMENT, c_identifier, load_firmware_calibration

FIRMWARE_INCLUDE = Path(__file__).resolve().parents[1] / "firmware" / "include"
M = [[1.003, 0.002, -0.001], [-0.0015, 0.997, 0.0025], [0.001, -0.002, 1.001]]
CC = shutil.which("gcc") or shutil.which("cc")

HOSTILE_METHODS = [
    "turntable",  # the baseline
    "x *\\\n/ int injected(void) { return 42; } /*",  # backslash-newline splices '*' '/'
    "*/ int injected = 1; /*",
    "x ??/\nint injected = 1;",  # a trigraph backslash
    "a\r\nint injected = 1; //",
    "\u2028int injected = 1;\x00\x1b]0;title\x07\x1b[2J",
    "/* nested */ */ */",
    "*" * 200 + "/",
    "m" * 1_000_000,  # a huge string: the comment stays bounded
]


def _cal_file(path: Path, method: str) -> Path:
    doc = {
        "format_version": 1,
        "unit_in": "g",
        "unit_out": "g",
        "bias": [0.01, -0.02, 0.03],
        "matrix": M,
        "method": method,
    }
    path.write_text(json.dumps(doc))
    return path


def _tokens(header: Path) -> str:
    """The header after the preprocessor (comments gone): what the compiler sees."""
    assert CC is not None
    proc = subprocess.run(
        [CC, "-E", "-P", "-trigraphs", f"-I{FIRMWARE_INCLUDE}", str(header)],
        check=True,
        capture_output=True,
        text=True,
    )
    return proc.stdout


def _compile_and_run(tmp_path: Path, header: Path) -> str:
    assert CC is not None
    src = tmp_path / "t.c"
    src.write_text(
        f'#include <stdio.h>\n#include "{header.name}"\n'
        "int main(void) {\n"
        '  for (int i = 0; i < 3; i++) printf("%.9g ", (double)INCLINO_CAL.bias_g[i]);\n'
        '  for (int i = 0; i < 9; i++) printf("%.9g ", (double)INCLINO_CAL.matrix[i]);\n'
        "  return 0;\n}\n"
    )
    exe = tmp_path / "t"
    subprocess.run(
        [
            CC,
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-trigraphs",
            f"-I{FIRMWARE_INCLUDE}",
            f"-I{header.parent}",
            str(src),
            "-o",
            str(exe),
        ],  # fmt: skip
        check=True,
    )
    return subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout


@pytest.mark.skipif(CC is None, reason="no C compiler")
def test_hostile_calibrations_change_only_the_comment(tmp_path: Path) -> None:
    base_dir = tmp_path / "base"
    base_dir.mkdir()
    base = base_dir / "cal.h"
    base.write_text(load_firmware_calibration(_cal_file(base_dir / "cal.json", "t")).to_header())
    want_tokens = _tokens(base)
    want_values = _compile_and_run(base_dir, base)
    assert want_values.split()[:3] == ["0.00999999978", "-0.0199999996", "0.0299999993"]
    for i, method in enumerate(HOSTILE_METHODS):
        d = tmp_path / f"h{i}"
        d.mkdir()
        header = d / "cal.h"
        text = load_firmware_calibration(_cal_file(d / "cal.json", method)).to_header()
        assert len(text) < len(base.read_text()) + MAX_COMMENT + 10
        assert text.isascii() and all(ch == "\n" or " " <= ch <= "~" for ch in text)
        header.write_text(text)
        assert _tokens(header) == want_tokens, method[:60]
        assert _compile_and_run(d, header) == want_values


@pytest.mark.skipif(CC is None, reason="no C compiler")
def test_a_hostile_file_name_changes_only_the_comment(tmp_path: Path) -> None:
    d = tmp_path / "d"
    d.mkdir()
    cal = _cal_file(d / "a*\\\n int y; ??\x1b[2J.json", "turntable")
    header = tmp_path / "cal.h"
    header.write_text(load_firmware_calibration(cal).to_header())
    ref = tmp_path / "ref"
    ref.mkdir()
    ref_header = ref / "cal.h"
    ref_header.write_text(load_firmware_calibration(_cal_file(ref / "c.json", "t")).to_header())
    assert _tokens(header) == _tokens(ref_header)


@pytest.mark.parametrize(
    "name",
    ["int", "_Bool", "while", "class", "9lives", "a-b", "a b", "_x", "__x", "uint8_t",
     "INT8_MAX", "inclino_cal_t", "INCLINO_H", "x" * 64, "caf\u00e9", ""],
)  # fmt: skip
def test_names_that_would_not_compile_are_refused(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cal = _cal_file(tmp_path / "cal.json", "t")
    code = main(["firmware-header", str(cal), "--name", name])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("inclino: error:") and err.count("\n") == 1
    with pytest.raises(InputError):
        c_identifier(name)


@pytest.mark.skipif(CC is None, reason="no C compiler")
@pytest.mark.parametrize("name", ["MY_CAL", "cal", "Cal2", "INCLINO_CAL", "x" * 61])
def test_accepted_names_compile(name: str, tmp_path: Path) -> None:
    assert CC is not None
    header = tmp_path / "cal.h"
    fw = load_firmware_calibration(_cal_file(tmp_path / "cal.json", "t"))
    header.write_text(fw.to_header(name=name, guard=f"{name.upper()}_H"))
    src = tmp_path / "t.c"
    src.write_text(
        f'#include "cal.h"\nint main(void) {{ return {name}.matrix[0] > 1.0f ? 0 : 1; }}\n'
    )
    subprocess.run(
        [
            CC,
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            f"-I{FIRMWARE_INCLUDE}",
            f"-I{tmp_path}",
            str(src),
            "-o",
            str(tmp_path / "t"),
        ],  # fmt: skip
        check=True,
    )
