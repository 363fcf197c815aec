"""Rows kept per entity and sent as columns.

One ``log`` call costs far more than the row it carries (tens to hundreds of microseconds,
most of it building the archetype), so the loggers keep rows and send them with
``send_columns``: one call per entity per batch.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import rerun as rr
from tilebots.bridge.rerun_adapter import scene


@dataclass
class Rows:
    """The rows of one entity not sent yet: per row its time on ``timeline`` and its
    instances, per component; :meth:`send` sends them as one ``send_columns`` call.

    ``seconds``: the name of a second timeline, of durations in seconds, that every row is
    on too (an asynchronous run's text log is on both the planned ``tick`` and the ``time``
    timeline). A ``timeline`` of :data:`SECONDS_TIMELINES` counts seconds itself."""

    path: str
    archetype: type
    timeline: str
    seconds: str | None = None
    times: list[float] = field(default_factory=list)
    also: list[float] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    values: dict[str, list] = field(default_factory=dict)

    def add(self, time: float, *, at: float = 0.0, **components: np.ndarray | list) -> None:
        """One row at ``time`` (and ``at`` seconds on the ``seconds`` timeline, if any);
        every component has one entry per instance (the first one's length is the row's
        instance count)."""
        self.times.append(time)
        self.also.append(at)
        self.lengths.append(len(next(iter(components.values()))))
        for name, value in components.items():
            self.values.setdefault(name, []).append(value)

    def send(self, recording: rr.RecordingStream) -> None:
        if not self.times:
            return
        batches = {name: _joined(rows) for name, rows in self.values.items()}
        columns = self.archetype.columns(**batches).partition(self.lengths)
        indexes = [time_column(self.timeline, self.times)]
        if self.seconds is not None:
            indexes.append(time_column(self.seconds, self.also))
        recording.send_columns(self.path, indexes=indexes, columns=columns)
        self.times, self.also, self.lengths, self.values = [], [], [], {}

    def __len__(self) -> int:
        return len(self.times)


SECONDS_TIMELINES = frozenset({scene.TIME})
"""Timelines of durations in seconds (scene.TIME); every other one counts ticks or nodes."""


def time_column(timeline: str, times: list[float]) -> rr.TimeColumn:
    """The index column of ``times`` on ``timeline``: seconds or a sequence, by its name."""
    if timeline in SECONDS_TIMELINES:
        return rr.TimeColumn(timeline, duration=np.asarray(times, dtype=np.float64))
    return rr.TimeColumn(timeline, sequence=times)


def _joined(rows: list) -> np.ndarray | list:
    if all(isinstance(row, np.ndarray) for row in rows):
        return np.concatenate(rows)
    return [item for row in rows for item in row]
