"""An independent checker of action logs (docs/formats.md, "Action log"): what robots running at
their own pace did, replayed against the rules of the model at every instant.

It reads the log's JSON lines (``{"robot", "action", "cell", "sent", "done", "sent_at",
"done_at"}``) and the world with plain sets, and shares no code with the dispatcher, the
dependency graph or the schedule checker: the rules are the model's, written down here.

- An action lasts from when it was sent, or from when its robot's previous action was done if
  that is later (a robot carries its queue out in order), until it was done. The event numbers
  (``sent``, ``done``: one counter over the run) order everything; times must agree with them.
- A moving robot holds both its cells the whole time: no robot enters a cell another holds.
- A step lands on a resting tile: one on the ground and not being picked or placed.
- A pick or place takes effect at some unknown instant of its interval, so it counts
  conservatively: its tile is neither walkable nor resting for the others; the resting tiles
  must be one piece and every tile being picked or placed must touch them (so the structure is
  connected with and without each of them, in any order they take effect).
- No tile is picked under a robot (standing or moving on or off it); a pick needs an empty
  robot and a resting tile, a place a carrying robot and a free cell of the map.
- The last state is the goal, with no robot carrying.

:func:`lockstep_log` makes the log of a schedule carried out in perfect lockstep (tick ``t``'s
action of ``d`` ticks sent at ``t - d``, done at ``t``), the nice check of the checker: every
schedule passes it except where a robot enters a cell in the tick another leaves it.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

Cell = tuple[int, int]

FIELDS = ("robot", "action", "cell", "sent", "done", "sent_at", "done_at")
ACTIONS = ("move", "pick", "place")


@dataclass(frozen=True)
class LogWorld:
    """What a log is checked against: the map (``height`` x ``width``, its obstacles), the
    tiles and robots at the start, and the goal the last state must be (``None``: a run that
    stopped before it, checked at every instant only)."""

    height: int
    width: int
    obstacles: frozenset[Cell]
    tiles: frozenset[Cell]
    goal: frozenset[Cell] | None
    starts: tuple[Cell, ...]


@dataclass(frozen=True)
class Violation:
    """A rule the log breaks: ``rule`` (a short name), the event number and its time where the
    break happens, the robot, and what it did."""

    rule: str
    text: str
    robot: int | None = None
    number: int | None = None
    at: float | None = None

    def __str__(self) -> str:
        where = "" if self.number is None else f"event {self.number} at {self.at:g} s: "
        who = "" if self.robot is None else f"robot {self.robot}: "
        return f"{self.rule}: {where}{who}{self.text}"


@dataclass(frozen=True)
class Entry:
    """One line of the log, read."""

    line: int
    robot: int
    action: str
    cell: Cell
    sent: int
    done: int
    sent_at: float
    done_at: float


def world_of_started(started) -> LogWorld:
    """The world of a run's ``RunStarted`` event (its fields only)."""
    return LogWorld(
        started.height,
        started.width,
        frozenset(started.obstacles),
        frozenset(started.start_tiles),
        frozenset(started.goal_tiles),
        tuple(started.robot_starts),
    )


def world_of_schedule(document: dict, height: int, width: int, obstacles, start, goal) -> LogWorld:
    """The world of a ``tilebots-schedule/1`` document's robots on a map."""
    return LogWorld(
        height,
        width,
        frozenset(map(tuple, obstacles)),
        frozenset(map(tuple, start)),
        frozenset(map(tuple, goal)),
        tuple(tuple(robot["start"]) for robot in document["robots"]),
    )


def world_of_problem(problem, document: dict) -> LogWorld:
    """The world of a schedule document's robots on a problem's map (read as plain cells)."""
    ws = problem.workspace
    obstacles = [ws.cell(i) for i in range(ws.size) if not ws.free[i]]
    start = [ws.cell(i) for i in problem.start.cells]
    goal = [ws.cell(i) for i in problem.goal.cells]
    return world_of_schedule(document, ws.height, ws.width, obstacles, start, goal)


# -- reading -----------------------------------------------------------------------------------


def read_log(text: str, robots: int) -> tuple[list[Entry], list[Violation]]:
    """The entries of a log's text and what does not parse (rule ``format``, by line)."""
    entries: list[Entry] = []
    problems: list[Violation] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except ValueError as error:
            problems.append(Violation("format", f"line {number}: not JSON ({error})"))
            continue
        entry = _entry(record, number, robots)
        if isinstance(entry, str):
            problems.append(Violation("format", f"line {number}: {entry}"))
        else:
            entries.append(entry)
    return entries, problems


