"""The run journal: an append-only, checked record, flushed tick by tick, from which an
interrupted run goes on exactly where it stopped (``tilebots run --resume JOURNAL``).

Format ``tilebots-journal/2``, JSON lines (docs/formats.md, "Journal"): the first holds
everything a resume needs (the run id, the map's text, the plan and the schedule as their own
documents, the durations, the network endpoint the executor listened on); then one
``{"tick": t}`` line per tick every robot acknowledged, written and flushed when the tick ends
(so it survives the process being killed; with ``sync`` it is also synced to disk, to survive
a power cut, at a few ms a tick); then maybe ``{"finished": status, "tick": t, "message": ...}``.

Format ``tilebots-journal/3`` is the journal of a run at the robots' own pace (dispatched on
its action dependency graph, the header's ``"dispatch": "adg"``): it records the steps done,
not ticks: ``{"epoch": e, "done": [n0, n1, ...]}`` where a process takes the run over (every
robot's count of steps done), one ``{"robot": r, "step": s}`` per step acknowledged done (a
robot's steps in their order, so every robot's steps done are its first ones), and
``{"finished": status, "done": [...], "message": ...}``. A lost robot's work taken over by
the others is one ``{"takeover": {...}, "done": [...]}`` line; the survivors' schedule is not
journalled, so no step line follows it and the run cannot be resumed
(:attr:`JournalRecord.taken_over`). A lockstep run still writes version 2, so the tools that
read version 2 read it as before.

Every line ends in ``"sum"``: a SHA-256 prefix over the previous line's sum and the line's own
text, so an edited, dropped or reordered line is found. A last line without its newline (a
crash mid-write) is reported in :attr:`JournalRecord.cut` and truncated away when the journal
is appended to again; it is never appended to.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import IO, Any

from tilebots.executor.core.events import (
    ActionDone,
    Event,
    Finished,
    RunStarted,
    RunStatus,
    TickEnded,
)
from tilebots.executor.core.schedule import Schedule, schedule_from_json
from tilebots.maps.documents import check_run_id, is_int, parse_document, shown
from tilebots.maps.limits import (
    MAX_ACTION_TICKS,
    MAX_JOURNAL_BYTES,
    MAX_JOURNAL_LINE_BYTES,
    MAX_MAP_BYTES,
    read_input,
)
from tilebots.robots.model import ActionKind

JOURNAL_FORMAT = "tilebots-journal/2"
STEPS_JOURNAL_FORMAT = "tilebots-journal/3"
"""The journal of a run at the robots' own pace: the steps done (see the module's doc)."""
OLD_JOURNAL_FORMATS = ("tilebots-journal/1",)
"""Formats of earlier versions: without checksums, so refused rather than trusted."""

_SUM = re.compile(rb',"sum":"([0-9a-f]{16})"\}\Z')
_STATUSES = frozenset(status.value for status in RunStatus)


class JournalError(ValueError):
    """A file that is not a readable journal; the message says where and what."""


class JournalInUse(JournalError):
    """Another live process appends to the journal: one run drives its robots, not two."""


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
    header: Mapping[str, Any]
    """The whole header, further keys included."""
    last_sum: str
    """The sum of the last whole line: the next line's is chained to it."""
    length: int
    """Bytes of whole, checked lines: what is kept when the journal is appended to."""
    cut: str | None = None
    """What a crash left after the last whole line (a line without its newline), when any."""
    network: Any = None
    """The header's ``network``: how the robots were driven (bridge/cli/network.py reads it)."""
    epoch: int = 0
    """The epoch of the last process that drove the run (0: none said): a resume raises it."""
    done: tuple[int, ...] | None = None
    """A ``tilebots-journal/3`` journal's count of every robot's steps done (its first ones);
    ``None`` for a lockstep journal, whose :attr:`last_tick` says it all."""
    taken_over: str | None = None
    """The message of the first takeover the run went past (a ``takeover`` line): the
    survivors' schedule is not journalled, so the run cannot be resumed."""

    @property
    def dispatch(self) -> str:
        """How the run was dispatched: ``adg`` (at the robots' own pace) or ``lockstep``."""
        return "lockstep" if self.done is None else "adg"


