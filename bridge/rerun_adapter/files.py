"""The files of a recording, without importing rerun: where ``--save PATH`` writes until the
run ends, the output that option is for the command's checks, and whether a file is a
recording at all (``tilebots view``)."""

from __future__ import annotations

import os
from pathlib import Path

from tilebots.maps.atomic import Output

MAGIC = b"RRF"
"""How an ``.rrd`` file begins (``RRF2`` and its version byte in rerun 0.41; ``RRF0``/``RRF1``
in older ones)."""


def saved_path(path: str | os.PathLike[str]) -> Path:
    """The file ``--save PATH`` puts the recording in: a link is followed (the link stays, as
    with every other output, maps/atomic.py)."""
    return Path(os.path.realpath(path))


def partial_path(path: str | os.PathLike[str]) -> Path:
    """Where ``--save PATH`` writes until the run ends: ``run.rrd`` -> ``run.partial.rrd``."""
    path = Path(path)
    stem = path.name[: -len(".rrd")] if path.name.endswith(".rrd") else path.name
    return path.with_name(f"{stem}.partial.rrd")


def save_output(path: str) -> Output:
    """``--save PATH`` as an output to check: a regular file (the SDK's file sink cannot write
    into a device or FIFO, and renames its file over the target), with its partial file."""
    beside = str(partial_path(saved_path(path))) if path else ""
    return Output("--save", path, stream=False, beside=(beside,) if beside else ())


def is_recording(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` begins as an ``.rrd`` recording does."""
    with open(path, "rb") as file:
        return file.read(len(MAGIC)) == MAGIC
