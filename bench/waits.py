"""Where the robots of a schedule wait, and why: every robot-tick of a schedule sorted into
work or one kind of wait, from the schedule alone (so any schedule file can be read).

The kinds, for one robot (an action of ``d`` ticks is ``d - 1`` waits and itself: those
waits are work):

- ``work``: a move, pick or place;
- ``parked``: the robot never picks (it only makes way, or stands);
- ``unstarted``: before its first task;
- ``carrying``: holding a tile (its way or its dropoff barred, or the place not yet safe);
- ``idle``: between a place and its next task (no task for it: the plan's order and the
  tiles in flight hold the others back, or the nearer robots took them);
- ``fetching``: with a task, before its pick (its way or the pick barred, or the pick not yet
  safe or in order);
- ``done``: after its last place, while others still work (the tail).

A robot's task, where the scheduler's assignments are given, is the last task it was given
with the pickup it picks next; without them every wait before a pick counts as ``fetching``
(and before the first as ``unstarted``).

Each wait is also told *narrow* where the robot stands on a tile with at most two tile
neighbours at that tick: a wait in a passage one tile wide.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from tilebots.executor.core.records import Assignment, busy_ticks
from tilebots.executor.core.schedule import Schedule
from tilebots.maps.tilemap import Cell, neighbours
from tilebots.robots.model import Action, ActionKind, Durations

KINDS = ("work", "parked", "unstarted", "carrying", "idle", "fetching", "done")


@dataclass(frozen=True)
class Waits:
    """Robot-ticks by kind (``KINDS``) and how many of the waits stood in a narrow passage."""

    ticks: Counter[str]
    narrow: int

    @property
    def total(self) -> int:
        return sum(self.ticks.values())

    def share(self, kind: str) -> float:
        """The share of all robot-ticks spent in ``kind``."""
        return self.ticks[kind] / self.total if self.total else 0.0

    @property
    def narrow_share(self) -> float:
        """The share of the waits that stood in a narrow passage."""
        waits = self.total - self.ticks["work"]
        return self.narrow / waits if waits else 0.0

    def __add__(self, other: Waits) -> Waits:
        return Waits(self.ticks + other.ticks, self.narrow + other.narrow)


NO_WAITS = Waits(Counter(), 0)


def waits_of(
    schedule: Schedule,
    tiles: Iterable[Cell],
    durations: Durations,
    assignments: Sequence[Assignment] = (),
) -> Waits:
    """Sort every robot-tick of ``schedule`` (from the start tiles ``tiles``) by kind, with
    the scheduler's ``assignments`` where known (module docstring)."""
    ground = set(tiles)
    k = schedule.robots
    columns = [[tick[r] for tick in schedule.ticks] for r in range(k)]
    busy = [busy_ticks(column, durations) for column in columns]
    picks = [[t for t, a in enumerate(column) if a.kind is ActionKind.PICK] for column in columns]
    places = [[t for t, a in enumerate(column) if a.kind is ActionKind.PLACE] for column in columns]
    tasked = [_tasked(column, assignments, robot) for robot, column in enumerate(columns)]
    cells = list(schedule.starts)
    carrying = [False] * k
    ticks: Counter[str] = Counter()
    narrow = 0
    for t, tick in enumerate(schedule.ticks):
        for r, action in enumerate(tick):
            kind = _kind(action.kind, busy[r][t], carrying[r], t, picks[r], places[r])
            if kind in ("unstarted", "fetching") and t < tasked[r][t]:
                kind = "unstarted" if kind == "unstarted" else "idle"
            elif kind == "unstarted":
                kind = "fetching" if assignments else kind
            ticks[kind] += 1
            if kind != "work" and sum(nb in ground for nb in neighbours(cells[r])) <= 2:
                narrow += 1
        for r, action in enumerate(tick):
            if action.kind is ActionKind.MOVE:
                cells[r] = action.cell
            elif action.kind is ActionKind.PICK:
                ground.discard(action.cell)
                carrying[r] = True
            elif action.kind is ActionKind.PLACE:
                ground.add(action.cell)
                carrying[r] = False
    return Waits(ticks, narrow)


def _tasked(column: list[Action], assignments: Sequence[Assignment], robot: int) -> list[int]:
    """For each tick (from 0) of one robot's actions, from which tick on it held the task it
    picks next (the tick itself where unknown: no assignments, or none matches)."""
    given: dict[Cell, list[int]] = {}
    for assignment in assignments:
        if assignment.robot == robot:
            given.setdefault(assignment.pickup, []).append(assignment.tick - 1)
    held = list(range(len(column)))
    since = None
    for t in range(len(column) - 1, -1, -1):
        action = column[t]
        if action.kind is ActionKind.PICK:
            ticks = [a for a in given.get(action.cell, ()) if a <= t]  # type: ignore[arg-type]
            since = max(ticks) if ticks else None
        elif action.kind is ActionKind.PLACE:
            since = None
        if since is not None:
            held[t] = since
    return held


def _kind(
    action: ActionKind,
    busy: bool,
    carrying: bool,
    tick: int,
    picks: list[int],
    places: list[int],
) -> str:
    if action is not ActionKind.WAIT or busy:
        return "work"
    if not picks:
        return "parked"
    if carrying:
        return "carrying"
    if tick < picks[0]:
        return "unstarted"
    return "done" if tick > places[-1] else "fetching"
