"""Shared test configuration: where the shared recordings are, the Hypothesis profiles, the
C core fixture."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import settings

from inclino.firmware.chain import FirmwareCore, FirmwareNotBuilt, build_firmware

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"

# Hypothesis: in CI (CI=true) every run draws the same examples (derandomize: a fixed seed
# per test, no example database), so a red CI run is a real change, not a lucky draw; the
# bugs the properties have found are pinned with @example and run in every profile.
# Locally the default profile explores new examples each run. Loaded here, before the test
# modules build their @settings (which inherit what they do not set).
settings.register_profile("ci", derandomize=True, database=None, deadline=None)
settings.register_profile("dev", deadline=None)
if os.environ.get("CI", "").lower() in ("true", "1", "yes"):
    settings.load_profile("ci")


@pytest.fixture
def shared_data() -> Path:
    """The folder of real recordings beside the repository (skip if it is not there)."""
    if not SHARED_DATA.is_dir():
        pytest.skip("the shared recordings (../shared/data) are not beside this checkout")
    return SHARED_DATA


@pytest.fixture(scope="session")
def core(tmp_path_factory: pytest.TempPathFactory) -> FirmwareCore:
    """The C core's shared library through ctypes: the one `make test-firmware` built
    (INCLINO_FIRMWARE_LIB), else built here with CMake into a temporary folder."""
    try:
        return FirmwareCore()
    except (FirmwareNotBuilt, RuntimeError):
        pass
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed: the C core cannot be built for the ctypes tests")
    firmware = REPO_ROOT / "firmware"  # the tests' own tree (also in an unpacked sdist)
    return FirmwareCore(build_firmware(tmp_path_factory.mktemp("firmware"), source_dir=firmware))


@pytest.fixture
def numpy_kernels(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Run the test on the numpy kernels (INCLINO_KERNELS=numpy): the tests of the numpy
    fast paths against the plain numpy references, bit for bit."""
    from inclino import _kernels

    monkeypatch.setenv("INCLINO_KERNELS", "numpy")
    _kernels.reset()
    yield
    _kernels.reset()
