"""Schedules and the ``tilebots-schedule/1`` JSON format (docs/formats.md).

A :class:`Schedule` lists, for every tick, every robot's action (a robot missing from a tick
of a file waits). Reading checks the file's shape, never its validity against a map: that is
the job of the tick rules (check/).
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from tilebots.maps.atomic import write_text_atomically
from tilebots.maps.documents import (
    cell_field,
    expect_format,
    is_int,
    parse_document,
    read_document,
    run_id_field,
    shown,
)
from tilebots.maps.tilemap import Cell
from tilebots.robots.model import Action, ActionKind

SCHEDULE_FORMAT = "tilebots-schedule/1"


class ScheduleFormatError(ValueError):
    """A schedule document that is not a well-formed ``tilebots-schedule/1`` file."""


@dataclass(frozen=True)
class Schedule:
    """Robot ``i`` starts on ``starts[i]``; ``ticks[t]`` holds every robot's action of tick
    ``t + 1``, ordered by robot id."""

    map: str
    starts: tuple[Cell, ...]
    ticks: tuple[tuple[Action, ...], ...]
    run_id: str | None = None
    """The run that executed it (its Rerun recording id and Zenoh key), when known."""

    @property
    def makespan(self) -> int:
        return len(self.ticks)

    @property
    def robots(self) -> int:
        return len(self.starts)

    def to_json(self) -> dict[str, Any]:
        head = self._head()
        ticks = [[_action_json(action) for action in tick] for tick in self.ticks]
        return dict(list(head.items())[:3]) | {"ticks": ticks} | dict(list(head.items())[3:])

    def _head(self) -> dict[str, Any]:
        """The document without its ticks, in the document's order of keys."""
        return {
            "format": SCHEDULE_FORMAT,
            "map": self.map,
            "robots": [{"id": i, "start": list(cell)} for i, cell in enumerate(self.starts)],
            "makespan": self.makespan,
        } | ({} if self.run_id is None else {"run_id": self.run_id})

    def dumps(self) -> str:
        # One tick per line keeps long schedules readable and diffable.
        head = json.dumps(self._head())
        rows = _rows(self.ticks)
        body = ",\n  ".join(rows)
        ticks = f'"ticks": [\n  {body}\n]' if rows else '"ticks": []'
        return head[:-1] + ", " + ticks + "}\n"


def _action_json(action: Action) -> dict[str, Any]:
    out: dict[str, Any] = {"robot": action.robot, "action": action.kind.value}
    if action.cell is not None:
        out["cell"] = list(action.cell)
    return out


def _rows(ticks: tuple[tuple[Action, ...], ...]) -> list[str]:
    """Each tick as ``json.dumps`` of its actions' :func:`_action_json` writes it, byte for
    byte, but from each robot's and kind's opening written once: a long schedule has millions
    of actions."""
    openings: dict[tuple[int, ActionKind], str] = {}
    rows = []
    for tick in ticks:
        texts = []
        for action in tick:
            key = (action.robot, action.kind)
            opening = openings.get(key)
            if opening is None:
                opening = openings[key] = json.dumps(_action_json(Action(*key)))[:-1]
            cell = action.cell
            if cell is None:
                texts.append(opening + "}")
            else:
                texts.append(f'{opening}, "cell": [{cell[0]:d}, {cell[1]:d}]}}')
        rows.append("[" + ", ".join(texts) + "]")
    return rows


def write_schedule(
    schedule: Schedule,
    path: str | os.PathLike[str],
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> None:
    """Write the schedule file (maps/atomic.py: ``-`` is stdout; never over one of ``inputs``)."""
    write_text_atomically(path, schedule.dumps(), inputs)


def read_schedule(path: str | os.PathLike[str]) -> Schedule:
    return schedule_from_json(read_document(path, "schedule", ScheduleFormatError), str(path))


def parse_schedule(text: str, source: str = "<schedule>") -> Schedule:
    return schedule_from_json(parse_document(text, source, ScheduleFormatError), source)


def schedule_from_json(data: Any, source: str = "<schedule>") -> Schedule:
    data = expect_format(data, SCHEDULE_FORMAT, source, ScheduleFormatError)
    name = data.get("map", "")
    if not isinstance(name, str):
        raise ScheduleFormatError(f"{source}: map: expected a string, found {shown(name)}")
    robots = data.get("robots")
    if not isinstance(robots, list) or not robots:
        raise ScheduleFormatError(
            f"{source}: robots: expected a non-empty list, found {shown(robots)}"
        )
    starts = []
    for i, entry in enumerate(robots):
        where = f"{source}: robots[{i}]"
        if not isinstance(entry, dict) or entry.get("id") != i or "start" not in entry:
            raise ScheduleFormatError(f"{where}: expected {{'id': {i}, 'start': [r, c]}}")
        starts.append(cell_field(entry["start"], f"{where}.start", ScheduleFormatError))
    ticks_data = data.get("ticks")
    if not isinstance(ticks_data, list):
        raise ScheduleFormatError(f"{source}: ticks: expected a list, found {shown(ticks_data)}")
    ticks = []
    for t, entries in enumerate(ticks_data):
        where = f"{source}: ticks[{t}]"
        if not isinstance(entries, list):
            raise ScheduleFormatError(
                f"{where}: expected a list of actions, found {shown(entries)}"
            )
        actions: dict[int, Action] = {}
        for j, entry in enumerate(entries):
            action = _action(entry, len(starts), f"{where}[{j}]")
            if action.robot in actions:
                raise ScheduleFormatError(f"{where}[{j}]: robot {action.robot} acts twice")
            actions[action.robot] = action
        ticks.append(tuple(actions.get(r, Action.wait(r)) for r in range(len(starts))))
    makespan = data.get("makespan", len(ticks))
    if makespan != len(ticks) or not is_int(makespan):
        raise ScheduleFormatError(
            f"{source}: makespan: expected {len(ticks)} (the number of ticks), "
            f"found {shown(makespan)}"
        )
    run_id = run_id_field(data, source, ScheduleFormatError)
    return Schedule(name, tuple(starts), tuple(ticks), run_id)


def _action(entry: Any, robots: int, where: str) -> Action:
    if not isinstance(entry, dict):
        raise ScheduleFormatError(f"{where}: expected an action object, found {shown(entry)}")
    robot = entry.get("robot")
    if not is_int(robot) or not 0 <= robot < robots:
        raise ScheduleFormatError(f"{where}.robot: expected a robot id 0..{robots - 1}")
    name = entry.get("action")
    try:
        kind = ActionKind(name)
    except ValueError:
        known = ", ".join(k.value for k in ActionKind)
        raise ScheduleFormatError(
            f"{where}.action: expected one of {known}, found {shown(name)}"
        ) from None
    if not kind.has_cell:
        return Action(robot, kind, None)
    if "cell" not in entry:
        raise ScheduleFormatError(f"{where}.cell: a {kind.value} needs a cell [r, c]")
    return Action(robot, kind, cell_field(entry["cell"], f"{where}.cell", ScheduleFormatError))
