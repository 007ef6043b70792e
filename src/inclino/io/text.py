"""Text files read by inclino: UTF-8 or a one-line :class:`~inclino.errors.InputError`.

Every reader of a text file (sensor model, catalog, protocol, calibration JSON, sections)
goes through :func:`read_utf8_text`, so a missing file or a file in another encoding ends
in the same one-line message, with the byte and offset that are not UTF-8.
"""

from __future__ import annotations

from pathlib import Path

from inclino.errors import InputError

__all__ = ["read_utf8_text"]


def read_utf8_text(path: str | Path, *, what: str, hint: str, label: str | None = None) -> str:
    """The text of the UTF-8 file ``path``, a leading byte-order mark dropped.

    Parameters
    ----------
    path : str or Path
    what : str
        What the file is, for the message ``cannot read {what} {path}: {reason}``.
    hint : str
        What to do about a file that is not UTF-8, for the message
        ``{label}: not UTF-8 text (byte 0x.. at offset N): {hint}``.
    label : str or None
        How the messages name the file (default: ``path`` as given).

    Raises
    ------
    InputError
        The file cannot be read (missing, a folder, no permission) or is not UTF-8.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "latin1.toml"
    >>> _ = p.write_bytes(b"name = 'caf\\xe9'")
    >>> read_utf8_text(p, what="sensor model", hint="save it as UTF-8", label="latin1.toml")
    Traceback (most recent call last):
    ...
    inclino.errors.InputError: latin1.toml: not UTF-8 text (byte 0xe9 at offset 11): save it as UTF-8
    """
    p = Path(path)
    name = str(p) if label is None else label
    try:
        return p.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise InputError(f"cannot read {what} {name}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise InputError(
            f"{name}: not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset "
            f"{exc.start}): {hint}"
        ) from None
