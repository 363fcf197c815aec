"""Reading `.rrd` files back for the tests: the entities a recording holds, their rows on a
timeline (a sequence, or seconds), the value a component has at the end of a timeline; and
`rerun rrd verify`."""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any

import pyarrow as pa
import rerun as rr
from rerun.chunk import RrdReader
from tilebots.bridge.rerun_adapter.session import rerun_binary


def chunks(path: Path) -> dict[str, list[Any]]:
    """Entity path (without the leading '/') -> its chunks."""
    found: dict[str, list[Any]] = {}
    for chunk in RrdReader(path).stream().to_chunks():
        found.setdefault(str(chunk.entity_path).lstrip("/"), []).append(chunk)
    return found


def rows(entity_chunks: list[Any], timeline: str) -> int:
    """Rows of an entity on ``timeline`` (static rows are not counted)."""
    return sum(c.num_rows for c in entity_chunks if timeline in c.timeline_names)


def last(entity_chunks: list[Any], timeline: str, column: str) -> Any:
    """The value of ``column`` in the entity's row with the largest ``timeline`` time."""
    best_time, best_value = None, None
    for chunk in entity_chunks:
        if timeline not in chunk.timeline_names:
            continue
        batch: pa.RecordBatch = chunk.to_record_batch()
        if column not in batch.schema.names:
            continue
        times = times_of(batch.column(timeline))
        values = batch.column(column).to_pylist()
        for time, value in zip(times, values, strict=True):
            if value is not None and (best_time is None or time >= best_time):
                best_time, best_value = time, value
    return best_value


def times_of(column: pa.Array) -> list:
    """A timeline's column as numbers: sequences as they are, durations in seconds."""
    if pa.types.is_duration(column.type):
        return [None if v is None else v / 1e9 for v in column.cast(pa.int64()).to_pylist()]
    return column.to_pylist()


def table(entity_chunks: list[Any], timeline: str, column: str) -> list[tuple]:
    """Every ``(time, value)`` row of ``column`` on ``timeline``, in time order."""
    found: list[tuple] = []
    for chunk in entity_chunks:
        if timeline not in chunk.timeline_names:
            continue
        batch: pa.RecordBatch = chunk.to_record_batch()
        if column in batch.schema.names:
            times = times_of(batch.column(timeline))
            found += zip(times, batch.column(column).to_pylist(), strict=True)
    return sorted(found, key=lambda row: row[0])


def static(entity_chunks: list[Any], column: str) -> Any:
    """The static value of ``column`` (the last one logged)."""
    value = None
    for chunk in entity_chunks:
        if chunk.is_static:
            batch: pa.RecordBatch = chunk.to_record_batch()
            if column in batch.schema.names:
                value = batch.column(column).to_pylist()[-1]
    return value


def verify(path: Path) -> None:
    done = subprocess.run(
        [rerun_binary(), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stdout + done.stderr


def file_recording(path: Path, run_id: str = "test") -> rr.RecordingStream:
    """A recording to ``path`` only (the tests' conftest sets strict mode)."""
    recording = rr.RecordingStream(application_id="tilebots", recording_id=run_id)
    recording.set_sinks(rr.FileSink(path))
    return recording


def finish(recording: rr.RecordingStream) -> None:
    recording.flush()
    recording.disconnect()
