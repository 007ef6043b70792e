"""Where the C core's library comes from: the variable, a checkout, or a one-line refusal."""

from __future__ import annotations

from pathlib import Path

import pytest

from inclino.firmware import build
from inclino.firmware.binding import FirmwareCore
from inclino.firmware.build import LIBRARY_ENV, FirmwareNotBuilt


def test_the_variable_names_the_library(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv(LIBRARY_ENV, str(tmp_path / "lib.so"))
    assert build.default_library_path() == tmp_path / "lib.so"


def test_a_checkout_has_its_build_folder(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(LIBRARY_ENV, raising=False)
    root = build.checkout_root()
    if root is None:
        pytest.skip("inclino is installed here, not run from a checkout")
    assert (root / "firmware" / "CMakeLists.txt").is_file()
    assert build.default_library_path() == root / "build" / "firmware" / "libinclino.so"


def test_an_installed_package_says_so_in_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the variable and without a checkout (a wheel), a clear one-line error."""
    monkeypatch.delenv(LIBRARY_ENV, raising=False)
    monkeypatch.setattr(build, "checkout_root", lambda: None)
    for call in (build.default_library_path, build.build_firmware, FirmwareCore):
        with pytest.raises(FirmwareNotBuilt) as exc:
            call()
        message = str(exc.value)
        assert "\n" not in message and LIBRARY_ENV in message


def test_a_missing_file_is_refused(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv(LIBRARY_ENV, str(tmp_path / "absent.so"))
    with pytest.raises(FirmwareNotBuilt, match="not found"):
        FirmwareCore()
