"""The run journal: an append-only file, flushed tick by tick, from which an interrupted run
goes on exactly where it stopped (``tilebots run --resume JOURNAL``).

Format ``tilebots-journal/1``, JSON lines: the first holds everything a resume needs (the
run id, the map's text, the plan and the schedule as their own documents, the durations, the
network endpoint the executor listened on); then one ``{"tick": t}`` line per tick every
robot acknowledged, written and flushed when the tick ends (so it survives the process being
killed; with ``sync`` it is also synced to disk, to survive a power cut, at a few ms a tick);
then maybe
``{"finished": status, "tick": t, "message": ...}``. A line cut short by a crash is ignored.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import IO, Any

from tilebots.executor.core.events import Event, Finished, RunStarted, TickEnded
from tilebots.executor.core.schedule import Schedule, schedule_from_json

JOURNAL_FORMAT = "tilebots-journal/1"


class JournalError(ValueError):
    """A file that is not a readable journal; the message says where and what."""


@dataclass(frozen=True)
class JournalRecord:
    """What a journal says: the run's header and how far the run got."""

    run_id: str
    map_text: str
    map_name: str
    plan: dict[str, Any]
    schedule: Schedule
    durations: tuple[int, int, int]
    endpoint: str | None
    last_tick: int
    finished: str | None
    """The status of the run's end when the journal recorded one."""
    network: Any = None
    """The header's ``network``: how the robots were driven (bridge/cli/network.py reads it)."""
    epoch: int = 0
    """The epoch of the last process that drove the run (0: none said): a resume raises it."""


class Journal:
    """An executor observer that appends a line per acknowledged tick to ``path``."""

    name = "journal"

    def __init__(
        self, path: str | os.PathLike[str], header: dict[str, Any] | None = None, sync: bool = False
    ) -> None:
        """A new journal with ``header`` (``None``: go on appending to an existing one)."""
        self.path = os.fspath(path)
        self.sync = sync
        self._file: IO[str] = open(self.path, "x" if header is not None else "a")  # noqa: SIM115
        if header is not None:
            self._write({"format": JOURNAL_FORMAT} | header)

    def _write(self, line: dict[str, Any]) -> None:
        self._file.write(json.dumps(line, separators=(",", ":")) + "\n")
        self._file.flush()
        if self.sync:
            os.fsync(self._file.fileno())

    def __call__(self, event: Event) -> None:
        if isinstance(event, RunStarted):  # the tick before its first: where it took over
            self._write({"epoch": event.epoch, "tick": event.first_tick - 1})
        elif isinstance(event, TickEnded):
            self._write({"tick": event.tick})
        elif isinstance(event, Finished):
            self._write(
                {"finished": event.status.value, "tick": event.makespan, "message": event.message}
            )

    def close(self) -> None:
        self._file.close()


def journal_header(
    run_id: str,
    map_text: str,
    map_name: str,
    plan: dict[str, Any],
    schedule: Schedule,
    durations: tuple[int, int, int],
    endpoint: str | None,
) -> dict[str, Any]:
    return {
        "run_id": run_id,
        "map_name": map_name,
        "map_text": map_text,
        "plan": plan,
        "schedule": schedule.to_json(),
        "durations": list(durations),
        "endpoint": endpoint,
    }


def read_journal(path: str | os.PathLike[str]) -> JournalRecord:
    source = os.fspath(path)
    try:
        with open(source, encoding="utf-8") as file:
            lines = file.read().split("\n")
    except UnicodeDecodeError:
        raise JournalError(f"{source}: not a journal (not UTF-8 text)") from None
    try:
        header = json.loads(lines[0])
    except ValueError:
        raise JournalError(f"{source}:1: not a journal (the first line is not JSON)") from None
    if not isinstance(header, dict) or header.get("format") != JOURNAL_FORMAT:
        raise JournalError(f"{source}:1: not a {JOURNAL_FORMAT} file")
    try:
        schedule = schedule_from_json(header["schedule"], f"{source}:1: schedule")
        durations = tuple(header["durations"])
        fields = (header["run_id"], header["map_text"], header["map_name"], header["plan"])
        if not (all(isinstance(f, str) for f in fields[:3]) and isinstance(fields[3], dict)):
            raise TypeError
        if len(durations) != 3 or not all(isinstance(d, int) and d >= 1 for d in durations):
            raise TypeError
    except (KeyError, TypeError, ValueError) as error:
        raise JournalError(f"{source}:1: a journal header with a bad field ({error})") from None
    last_tick, finished, epoch = 0, None, 0
    for number, text in enumerate(lines[1:], start=2):
        if not text.strip():
            continue
        try:
            line = json.loads(text)
        except ValueError:
            if number == len(lines) or (number == len(lines) - 1 and not lines[-1]):
                break  # the last line, cut short by a crash
            raise JournalError(f"{source}:{number}: not JSON") from None
        tick = line.get("tick") if isinstance(line, dict) else None
        if not isinstance(tick, int) or not 0 <= tick <= schedule.makespan:
            raise JournalError(f"{source}:{number}: expected {{'tick': t}} with t a tick")
        if "finished" in line:
            finished = str(line["finished"])
            continue
        if "epoch" in line:
            if type(line["epoch"]) is not int or not line["epoch"] > epoch or tick != last_tick:
                raise JournalError(f"{source}:{number}: expected a greater epoch at {last_tick}")
            epoch = line["epoch"]
            continue
        if tick != last_tick + 1:
            raise JournalError(f"{source}:{number}: tick {tick} after tick {last_tick}")
        last_tick, finished = tick, None  # a resumed run went on after an earlier end
    return JournalRecord(
        run_id=header["run_id"],
        map_text=header["map_text"],
        map_name=header["map_name"],
        plan=header["plan"],
        schedule=schedule,
        durations=(durations[0], durations[1], durations[2]),
        endpoint=header.get("endpoint") if isinstance(header.get("endpoint"), str) else None,
        last_tick=last_tick,
        finished=finished,
        network=header.get("network"),
        epoch=epoch,
    )
