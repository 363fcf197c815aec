"""Writing tilebots' output files the way a Unix tool does (docs/formats.md, "Output files").

- A regular file (new or replaced) is written atomically: a temporary file in the same
  directory, renamed over the target, so it appears whole or not at all. A new file gets mode
  ``0666 & ~umask``; a replaced file keeps its mode (and, as root, its owner).
- A symlink is followed: the file it points to is written, the link stays.
- A character device or a FIFO (``/dev/null``, ``/dev/full``, ``/dev/stdout``, ``>(cat)``) is
  written straight into, never replaced; ``-`` is standard output.
- Refused, before anything is written: an empty name, a directory, a block device or socket, a
  read-only file, a missing directory, and a target that is one of the command's inputs.

A command names all its outputs at once, before any work, in :func:`check_outputs`: each
:class:`Output` with the option that names it, so that one refusal says which option and path.
Besides the rules above it refuses two outputs that are one file (``./a``, ``a`` and a link to
``a`` are one file; two discarding devices such as ``/dev/null`` are allowed), and, for an
output that must be a regular file (a recording, a journal, a bridge's log: ``stream`` off),
standard output, a device and a FIFO.

Every failure is an :class:`OutputError` naming the target as the user gave it, never the
temporary file. A temporary file is removed on any exception, including the ones the CLI
raises from its signal handlers; :func:`remove_pending` removes any left when the stack could
not unwind through the writer.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import stat
import sys
from collections.abc import Iterable
from dataclasses import dataclass

STDOUT = "-"

# Temporary files being written now; the CLI's last-resort cleanup removes what is left here.
_pending: set[str] = set()


class OutputError(Exception):
    """An output that cannot or must not be written; the message is one line naming it."""


def describe(error: OSError) -> str:
    """``strerror`` in the house style ("no space left on device")."""
    text = error.strerror or str(error)
    return text[:1].lower() + text[1:]


# Where names are kernel objects, not files to replace: /dev/stdout, /dev/fd/63 (a shell's
# >(...)) and /proc/self/fd/N are links to whatever the descriptor is (a pipe, a terminal).
IN_PLACE = ("/dev/", "/proc/")


def is_stdout(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is standard output: ``-``, or a name of the file descriptor 1 is
    (``/dev/stdout``, ``/proc/self/fd/1``, the terminal's own device, the file ``>`` opened)."""
    name = os.fspath(path)
    if name == STDOUT:
        return True
    try:
        here, out = os.stat(name), os.fstat(sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        return False  # no such file, or stdout is not a real descriptor (captured in tests)
    return (here.st_dev, here.st_ino) == (out.st_dev, out.st_ino)


def in_place(path: str, status: os.stat_result | None) -> bool:
    """Whether ``path`` is written into rather than replaced: a device, a FIFO, or anything
    under /dev or /proc."""
    if status is None:
        return False
    return not stat.S_ISREG(status.st_mode) or os.path.abspath(path).startswith(IN_PLACE)


def _resolved(path: str) -> tuple[str, os.stat_result | None]:
    """Where to write ``path`` and its status (``None``: absent). A file to replace is named
    by its real path (symlinks followed, so the link stays); a device, FIFO or /dev, /proc
    name as given (resolving /dev/stdout would name a pipe that has no path)."""
    try:
        status = os.stat(path)
    except FileNotFoundError:
        status = None
    if in_place(path, status):
        return path, status
    return os.path.realpath(path), status


def _same_file(status: os.stat_result, inputs: Iterable[str | os.PathLike[str]]) -> bool:
    for source in inputs:
        try:
            other = os.stat(source)
        except OSError:
            continue
        if (other.st_dev, other.st_ino) == (status.st_dev, status.st_ino):
            return True
    return False


def check_writable(
    path: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str]] = ()
) -> None:
    """Raise an :class:`OutputError` if ``path`` cannot or must not be written, so a command
    can refuse before it spends minutes planning (nothing done is then lost)."""
    name = os.fspath(path)
    if name == "":
        raise OutputError("output file name is empty (use - for standard output)")
    if name == STDOUT:
        return
    try:
        real, status = _resolved(name)
    except OSError as error:
        raise OutputError(f"{name}: {describe(error)}") from None
    if status is None:
        directory = os.path.dirname(real) or "."
        if not os.path.isdir(directory):
            raise OutputError(f"{name}: its folder does not exist")
        if not os.access(directory, os.W_OK):
            raise OutputError(f"{name}: its folder is not writable")
        return
    mode = status.st_mode
    if stat.S_ISDIR(mode):
        raise OutputError(f"{name}: is a folder, not a file")
    if stat.S_ISBLK(mode) or stat.S_ISSOCK(mode):
        raise OutputError(f"{name}: is a block device or socket, not a file")
    if _same_file(status, inputs):
        raise OutputError(f"{name}: is an input of this command; refusing to overwrite it")
    if in_place(real, status):
        return
    # Root passes os.access on any file, so a file nobody may write counts as read-only too.
    if not os.access(real, os.W_OK) or not mode & 0o222:
        raise OutputError(f"{name}: is read-only")
    if not os.access(os.path.dirname(real) or ".", os.W_OK):
        raise OutputError(f"{name}: its folder is not writable")