def _entry(record, line: int, robots: int) -> Entry | str:
    if not isinstance(record, dict):
        return "not a JSON object"
    for name in FIELDS:
        if name not in record:
            return f"no {name!r}"
    robot, action, cell = record["robot"], record["action"], record["cell"]
    if not _whole(robot) or not 0 <= robot < robots:
        return f"robot: expected 0 to {robots - 1}, found {robot!r}"
    if action not in ACTIONS:
        return f"action: expected move, pick or place, found {action!r}"
    if not (isinstance(cell, list) and len(cell) == 2 and all(_whole(v) for v in cell)):
        return f"cell: expected [row, col], found {cell!r}"
    for name in ("sent", "done"):
        if not _whole(record[name]) or record[name] < 0:
            return f"{name}: expected an event number >= 0, found {record[name]!r}"
    for name in ("sent_at", "done_at"):
        value = record[name]
        if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0:
            return f"{name}: expected seconds >= 0, found {value!r}"
    return Entry(
        line,
        robot,
        action,
        (cell[0], cell[1]),
        record["sent"],
        record["done"],
        float(record["sent_at"]),
        float(record["done_at"]),
    )


def _whole(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


# -- checking ----------------------------------------------------------------------------------


def check_text(text: str, world: LogWorld, planned=None) -> list[Violation]:
    """:func:`check_log` of a log's text; a line that does not parse is a violation too."""
    entries, problems = read_log(text, len(world.starts))
    return problems or check_log(entries, world, planned)


def check_log(
    entries: Sequence[Entry] | Iterable[dict],
    world: LogWorld,
    planned: Sequence[Sequence[tuple[str, Cell]]] | None = None,
) -> list[Violation]:
    """Every rule the log breaks, in the order the sweep meets them (empty when it is good).
    ``planned``, when given, is each robot's actions ``(action, cell)`` in order: the log must
    carry out exactly those."""
    entries = [e if isinstance(e, Entry) else _as_entry(e, i) for i, e in enumerate(entries, 1)]
    problems = _numbers(entries) + _starts(world)
    per_robot = _per_robot(entries, len(world.starts), problems)
    if planned is not None:
        problems += _against_plan(per_robot, planned)
    if problems:
        return problems
    return Sweep(world).run(_timeline(per_robot))


def _as_entry(record: dict, line: int) -> Entry:
    return Entry(
        line,
        record["robot"],
        record["action"],
        tuple(record["cell"]),
        record["sent"],
        record["done"],
        float(record["sent_at"]),
        float(record["done_at"]),
    )


def _numbers(entries: Sequence[Entry]) -> list[Violation]:
    """One counter over all events: each number once, a send before its done, and the clock
    never running backwards along the numbers."""
    problems = []
    seen: dict[int, int] = {}
    times: list[tuple[int, float, int]] = []
    for e in entries:
        if e.done <= e.sent:
            problems.append(
                Violation(
                    "numbers",
                    f"line {e.line}: done {e.done} is not after sent {e.sent}",
                    e.robot,
                    e.done,
                    e.done_at,
                )
            )
        if e.done_at < e.sent_at:
            problems.append(
                Violation(
                    "clock",
                    f"line {e.line}: done at {e.done_at:g} s before sent at {e.sent_at:g} s",
                    e.robot,
                    e.done,
                    e.done_at,
                )
            )
        for number, at in ((e.sent, e.sent_at), (e.done, e.done_at)):
            if number in seen:
                problems.append(
                    Violation(
                        "numbers",
                        f"line {e.line}: event number {number} is also on line {seen[number]}",
                        e.robot,
                        number,
                        at,
                    )
                )
            seen[number] = e.line
            times.append((number, at, e.robot))
    times.sort()
    for (_, before, _), (number, at, robot) in itertools.pairwise(times):
        if at < before:
            problems.append(
                Violation(
                    "clock",
                    f"event {number} at {at:g} s comes after one at {before:g} s",
                    robot,
                    number,
                    at,
                )
            )
    return problems


def _starts(world: LogWorld) -> list[Violation]:
    problems = []
    for robot, cell in enumerate(world.starts):
        if cell not in world.tiles:
            problems.append(Violation("start", f"starts on {list(cell)}, not a tile", robot))
        if world.starts.index(cell) != robot:
            problems.append(
                Violation(
                    "start", f"starts on {list(cell)} with robot {world.starts.index(cell)}", robot
                )
            )
    return problems


def _per_robot(entries, robots: int, problems: list[Violation]) -> list[list[Entry]]:
    """Each robot's entries in the order it was sent them; it must be done with them in that
    order too (a robot carries out one action at a time, its queue in order)."""
    per_robot: list[list[Entry]] = [[] for _ in range(robots)]
    for e in sorted(entries, key=lambda e: e.sent):
        per_robot[e.robot].append(e)
    for robot, mine in enumerate(per_robot):
        for before, after in itertools.pairwise(mine):
            if after.done < before.done:
                problems.append(
                    Violation(
                        "order",
                        f"line {after.line} ({after.action} {list(after.cell)}) "
                        f"done before line {before.line} ({before.action} "
                        f"{list(before.cell)}), sent earlier",
                        robot,
                        after.done,
                        after.done_at,
                    )
                )
    return per_robot


def _against_plan(per_robot, planned) -> list[Violation]:
    problems = []
    for robot, (mine, steps) in enumerate(zip(per_robot, planned, strict=True)):
        done = [(e.action, e.cell) for e in mine]
        steps = [(a, tuple(c)) for a, c in steps]
        if done != steps:
            at = next(
                (i for i, (a, b) in enumerate(zip(done, steps, strict=False)) if a != b),
                min(len(done), len(steps)),
            )
            problems.append(
                Violation(
                    "schedule",
                    f"action {at} differs from the schedule's: "
                    f"{done[at : at + 1]} instead of {steps[at : at + 1]}",
                    robot,
                )
            )
    return problems


@dataclass(frozen=True)
class Point:
    """An end or a start of an action at an event number (ends sort first: a robot that
    finishes one action and begins its next at one event does them in that order)."""

    number: int
    starts: bool
    at: float
    entry: Entry


def _timeline(per_robot: list[list[Entry]]) -> list[Point]:
    points = []
    for mine in per_robot:
        previous: Entry | None = None
        for e in mine:
            if previous is not None and previous.done > e.sent:
                begin, at = previous.done, previous.done_at
            else:
                begin, at = e.sent, e.sent_at
            points += [Point(begin, True, at, e), Point(e.done, False, e.done_at, e)]
            previous = e
    return sorted(points, key=lambda p: (p.number, p.starts))


def _adjacent(a: Cell, b: Cell) -> bool:
    return abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1


def _neighbours(cell: Cell):
    r, c = cell
    return ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1))