def seal(body: str, previous: str) -> tuple[str, str]:
    """The line of the JSON object ``body`` with its ``sum`` chained to ``previous``; its sum."""
    digest = hashlib.sha256((previous + body).encode("utf-8")).hexdigest()[:16]
    return f'{body[:-1]},"sum":"{digest}"}}', digest


class Journal:
    """An executor observer that appends a line per acknowledged tick to ``path``."""

    name = "journal"

    def __init__(
        self,
        path: str | os.PathLike[str],
        header: dict[str, Any] | None = None,
        sync: bool = False,
        record: JournalRecord | None = None,
        done: list[int] | None = None,
    ) -> None:
        """A new journal with ``header``, or (``None``) the existing one appended to, after
        ``record`` (read from it when not given): a cut last line is truncated away first.
        ``done``: the run is at the robots' own pace (``tilebots-journal/3``) and every
        robot has done that many steps when this process takes it over (where a resumed
        robot's reported state says it did more than the journal holds, it did)."""
        self.path = os.fspath(path)
        self.sync = sync
        self._sum = ""
        self.done = done
        self.taken_over = False
        """Whether a takeover was journalled: the survivors' steps are not (their schedule
        is not the journal's)."""
        if header is not None:
            self._file: IO[str] = open(self.path, "x", encoding="utf-8")  # noqa: SIM115
            self._lock()
            steps = {"format": STEPS_JOURNAL_FORMAT, "dispatch": "adg"}
            self._write(({"format": JOURNAL_FORMAT} if done is None else steps) | header)
            return
        record = record or read_journal(self.path)
        self._sum = record.last_sum
        self._file = open(self.path, "r+", encoding="utf-8")  # noqa: SIM115
        self._lock()
        self._file.truncate(record.length)  # a cut last line is never appended to
        self._file.seek(record.length)

    def _lock(self) -> None:
        # While a run appends, a second one (a resume started while the first still drives
        # its robots) is refused before it drives anything; the lock dies with its process.
        try:
            fcntl.flock(self._file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._file.close()
            raise JournalInUse(
                f"{self.path}: another run is appending to this journal (its executor is "
                f"still running): stop it first"
            ) from None

    def _write(self, line: dict[str, Any]) -> None:
        text, self._sum = seal(json.dumps(line, separators=(",", ":")), self._sum)
        self._file.write(text + "\n")
        self._file.flush()
        if self.sync:
            os.fsync(self._file.fileno())

    def __call__(self, event: Event) -> None:
        if self.done is not None:
            self._step_line(event)
        elif isinstance(event, RunStarted):  # the tick before its first: where it took over
            self._write({"epoch": event.epoch, "tick": event.first_tick - 1})
        elif isinstance(event, TickEnded):
            self._write({"tick": event.tick})
        elif isinstance(event, Finished):
            self._write(
                {"finished": event.status.value, "tick": event.makespan, "message": event.message}
            )

    def _step_line(self, event: Event) -> None:
        """A run at the robots' own pace: the steps done (``tilebots-journal/3``)."""
        done = self.done
        assert done is not None
        if isinstance(event, RunStarted):
            self._write({"epoch": event.epoch, "done": done})
        elif isinstance(event, ActionDone) and not self.taken_over:
            self._write({"robot": event.robot, "step": event.sequence})
            done[event.robot] = event.sequence + 1
        elif isinstance(event, Finished):
            self._write({"finished": event.status.value, "done": done, "message": event.message})

    def take_over(self, robot: int, cell: tuple[int, int], status: str, message: str) -> None:
        """Robot ``robot``, lost on ``cell``, had its work taken over (``status`` and
        ``message`` of the takeover): journalled with the steps done; the steps after it
        are not."""
        assert self.done is not None
        if not self.taken_over:
            takeover = {"robot": robot, "cell": list(cell), "status": status, "message": message}
            self._write({"takeover": takeover, "done": self.done})
        self.taken_over = True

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


def _checked_body(raw: bytes, previous: str, where: str) -> tuple[str, str]:
    """The text of a line without its sum, and the sum, checked against ``previous``."""
    found = _SUM.search(raw, max(0, len(raw) - 64))
    if found is None:
        raise JournalError(f'{where}: a line without its checksum ("sum" last)')
    try:
        body = raw[: found.start()].decode("utf-8") + "}"
    except UnicodeDecodeError:
        raise JournalError(f"{where}: not UTF-8 text") from None
    _, digest = seal(body, previous)
    if digest != found.group(1).decode():
        raise JournalError(
            f"{where}: checksum mismatch (the line was edited, or a line before it was "
            f"changed, dropped or reordered)"
        )
    return body, digest


def read_journal(path: str | os.PathLike[str]) -> JournalRecord:
    """The record of the journal at ``path``, every line checked (see the module's doc)."""
    source = os.fspath(path)
    raw = read_input(source, "journal", MAX_JOURNAL_BYTES, JournalError, regular=True)
    lines = raw.split(b"\n")
    tail = lines.pop()  # after the last newline: empty unless a crash cut the last line
    if not lines:
        raise JournalError(f"{source}:1: not a journal (no whole first line)")
    header, last_sum = _header(lines[0], source)
    schedule = header["schedule"]
    length = len(lines[0]) + 1
    last_tick, finished, epoch = 0, None, 0
    steps = _Steps(schedule) if header["whole"]["format"] == STEPS_JOURNAL_FORMAT else None
    for number, text in enumerate(lines[1:], start=2):
        where = f"{source}:{number}"
        if len(text) > MAX_JOURNAL_LINE_BYTES:
            raise JournalError(f"{where}: a line of more than {MAX_JOURNAL_LINE_BYTES:,} bytes")
        if finished == RunStatus.FINISHED.value:
            raise JournalError(f"{where}: a line after the run finished")
        body, last_sum = _checked_body(text, last_sum, where)
        line = parse_document(body, where, JournalError)
        if steps is not None:
            finished, epoch = steps.read(line, where, finished, epoch)
            length += len(text) + 1
            continue
        tick = line.get("tick") if isinstance(line, dict) else None
        if not is_int(tick) or not 0 <= tick <= schedule.makespan:
            raise JournalError(f"{where}: expected {{'tick': t}} with t a tick")
        if "finished" in line:
            finished = _end(line, tick, last_tick, schedule.makespan, where)
        elif "epoch" in line:
            if not is_int(line["epoch"]) or not line["epoch"] > epoch or tick != last_tick:
                raise JournalError(f"{where}: expected a greater epoch at tick {last_tick}")
            epoch = line["epoch"]
        elif tick != last_tick + 1:
            raise JournalError(f"{where}: tick {tick} after tick {last_tick}")
        else:
            last_tick, finished = tick, None  # a resumed run went on after an earlier end
        length += len(text) + 1
    cut = None
    if tail:
        text = shown(tail.decode("utf-8", "replace"), 40)
        cut = f"{source}:{len(lines) + 1}: a line cut short, {len(tail):,} bytes: {text}"
    if steps is not None:  # a run finished past a takeover finished its schedule's ticks
        last_tick = steps.makespan if finished == RunStatus.FINISHED.value else steps.last_tick()
    return JournalRecord(
        run_id=header["run_id"],
        map_text=header["map_text"],
        map_name=header["map_name"],
        plan=header["plan"],
        schedule=schedule,
        durations=header["durations"],
        endpoint=header["endpoint"],
        last_tick=last_tick,
        finished=finished,
        header=header["whole"],
        last_sum=last_sum,
        length=length,
        cut=cut,
        network=header["whole"].get("network"),
        epoch=epoch,
        done=None if steps is None else tuple(steps.done),
        taken_over=None if steps is None else steps.taken_over,
    )


class _Steps:
    """The lines of a ``tilebots-journal/3`` journal, checked against its schedule: every
    robot's steps done are its first ones, counted line by line."""

    def __init__(self, schedule: Schedule) -> None:
        self.ticks: list[list[int]] = [[] for _ in range(schedule.robots)]
        """Every robot's steps' ticks (waits are no steps)."""
        for tick, actions in enumerate(schedule.ticks, start=1):
            for action in actions:
                if action.kind is not ActionKind.WAIT:
                    self.ticks[action.robot].append(tick)
        self.done = [0] * schedule.robots
        self.makespan = schedule.makespan
        self.taken_over: str | None = None
        """The message of the takeover line, when there is one."""

    def read(
        self, line: Any, where: str, finished: str | None, epoch: int
    ) -> tuple[str | None, int]:
        """Take one line in; the run's end status and epoch after it."""
        if not isinstance(line, dict):
            raise JournalError(f"{where}: expected a JSON object")
        if "finished" in line:
            self._counts(line.get("done"), where, exact=True)
            status, message = line.get("finished"), line.get("message")
            if status not in _STATUSES or not isinstance(message, str):
                raise JournalError(
                    f"{where}: expected {{'finished': status, 'done': [...], 'message': text}} "
                    f"with a status of {', '.join(sorted(_STATUSES))}"
                )
            if status == RunStatus.FINISHED.value and self.left() and self.taken_over is None:
                raise JournalError(f"{where}: finished with {self.left()} steps not done")
            return status, epoch
        if self.taken_over is not None:
            raise JournalError(f"{where}: only the run's end may follow its takeover line")
        if "takeover" in line:
            self._counts(line.get("done"), where, exact=True)
            takeover = line["takeover"]
            message = takeover.get("message") if isinstance(takeover, dict) else None
            if not isinstance(message, str) or not is_int(takeover.get("robot")):
                raise JournalError(
                    f"{where}: expected {{'takeover': {{'robot': r, 'message': text, ...}}, "
                    "'done': [...]}"
                )
            self.taken_over = message
            return finished, epoch
        if "epoch" in line:
            if not is_int(line["epoch"]) or not line["epoch"] > epoch:
                raise JournalError(f"{where}: expected an epoch greater than {epoch}")
            self.done = self._counts(line.get("done"), where, exact=False)
            return finished, line["epoch"]
        robot, step = line.get("robot"), line.get("step")
        if not (is_int(robot) and 0 <= robot < len(self.done) and is_int(step)):
            raise JournalError(f"{where}: expected {{'robot': r, 'step': s}} with r a robot")
        if step != self.done[robot] or step >= len(self.ticks[robot]):
            raise JournalError(
                f"{where}: robot {robot}'s step {step} after its {self.done[robot]} steps done "
                f"(of {len(self.ticks[robot])})"
            )
        self.done[robot] += 1
        return None, epoch

    def _counts(self, value: Any, where: str, exact: bool) -> list[int]:
        """The ``done`` counts of a line: one per robot, each at least (``exact``: just)
        the steps done so far and at most the robot's steps."""
        robots = len(self.done)
        if not (isinstance(value, list) and len(value) == robots and all(map(is_int, value))):
            raise JournalError(f"{where}: done: expected {robots} counts of steps done")
        for robot, count in enumerate(value):
            low, high = self.done[robot], (self.done[robot] if exact else len(self.ticks[robot]))
            if not low <= count <= high:
                raise JournalError(
                    f"{where}: done: robot {robot} has {count} steps done, the journal "
                    f"{self.done[robot]} of {len(self.ticks[robot])}"
                )
        return list(value)

    def left(self) -> int:
        return sum(len(t) - d for t, d in zip(self.ticks, self.done, strict=True))

    def last_tick(self) -> int:
        """The last tick whose steps, and all earlier ones, are done."""
        ahead = [t[d] - 1 for t, d in zip(self.ticks, self.done, strict=True) if d < len(t)]
        return min(ahead, default=self.makespan)


def _end(line: dict[str, Any], tick: int, last_tick: int, makespan: int, where: str) -> str:
    """The status of a ``finished`` line, which must agree with the ticks before it."""
    status, message = line.get("finished"), line.get("message")
    if status not in _STATUSES:
        raise JournalError(
            f"{where}: finished: expected one of {', '.join(sorted(_STATUSES))}, "
            f"found {shown(status)}"
        )
    if not isinstance(message, str):
        raise JournalError(f"{where}: message: expected a string, found {shown(message)}")
    if tick != last_tick:
        raise JournalError(f"{where}: a run's end at tick {tick} after tick {last_tick}")
    if status == RunStatus.FINISHED.value and tick != makespan:
        raise JournalError(f"{where}: finished at tick {tick} of a schedule of {makespan} ticks")
    return status


def _header(raw: bytes, source: str) -> tuple[dict[str, Any], str]:
    """The header line's checked fields (and ``whole``, the object) and its sum."""
    where = f"{source}:1"
    if _SUM.search(raw, max(0, len(raw) - 64)) is None:
        # An older journal, or no journal at all: say which.
        for old in OLD_JOURNAL_FORMATS:
            if raw.startswith(b'{"format":"%s"' % old.encode()):
                raise JournalError(
                    f"{where}: a {old} journal, written without checksums: it cannot be "
                    f"checked, so it is not resumed (start the run again)"
                )
        raise JournalError(f"{where}: not a {JOURNAL_FORMAT} file")
    body, digest = _checked_body(raw, "", where)
    data = parse_document(body, where, JournalError)
    formats = (JOURNAL_FORMAT, STEPS_JOURNAL_FORMAT)
    if not isinstance(data, dict) or data.get("format") not in formats:
        raise JournalError(f"{where}: not a {JOURNAL_FORMAT} file")
    for key in ("run_id", "map_name", "map_text", "plan", "schedule", "durations", "endpoint"):
        if key not in data:
            raise JournalError(f"{where}: the header has no {key}")
    run_id = check_run_id(data["run_id"], f"{where}: run_id", JournalError)
    for key in ("map_name", "map_text"):
        if not isinstance(data[key], str):
            raise JournalError(f"{where}: {key}: expected a string, found {shown(data[key])}")
    if len(data["map_text"].encode("utf-8")) > MAX_MAP_BYTES:
        raise JournalError(f"{where}: map_text: larger than the map limit of 8 MiB")
    if not isinstance(data["plan"], dict):
        raise JournalError(f"{where}: plan: expected an object, found {shown(data['plan'])}")
    try:
        schedule = schedule_from_json(data["schedule"], f"{where}: schedule")
    except ValueError as error:
        raise JournalError(str(error)) from None
    durations = data["durations"]
    if not (
        isinstance(durations, list)
        and len(durations) == 3
        and all(is_int(d) and 1 <= d <= MAX_ACTION_TICKS for d in durations)
    ):
        raise JournalError(
            f"{where}: durations: expected [move, pick, place] ticks, integers from 1 to "
            f"{MAX_ACTION_TICKS}, found {shown(durations)}"
        )
    endpoint = data["endpoint"]
    if endpoint is not None and (not isinstance(endpoint, str) or not endpoint):
        raise JournalError(
            f"{where}: endpoint: expected null or an endpoint string, found {shown(endpoint)}"
        )
    for key, document in (("schedule", schedule.run_id), ("plan", data["plan"].get("run_id"))):
        if document is not None and document != run_id:
            raise JournalError(
                f"{where}: {key}: run_id {shown(document)} is not the journal's {shown(run_id)}"
            )
    checked = {
        "run_id": run_id,
        "map_name": data["map_name"],
        "map_text": data["map_text"],
        "plan": data["plan"],
        "schedule": schedule,
        "durations": (durations[0], durations[1], durations[2]),
        "endpoint": endpoint,
        "whole": data,
    }
    return checked, digest
