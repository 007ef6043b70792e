"""Where the C core's shared library comes from: a file named by ``INCLINO_FIRMWARE_LIB``, or
the CMake build of a source checkout's ``firmware/``.

An installed package has no firmware sources: there the library must be built from a checkout
(``make test-firmware``) and named by the environment variable; without it,
:func:`default_library_path` and :func:`build_firmware` raise :class:`FirmwareNotBuilt` with a
one-line message saying so.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

__all__ = [
    "LIBRARY_ENV",
    "FirmwareNotBuilt",
    "build_firmware",
    "checkout_root",
    "default_library_path",
]

#: Environment variable naming the built shared library.
LIBRARY_ENV = "INCLINO_FIRMWARE_LIB"
#: Where a source checkout builds the library, relative to its root (``make test-firmware``).
CHECKOUT_BUILD_DIR = Path("build") / "firmware"
LIBRARY_NAME = "libinclino.so"


class FirmwareNotBuilt(RuntimeError):
    """The shared library of the C core was not found (build it with ``make test-firmware``)."""


def checkout_root() -> Path | None:
    """The root of the source checkout this package runs from (the folder holding
    ``firmware/CMakeLists.txt`` beside ``src/inclino``), or None for an installed package."""
    root = Path(__file__).resolve().parents[3]
    if (root / "firmware" / "CMakeLists.txt").is_file() and (root / "src" / "inclino").is_dir():
        return root
    return None


def default_library_path() -> Path:
    """``$INCLINO_FIRMWARE_LIB`` if set, else ``build/firmware/libinclino.so`` in the checkout.

    Raises
    ------
    FirmwareNotBuilt
        Neither the variable nor a checkout (an installed package).
    """
    env = os.environ.get(LIBRARY_ENV)
    if env:
        return Path(env)
    root = checkout_root()
    if root is None:
        raise FirmwareNotBuilt(
            f"no firmware library: set {LIBRARY_ENV} to a built {LIBRARY_NAME} (an installed "
            "inclino has no firmware sources; build it in a checkout with `make test-firmware`)"
        )
    return root / CHECKOUT_BUILD_DIR / LIBRARY_NAME


def _checkout() -> Path:
    root = checkout_root()
    if root is None:
        raise FirmwareNotBuilt(
            "no firmware sources in an installed inclino: give source_dir (a checkout's "
            f"firmware/) and build_dir, or set {LIBRARY_ENV} to a built {LIBRARY_NAME}"
        )
    return root


def build_firmware(
    build_dir: str | Path | None = None, *, source_dir: str | Path | None = None
) -> Path:
    """Configure and build the C core with CMake; return the shared library's path.

    Parameters
    ----------
    build_dir : str or Path, optional
        Default: ``build/firmware`` in the checkout.
    source_dir : str or Path, optional
        The folder holding the core's ``CMakeLists.txt``; default the checkout's ``firmware/``.

    Raises
    ------
    FirmwareNotBuilt
        When cmake is not installed, a folder is not given and there is no checkout, or the
        build fails (the message has the tool's output).
    """
    src = Path(source_dir) if source_dir is not None else _checkout() / "firmware"
    build = Path(build_dir) if build_dir is not None else _checkout() / CHECKOUT_BUILD_DIR
    if shutil.which("cmake") is None:
        raise FirmwareNotBuilt("cmake is not installed: cannot build the firmware core")
    for cmd in (
        ["cmake", "-S", str(src), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release"],
        ["cmake", "--build", str(build), "--target", "inclino_shared"],
    ):
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise FirmwareNotBuilt(f"{' '.join(cmd[:2])} failed:\n{proc.stdout}{proc.stderr}")
    return build / LIBRARY_NAME
