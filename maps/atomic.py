"""Atomic file output: every file tilebots writes appears whole or not at all."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def check_writable(path: str | os.PathLike[str]) -> None:
    """Raise a clean ``OSError`` naming ``path`` if it cannot be written, so a command can
    refuse before it spends minutes planning (nothing done is then lost)."""
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise IsADirectoryError(21, "is a directory, not a file", str(path))
    if not directory.is_dir():
        raise FileNotFoundError(2, "its directory does not exist", str(path))
    if not os.access(directory, os.W_OK):
        raise PermissionError(13, "its directory is not writable", str(path))


def write_text_atomically(path: str | os.PathLike[str], text: str) -> None:
    """Write a whole file or nothing: a crash leaves no partial output behind."""
    check_writable(path)
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=directory)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