class Sweep:
    """The state of the world along the log's events: where each robot is (and where it is
    moving), who carries, the tiles on the ground and those being picked or placed."""

    def __init__(self, world: LogWorld) -> None:
        self.world = world
        self.position = list(world.starts)
        self.moving: list[Cell | None] = [None] * len(world.starts)
        self.carrying = [False] * len(world.starts)
        self.tiles = set(world.tiles)
        self.working: set[Cell] = set()
        """Cells of the picks and places under way."""
        self.holder: dict[Cell, int] = {cell: r for r, cell in enumerate(world.starts)}
        self.problems: list[Violation] = []

    def run(self, points: Sequence[Point]) -> list[Violation]:
        for point in points:
            changed = self.start(point) if point.starts else self.end(point)
            if changed:
                self.check_connected(point)
        self.check_goal()
        return self.problems

    def fail(self, rule: str, point: Point, text: str) -> None:
        self.problems.append(Violation(rule, text, point.entry.robot, point.number, point.at))

    def start(self, point: Point) -> bool:
        """Checks an action as it begins; whether the resting tiles changed."""
        e, robot = point.entry, point.entry.robot
        cell, here = e.cell, self.position[robot]
        what = f"{e.action} {list(cell)} from {list(here)}"
        if not _adjacent(here, cell):
            self.fail("adjacent", point, f"{what}: not next to its cell")
        holder = self.holder.get(cell)
        if e.action == "move":
            if holder is not None and holder != robot:
                self.fail("cell held", point, f"{what}: robot {holder} holds {list(cell)}")
            if cell not in self.tiles or cell in self.working:
                self.fail(
                    "resting tile",
                    point,
                    f"{what}: no resting tile there ("
                    f"{'being picked or placed' if cell in self.working else 'none'})",
                )
            self.moving[robot] = cell
            self.holder[cell] = robot
            return False
        if e.action == "pick":
            if self.carrying[robot]:
                self.fail("pick", point, f"{what}: it carries a tile already")
            if cell not in self.tiles or cell in self.working:
                self.fail("pick", point, f"{what}: no resting tile there")
            if holder is not None:
                self.fail("pick under a robot", point, f"{what}: robot {holder} is on it")
        else:
            w = self.world
            inside = 0 <= cell[0] < w.height and 0 <= cell[1] < w.width
            if not self.carrying[robot]:
                self.fail("place", point, f"{what}: it carries nothing")
            if not inside or cell in w.obstacles or cell in self.tiles or cell in self.working:
                self.fail("place", point, f"{what}: not a free cell")
            if holder is not None:
                self.fail("place", point, f"{what}: robot {holder} is there")
        self.working.add(cell)
        return True

    def end(self, point: Point) -> bool:
        """Carries an action out as it is done; whether the resting tiles changed."""
        e, robot = point.entry, point.entry.robot
        if e.action == "move":
            if self.holder.get(self.position[robot]) == robot:
                del self.holder[self.position[robot]]
            self.position[robot], self.moving[robot] = e.cell, None
            return False
        self.working.discard(e.cell)
        if e.action == "pick":
            self.tiles.discard(e.cell)
            self.carrying[robot] = True
        else:
            self.tiles.add(e.cell)
            self.carrying[robot] = False
        return True

    def check_connected(self, point: Point) -> None:
        resting = self.tiles - self.working
        if not resting:
            return
        seen = _component(resting, next(iter(resting)))
        if len(seen) != len(resting):
            apart = sorted(resting - seen)[0]
            self.fail(
                "connected",
                point,
                f"after {point.entry.action} {list(point.entry.cell)}"
                f" the resting tiles are in pieces ({list(apart)} is cut off)",
            )
            return
        for cell in sorted(self.working):
            if not any(nb in resting for nb in _neighbours(cell)):
                self.fail(
                    "connected",
                    point,
                    f"after {point.entry.action} "
                    f"{list(point.entry.cell)} the tile being picked or placed at "
                    f"{list(cell)} touches no resting tile",
                )

    def check_goal(self) -> None:
        if self.world.goal is None:
            return
        if self.tiles != self.world.goal:
            extra = sorted(self.tiles - self.world.goal)
            missing = sorted(self.world.goal - self.tiles)
            self.problems.append(
                Violation(
                    "goal", f"the last tiles are not the goal (extra {extra}, missing {missing})"
                )
            )
        for robot, carrying in enumerate(self.carrying):
            if carrying:
                self.problems.append(Violation("goal", "still carries a tile at the end", robot))