def write_text_atomically(
    path: str | os.PathLike[str], text: str, inputs: Iterable[str | os.PathLike[str]] = ()
) -> None:
    """Write ``text`` to ``path`` as described in the module docstring."""
    inputs = tuple(inputs)
    check_writable(path, inputs)
    name = os.fspath(path)
    if is_stdout(name):
        # Through the stream: its offset (`>`, `>>`) and buffering stay right.
        _write_stream(text)
        return
    data = text.encode("utf-8")
    real, status = _resolved(name)
    try:
        if in_place(real, status):
            _write_into(real, data)
        else:
            _replace(real, data, status)
    except OSError as error:
        raise OutputError(f"{name}: {describe(error)}") from None


def _write_stream(text: str) -> None:
    stream = sys.stdout
    try:
        stream.write(text)
        stream.flush()
    except BrokenPipeError:
        raise
    except OSError as error:
        raise OutputError(f"standard output: {describe(error)}") from None


def _write_all(descriptor: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(descriptor, view) :]


def _write_into(real: str, data: bytes) -> None:
    """Written in place; O_TRUNC empties a regular file behind /dev/stdout and means nothing
    to a device or FIFO."""
    descriptor = os.open(real, os.O_WRONLY | os.O_NOCTTY | os.O_TRUNC)
    try:
        _write_all(descriptor, data)
    finally:
        os.close(descriptor)


def _replace(real: str, data: bytes, status: os.stat_result | None) -> None:
    directory, base = os.path.split(real)
    while True:
        temporary = os.path.join(directory, f".{base}.{secrets.token_hex(4)}.tmp")
        _pending.add(temporary)
        try:
            # 0o666 goes through the umask, as any new file does.
            descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:
            _pending.discard(temporary)
        except BaseException:
            _pending.discard(temporary)
            raise
    try:
        try:
            if status is not None:
                os.fchmod(descriptor, stat.S_IMODE(status.st_mode))
                if os.geteuid() == 0 and (status.st_uid, status.st_gid) != (0, 0):
                    os.fchown(descriptor, status.st_uid, status.st_gid)
            _write_all(descriptor, data)
            os.fsync(descriptor)
        finally:
            os.close(descriptor)
        os.replace(temporary, real)
    except BaseException:
        _unlink(temporary)
        raise
    finally:
        _pending.discard(temporary)


def _unlink(temporary: str) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(temporary)


def remove_pending() -> None:
    """Remove every temporary file still being written (the CLI calls this when it stops)."""
    for temporary in tuple(_pending):
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        _pending.discard(temporary)


@dataclass(frozen=True)
class Output:
    """One output of a command: the option that names it (``-o``, ``--save``), the path as
    given, whether it may be a stream (standard output, a device or FIFO written into) and the
    files written beside it under other names (a recording's ``NAME.partial.rrd``)."""

    option: str
    path: str
    stream: bool = True
    beside: tuple[str, ...] = ()

    def named(self, path: str | None = None) -> str:
        """``option path`` for a message; a file beside the output says whose it is."""
        shown = self.path if path is None or path == self.path else f"{self.path} (its {path})"
        return f"{self.option} {shown}"


def _identity(path: str) -> tuple[object, ...]:
    """What makes two names one file: device and inode of an existing file, else the real
    path (``./a``, ``a`` and a link to ``a`` agree)."""
    try:
        status = os.stat(path)
    except OSError:
        return ("path", os.path.realpath(path))
    return ("file", status.st_dev, status.st_ino)


def _discards(path: str) -> bool:
    """Whether writing to ``path`` twice loses nothing: a character device that is not
    standard output (``/dev/null``)."""
    try:
        return stat.S_ISCHR(os.stat(path).st_mode) and not is_stdout(path)
    except OSError:
        return False


def _check_regular(output: Output, path: str) -> None:
    """An output that must be a regular file: no stream, device, FIFO or socket."""
    if path == STDOUT or is_stdout(path):
        raise OutputError(f"{output.named(path)}: must be a file, not standard output")
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return  # absent (its folder is checked by check_writable) or unreadable: said there
    if not stat.S_ISREG(mode) and not stat.S_ISDIR(mode):
        raise OutputError(f"{output.named(path)}: is a device, FIFO or socket, not a file")


def check_outputs(
    outputs: Iterable[Output | None], inputs: Iterable[str | os.PathLike[str] | None] = ()
) -> None:
    """Refuse, with one :class:`OutputError` naming the option and the path, any of
    ``outputs`` (``None``: an option not given) that cannot or must not be written: the rules
    of :func:`check_writable`, an output that is one of ``inputs`` or another output, and a
    stream where a regular file is needed. Call it before any work starts."""
    sources = [os.fspath(source) for source in inputs if source is not None]
    taken: dict[tuple[object, ...], str] = {}
    for output in outputs:
        if output is None:
            continue
        if output.path == "":
            hint = " (use - for standard output)" if output.stream else ""
            raise OutputError(f"{output.option}: the file name is empty{hint}")
        for path in (output.path, *output.beside):
            if not output.stream:
                _check_regular(output, path)
            try:
                check_writable(path, sources)
            except OutputError as error:
                reason = str(error).removeprefix(f"{path}: ")
                raise OutputError(f"{output.named(path)}: {reason}") from None
            identity = ("stdout",) if is_stdout(path) else _identity(path)
            if identity in taken and not _discards(path):
                raise OutputError(
                    f"{output.named(path)}: is also {taken[identity]}; one file cannot hold both"
                )
            taken.setdefault(identity, output.named(path))
