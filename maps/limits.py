"""The size limits on what tilebots reads (docs/formats.md, "Limits").

Every input is read with a bound, so an endless or huge input (``/dev/zero``, a runaway
generator) fails fast with a clear error instead of growing memory without bound.
"""

from __future__ import annotations

import errno
import os
import stat

MAX_SIDE = 4_096
"""A map has at most this many rows and this many columns."""
MAX_CELLS = 1_048_576
"""... and at most this many cells (1024 x 1024, or 4096 x 256)."""
MAX_MAP_BYTES = 8 * 2**20
"""A map file is at most 8 MiB (grid, comments and line ends)."""
MAX_DOCUMENT_BYTES = 256 * 2**20
"""A plan or schedule file is at most 256 MiB."""
MAX_PLAN_MOVES = 2_000_000
"""A plan holds at most this many moves."""
MAX_JOURNAL_BYTES = 520 * 2**20
"""A run journal is at most 520 MiB: its header holds a map, a plan and a schedule."""
MAX_JOURNAL_LINE_BYTES = 64 * 2**10
"""... and each of its lines after the header at most 64 KiB (a tick, or how the run ended)."""
MAX_NESTING = 64
"""A JSON document nests arrays and objects at most this deep (a plan needs 4)."""
MAX_ACTION_TICKS = 100
"""An action takes at most this many ticks (a duration scales every schedule)."""


class TooLarge(ValueError):
    """An input past its limit; the caller words the error."""


class NotRegular(ValueError):
    """An input that must be a regular file is a device, a FIFO or a socket."""


def read_bounded(path: str | os.PathLike[str], limit: int) -> bytes:
    """The bytes of ``path``, or :class:`TooLarge` as soon as more than ``limit`` are seen
    (read in chunks, so a device that never ends costs ``limit`` bytes, not more)."""
    chunks: list[bytes] = []
    size = 0
    with open(path, "rb") as stream:
        while True:
            chunk = stream.read(min(1 << 20, limit + 1 - size))
            if not chunk:
                return b"".join(chunks)
            chunks.append(chunk)
            size += len(chunk)
            if size > limit:
                raise TooLarge(f"larger than the limit of {limit // 2**20} MiB")


def read_regular(path: str | os.PathLike[str], limit: int) -> bytes:
    """The bytes of the regular file ``path``: a device, FIFO or socket is refused before it is
    read (an endless ``/dev/zero``, a FIFO with no writer), a file over ``limit`` from its size."""
    # O_NONBLOCK: opening a FIFO with no writer returns at once instead of waiting for one.
    descriptor = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(descriptor, "rb") as stream:
        status = os.fstat(descriptor)
        if stat.S_ISDIR(status.st_mode):
            raise IsADirectoryError(errno.EISDIR, "is a directory", os.fspath(path))
        if not stat.S_ISREG(status.st_mode):
            raise NotRegular("is not a regular file (a device, a FIFO or a socket)")
        if status.st_size > limit:
            raise TooLarge(f"larger than the limit of {limit // 2**20} MiB")
        raw = stream.read(limit + 1)
    if len(raw) > limit:  # grown since the fstat
        raise TooLarge(f"larger than the limit of {limit // 2**20} MiB")
    return raw


def read_input(
    path: str | os.PathLike[str],
    kind: str,
    limit: int,
    error: type[ValueError],
    regular: bool = False,
) -> bytes:
    """:func:`read_bounded` (with ``regular``, :func:`read_regular`) with every failure as one
    ``error`` naming ``path`` and ``kind`` ("map", "plan", "schedule", "journal")."""
    try:
        return read_regular(path, limit) if regular else read_bounded(path, limit)
    except FileNotFoundError:
        raise error(f"{path}: no such {kind} file") from None
    except IsADirectoryError:
        raise error(f"{path}: is a directory, not a {kind} file") from None
    except OSError as failure:
        raise error(f"{path}: cannot read {kind} file ({failure.strerror})") from None
    except (TooLarge, NotRegular) as failure:
        raise error(f"{path}: {kind} file {failure}") from None


def decode_utf8(raw: bytes, source: str, error: type[ValueError]) -> str:
    """UTF-8 text (a byte-order mark dropped), or an ``error`` at ``source:line:col``."""
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as failure:
        line = raw.count(b"\n", 0, failure.start) + 1
        column = failure.start - (raw.rfind(b"\n", 0, failure.start) + 1) + 1
        raise error(f"{source}:{line}:{column}: expected UTF-8 text ({failure.reason})") from None