def _component(cells: set[Cell], root: Cell) -> set[Cell]:
    seen, stack = {root}, [root]
    while stack:
        for nb in _neighbours(stack.pop()):
            if nb in cells and nb not in seen:
                seen.add(nb)
                stack.append(nb)
    return seen


# -- logs of schedules -------------------------------------------------------------------------


def lockstep_log(
    document: dict, durations: tuple[int, int, int] = (1, 1, 1), tick_seconds: float = 1.0
) -> list[dict]:
    """The action log of a ``tilebots-schedule/1`` document carried out in perfect lockstep:
    an action of ``d`` ticks that takes effect on tick ``t`` is sent at ``t - d`` and done at
    ``t``; at one instant the acknowledgements come before the sends."""
    ticks_of = dict(zip(ACTIONS, durations, strict=True))
    actions = []
    for tick, entries in enumerate(document["ticks"], start=1):
        for entry in entries:
            if entry["action"] != "wait":
                actions.append((tick - ticks_of[entry["action"]], tick, entry))
    # (time, done before sent, robot) orders the events; the counter follows that order.
    events = sorted(
        [(begin, 1, e["robot"], i) for i, (begin, _, e) in enumerate(actions)]
        + [(end, 0, e["robot"], i) for i, (_, end, e) in enumerate(actions)]
    )
    numbers: dict[tuple[int, int], int] = {}
    for number, (_, sends, _, i) in enumerate(events, start=1):
        numbers[(i, sends)] = number
    return [
        {
            "robot": entry["robot"],
            "action": entry["action"],
            "cell": list(entry["cell"]),
            "sent": numbers[(i, 1)],
            "done": numbers[(i, 0)],
            "sent_at": begin * tick_seconds,
            "done_at": end * tick_seconds,
        }
        for i, (begin, end, entry) in enumerate(actions)
    ]


def following_moves(document: dict) -> int:
    """How many moves of the schedule enter a cell in the tick another robot leaves it."""
    count = 0
    cells = {robot["id"]: tuple(robot["start"]) for robot in document["robots"]}
    for entries in document["ticks"]:
        moves = [e for e in entries if e["action"] == "move"]
        left = {cells[e["robot"]] for e in moves}
        count += sum(tuple(e["cell"]) in left for e in moves)
        for e in moves:
            cells[e["robot"]] = tuple(e["cell"])
    return count


def planned_steps(document: dict) -> list[list[tuple[str, Cell]]]:
    """Each robot's actions of a schedule document in order, waits left out."""
    steps: list[list[tuple[str, Cell]]] = [[] for _ in document["robots"]]
    for entries in document["ticks"]:
        for e in entries:
            if e["action"] != "wait":
                steps[e["robot"]].append((e["action"], tuple(e["cell"])))
    return steps
