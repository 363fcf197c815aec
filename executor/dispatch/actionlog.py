"""The action log of an asynchronous run (``--action-log FILE``; docs/formats.md, "Action
log"): one JSON line per action carried out, in the order the acknowledgements came in.

``{"robot", "action", "cell", "sent", "done", "sent_at", "done_at", "sequence", "tick"}``:
``sent`` and ``done`` are the run's numbers of the :class:`ActionSent` and
:class:`ActionDone` events (one counter over all of them), ``*_at`` their times in seconds
since the start (virtual in simulation), ``sequence`` the robot's step and ``tick`` the tick
the schedule planned it for. :class:`ActionLog` gathers it from the events; the file is
written whole or not at all; :func:`read_action_log` parses one back, refusing a malformed
line with one error naming its line.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from tilebots.executor.core.events import ActionDone, Event
from tilebots.maps.atomic import write_text_atomically
from tilebots.maps.documents import cell_field, is_int, parse_document, shown
from tilebots.maps.limits import MAX_DOCUMENT_BYTES, decode_utf8, read_input
from tilebots.maps.tilemap import Cell

ACTIONS = ("move", "pick", "place")


class ActionLogError(ValueError):
    """An action log that does not parse; the message is one line naming file and line."""


@dataclass(frozen=True, slots=True)
class LoggedAction:
    """One action carried out: ``robot``'s ``sequence``-th step (``action`` to ``cell``,
    planned for ``tick``), sent as event ``sent`` at ``sent_at`` seconds, acknowledged done as
    event ``done`` at ``done_at``."""

    robot: int
    action: str
    cell: Cell
    sent: int
    done: int
    sent_at: float
    done_at: float
    sequence: int | None = None
    tick: int | None = None

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {
            "robot": self.robot,
            "action": self.action,
            "cell": list(self.cell),
            "sent": self.sent,
            "done": self.done,
            "sent_at": self.sent_at,
            "done_at": self.done_at,
        }
        for key in _OPTIONAL:
            if getattr(self, key) is not None:
                data[key] = getattr(self, key)
        return data


class ActionLog:
    """An observer that keeps every :class:`ActionDone` of a run as a :class:`LoggedAction`."""

    name = "action log"

    def __init__(self) -> None:
        self.actions: list[LoggedAction] = []

    def __call__(self, event: Event) -> None:
        if isinstance(event, ActionDone):
            self.actions.append(
                LoggedAction(event.robot, event.action, event.cell, event.sent, event.number,
                             event.sent_at, event.done_at, event.sequence, event.tick)
            )  # fmt: skip

    def text(self) -> str:
        return action_log_text(self.actions)

    def write(self, path: str | os.PathLike[str], inputs: Iterable[str] = ()) -> None:
        """Write the log to ``path``, whole or not at all."""
        write_text_atomically(path, self.text(), inputs)


def action_log_text(actions: Iterable[LoggedAction]) -> str:
    return "".join(json.dumps(a.to_json(), separators=(",", ":")) + "\n" for a in actions)


def read_action_log(path: str | os.PathLike[str]) -> list[LoggedAction]:
    """The actions of the log file ``path``, or :class:`ActionLogError`."""
    raw = read_input(path, "action log", MAX_DOCUMENT_BYTES, ActionLogError)
    return parse_action_log(decode_utf8(raw, str(path), ActionLogError), str(path))


_REQUIRED = ("robot", "action", "cell", "sent", "done", "sent_at", "done_at")
_OPTIONAL = ("sequence", "tick")
"""Keys a reader may go without (a log of another tool); others are ignored."""
_INTS = ("robot", "sent", "done")
_SECONDS = ("sent_at", "done_at")


def parse_action_log(text: str, source: str = "action log") -> list[LoggedAction]:
    """The actions of the log ``text`` (``source`` names it in errors)."""
    actions: list[LoggedAction] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        where = f"{source}:{number}"
        try:
            data = parse_document(line, "", ActionLogError)
        except ActionLogError as bad:
            # The line's own position is 1:COL; the file's is LINE:COL.
            raise ActionLogError(f"{where}{str(bad).removeprefix(':1')}") from None
        if not isinstance(data, dict):
            raise ActionLogError(f"{where}: expected a JSON object, found {shown(data)}")
        for key in _REQUIRED:
            if key not in data:
                raise ActionLogError(f"{where}: {key}: missing")
        for key in (*_INTS, *(k for k in _OPTIONAL if k in data)):
            value = data[key]
            if not is_int(value) or value < 0:
                raise ActionLogError(f"{where}: {key}: expected an integer >= 0, found "
                                     f"{shown(value)}")  # fmt: skip
        for key in _SECONDS:
            value = data[key]
            if isinstance(value, bool) or not isinstance(value, int | float) or not (
                math.isfinite(value) and value >= 0
            ):
                raise ActionLogError(f"{where}: {key}: expected seconds >= 0, found "
                                     f"{shown(value)}")  # fmt: skip
        if data["action"] not in ACTIONS:
            raise ActionLogError(f"{where}: action: expected move, pick or place, found "
                                 f"{shown(data['action'])}")  # fmt: skip
        if not data["sent"] < data["done"] or data["done_at"] < data["sent_at"]:
            raise ActionLogError(f"{where}: done before sent (sent {data['sent']} at "
                                 f"{data['sent_at']} s, done {data['done']} at "
                                 f"{data['done_at']} s)")  # fmt: skip
        cell = cell_field(data["cell"], f"{where}: cell", ActionLogError)
        actions.append(
            LoggedAction(data["robot"], data["action"], cell, data["sent"], data["done"],
                         float(data["sent_at"]), float(data["done_at"]), data.get("sequence"),
                         data.get("tick"))
        )  # fmt: skip
    return actions
