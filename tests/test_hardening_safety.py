"""The report escapes every user-provided string; loaders never execute data."""

from __future__ import annotations

import ast
import json
import sys
from pathlib import Path

import pytest

from inclino.calibration import CalibrationResult
from inclino.cli.main import main

sys.path.insert(0, str(Path(__file__).resolve().parent))
from corpus.generate import baseline_turntable_csv  # noqa: E402

SRC = Path(__file__).resolve().parents[1] / "src" / "inclino"
ATTACK = '<script>alert("x")</script><img src=x onerror=alert(1)>'


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict]:
    d = tmp_path_factory.mktemp("report")
    # A recording whose file name and comments carry markup.
    rec = d / "<img src=x onerror=alert(1)>.csv"
    rec.write_text(f"# sensor: {ATTACK}\n# note: {ATTACK}\n" + baseline_turntable_csv())
    cal = d / "cal<b>.json"
    data = json.loads(
        CalibrationResult(
            bias=[0.0, 0.0, 0.0],
            matrix=[[1, 0, 0], [0, 1, 0], [0, 0, 1]],
            unit_in="g",
            unit_out="g",
            method="turntable",
            gravity=1.0,
            residual_rms=0.0,
            parameter_covariance=[[0.0] * 12] * 12,
        ).to_json()
    )
    data["method"] = ATTACK
    data["warnings"] = [ATTACK]
    cal.write_text(json.dumps(data))
    out = d / "out"
    code = main(
        [
            "report",
            "--bias",
            "0.012",
            "--noise",
            "0.001",
            "--title",
            ATTACK,
            "--recording",
            str(rec),
            "--calibration",
            str(cal),
            "--samples",
            "100",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    return (out / "report.html").read_text(encoding="utf-8"), json.loads(
        (out / "report.json").read_text(encoding="utf-8")
    )


def test_no_user_markup_reaches_the_html(report: tuple[str, dict]) -> None:
    html, _ = report
    for raw in ("<script>alert", "<img src=x", "<b>.json"):
        assert raw not in html, raw
    # It is shown, escaped: the user sees what they typed.
    assert "&lt;script&gt;alert(" in html or "&lt;script&gt;" in html


def test_the_json_keeps_the_strings_as_given(report: tuple[str, dict]) -> None:
    _, doc = report

    def strings(x: object) -> list[str]:
        if isinstance(x, str):
            return [x]
        if isinstance(x, dict):
            return [s for k, v in x.items() for s in strings(k) + strings(v)]
        if isinstance(x, list):
            return [s for v in x for s in strings(v)]
        return []

    assert ATTACK in strings(doc)


_FORBIDDEN_CALLS = {
    ("pickle", "load"),
    ("pickle", "loads"),
    ("marshal", "loads"),
    ("marshal", "load"),
    ("shelve", "open"),
    ("yaml", "load"),
    ("yaml", "unsafe_load"),
    ("yaml", "full_load"),
    ("dill", "load"),
    ("dill", "loads"),
    ("joblib", "load"),
}


def test_loaders_never_execute_data() -> None:
    """No eval/exec, no pickle/marshal/unsafe YAML, no np.load(allow_pickle=True) in src."""
    findings = []
    for path in sorted(SRC.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                if any(
                    n.split(".")[0] in ("pickle", "marshal", "shelve", "dill", "yaml")
                    for n in names
                ):
                    findings.append(f"{path.name}:{node.lineno} imports {names}")
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            if isinstance(f, ast.Name) and f.id in ("eval", "exec", "compile", "__import__"):
                findings.append(f"{path.name}:{node.lineno} calls {f.id}")
            if (
                isinstance(f, ast.Attribute)
                and isinstance(f.value, ast.Name)
                and (f.value.id, f.attr) in _FORBIDDEN_CALLS
            ):
                findings.append(f"{path.name}:{node.lineno} calls {f.value.id}.{f.attr}")
            for kw in node.keywords:
                if kw.arg == "allow_pickle" and not (
                    isinstance(kw.value, ast.Constant) and kw.value.value is False
                ):
                    findings.append(f"{path.name}:{node.lineno} allow_pickle")
    assert findings == []


def test_toml_and_json_are_read_as_data() -> None:
    """The TOML loaders use tomllib and the JSON loaders json: data-only parsers."""
    for name in ("sensor/catalog.py", "sensor/io.py"):
        assert "tomllib.loads" in (SRC / name).read_text()
    for name in ("calibration/result.py", "calibration/six_position.py", "firmware/header.py"):
        assert "json.loads" in (SRC / name).read_text()
