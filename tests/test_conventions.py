"""docs/conventions.md's table of constants is the code's: each value, its one module, and no
second definition of the same name (nor a bare standard gravity) anywhere in the package."""

from __future__ import annotations

import ast
import importlib
import math
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "conventions.md"
PACKAGE = ROOT / "src" / "inclino"
ROW = re.compile(
    r"^\| `([A-Z][A-Z0-9_]*)` \| `([^`]+)` \| [^|]*(?:\\\|[^|]*)*\| `(inclino[\w.]*)` \|$"
)


def _table() -> list[tuple[str, str, str]]:
    text = DOC.read_text(encoding="utf-8")
    section = text.split("## Constants", 1)[1].split("\n## ", 1)[0]
    rows = [ROW.match(line) for line in section.splitlines() if line.startswith("| `")]
    assert rows and all(rows), (
        "every row of the constants table: | `NAME` | `value` | unit | `module` |"
    )
    return [(m[1], m[2], m[3]) for m in rows if m is not None]


def _module_level_definitions() -> dict[str, list[str]]:
    """NAME -> the modules of the package that assign it at module level."""
    out: dict[str, list[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        module = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        module = module.removesuffix(".__init__")
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            targets = (
                [node.target]
                if isinstance(node, ast.AnnAssign)
                else node.targets
                if isinstance(node, ast.Assign)
                else []
            )
            for t in targets:
                if isinstance(t, ast.Name):
                    out.setdefault(t.id, []).append(module)
    return out


TABLE = _table()


def test_the_table_lists_the_constants_of_the_decisions() -> None:
    names = {name for name, _, _ in TABLE}
    assert {"G_N_MPS2", "BIAS_INSTABILITY_FACTOR", "NEAR_SINGULAR_PITCH_RAD"} <= names


@pytest.mark.parametrize(("name", "value", "module"), TABLE, ids=[r[0] for r in TABLE])
def test_each_constant_is_the_codes_and_defined_once(name: str, value: str, module: str) -> None:
    got = getattr(importlib.import_module(module), name)
    want = eval(value, {"math": math})  # the table's value, written as a Python expression
    if isinstance(want, float):
        assert got == pytest.approx(want, rel=1e-15, abs=0.0)
    else:
        assert got == want
    assert _module_level_definitions()[name] == [module], "one definition, imported elsewhere"


def _float_constants(path: Path) -> list[tuple[int, float]]:
    return [
        (node.lineno, node.value)
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(node, ast.Constant) and isinstance(node.value, float)
    ]


def test_standard_gravity_and_the_allan_factor_are_never_written_again() -> None:
    """No 9.80665 or 0.664... literal in the package's code but the one definition
    (docstrings are strings, not float literals, and may state the value)."""
    found = [
        f"{path.relative_to(PACKAGE)}:{line}"
        for path in sorted(PACKAGE.rglob("*.py"))
        if path.name != "units.py"
        for line, v in _float_constants(path)
        if v == 9.80665 or abs(v - 0.664) < 5e-4
    ]
    assert found == []
