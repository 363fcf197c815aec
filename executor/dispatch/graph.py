"""The action dependency graph of a checked schedule: what each robot action must wait for
when the robots run at their own pace (docs/executor.md, "Asynchronous execution").

The nodes are every robot's actions except waits (:class:`Step`), in schedule order. A step
waits for its robot's previous step (robot order, implicit in ``ActionGraph.of_robot``) and for
the steps of other robots listed in ``ActionGraph.waits`` (:class:`Dependency`), of three kinds:

- ``CELL``: a robot enters a cell only after the robot before it there has left it (a moving
  robot holds both its cells until its move is done); a pick waits until every robot that stood
  on the tile has left it.
- ``TILE``: a step onto a cell waits for the place that put its tile there; a pick of a placed
  tile waits for that place; a place waits for the pick that freed its cell.
- ``CONNECTED``: a pick of the schedule's tick ``t`` waits for every pick of earlier ticks and
  every place of earlier ticks; places wait for nothing of the kind (a tile set on a cell next
  to the placer's tile never takes the structure apart). At any instant the tiles are then the
  schedule's tiles after some tick, less some of the next tick's picks, plus some later places:
  one piece (the argument is in docs/executor.md).

Every dependency runs from an earlier tick of the schedule to a later one, except a
*following move*: a robot enters a cell on the tick another leaves it, safe only in perfect
lockstep. The graph serialises it (the entry waits for the exit) and counts it; a ring of
following moves (robots rotating on a cycle of cells in one tick) is a cycle, reported as
:class:`DependencyCycle` naming the robots and the cells.

Built in one sweep over the schedule with a per-cell index of the last exit, pick and place
(O(n) for n actions), redundant edges left out: a dependency already implied through another
(the pick behind a place, the same robot's earlier step) is not listed.
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from tilebots.executor.core.schedule import Schedule
from tilebots.maps.tilemap import Cell
from tilebots.robots.model import UNIT_DURATIONS, Action, ActionKind, Durations


class DependencyKind(enum.Enum):
    """Why a step waits for another robot's step; the value is the event log's spelling."""

    CELL = "cell"
    TILE = "tile"
    CONNECTED = "connected"


@dataclass(frozen=True, slots=True)
class Step:
    """One robot action of the schedule: the ``index``-th non-wait action of ``robot``,
    planned to take effect on ``tick`` after ``ticks`` ticks (its duration), from ``origin``
    (the robot's cell before it)."""

    node: int
    robot: int
    index: int
    tick: int
    action: Action
    ticks: int
    origin: Cell

    @property
    def cell(self) -> Cell:
        """The action's target cell (a step has one: waits are not steps)."""
        assert self.action.cell is not None
        return self.action.cell

    @property
    def planned_start(self) -> int:
        """The tick the action starts on in the schedule (its first tick, 1-based)."""
        return self.tick - self.ticks + 1


@dataclass(frozen=True, slots=True)
class Dependency:
    """A step waits for step ``node`` (of another robot) to be done, because of ``kind``."""

    node: int
    kind: DependencyKind


class DependencyCycle(ValueError):
    """The schedule's dependencies form a cycle (robots rotating on a ring of cells in one
    tick): no order of the actions carries it out; the message names robots and cells."""


@dataclass(frozen=True)
class ActionGraph:
    """The dependency graph of a schedule; ``steps[n].node == n``, in schedule order (by tick,
    then robot), so every list of steps here is in an order the dependencies allow."""

    starts: tuple[Cell, ...]
    steps: tuple[Step, ...]
    waits: tuple[tuple[Dependency, ...], ...]
    """For every step, the other robots' steps it waits for."""
    of_robot: tuple[tuple[int, ...], ...]
    """Every robot's steps in its order (the robot-order dependencies)."""
    following: int
    """Following moves the graph serialises (an entry on the tick of the exit before it)."""
    makespan: int
    """The schedule's makespan (ticks)."""

    @property
    def robots(self) -> int:
        return len(self.starts)

    def __len__(self) -> int:
        return len(self.steps)

    def dependencies(self) -> int:
        """How many dependencies between robots the graph holds."""
        return sum(len(w) for w in self.waits)

    def previous(self, node: int) -> int | None:
        """The step of the same robot before ``node``, if any."""
        step = self.steps[node]
        return None if step.index == 0 else self.of_robot[step.robot][step.index - 1]


def build_graph(schedule: Schedule, durations: Durations = UNIT_DURATIONS) -> ActionGraph:
    """The dependency graph of ``schedule`` (checked by the tick rules beforehand: this
    trusts its actions to be legal), or :class:`DependencyCycle`."""
    cells = list(schedule.starts)
    steps: list[Step] = []
    waits: list[tuple[Dependency, ...]] = []
    of_robot: list[list[int]] = [[] for _ in range(schedule.robots)]
    # The per-cell index: the step that last left, picked at, placed on each cell.
    exit_of: dict[Cell, int] = {}
    pick_of: dict[Cell, int] = {}
    place_of: dict[Cell, int] = {}
    last_picks: list[int] = []
    """The picks of the latest tick with picks (CONNECTED: later picks wait for them)."""
    places_since: list[int] = []
    """The places from the tick of ``last_picks`` on (later picks wait for them too)."""
    following = 0
    following_ticks: list[int] = []
    ticks_of = {kind: durations.of(kind) for kind in ActionKind}
    wait, move = ActionKind.WAIT, ActionKind.MOVE
    for index, actions in enumerate(schedule.ticks):
        tick = index + 1
        made: list[Step] = []
        for action in actions:
            kind = action.kind
            if kind is wait:
                continue
            robot = action.robot
            node = len(steps)
            step = Step(node, robot, len(of_robot[robot]), tick, action, ticks_of[kind],
                        cells[robot])  # fmt: skip
            steps.append(step)
            made.append(step)
            of_robot[robot].append(node)
            # Exits first: an entry on the tick of an exit waits for it (a following move).
            if kind is move:
                exit_of[step.origin] = node
        picks: list[int] = []
        places: list[int] = []
        for step in made:
            kind, cell = step.action.kind, step.cell
            needs: list[Dependency] = []
            if kind is ActionKind.PLACE:
                freed = pick_of.get(cell)
                if freed is not None:
                    needs.append(Dependency(freed, DependencyKind.TILE))
                places.append(step.node)
            else:
                # The last robot there left after the tile was placed (it stood on it): its
                # exit implies the place; else the place is the later event.
                left, placed = exit_of.get(cell), place_of.get(cell)
                if left is not None and (placed is None or left > placed):
                    needs.append(Dependency(left, DependencyKind.CELL))
                    if steps[left].tick == tick:
                        following += 1
                        if following_ticks[-1:] != [tick]:
                            following_ticks.append(tick)
                elif placed is not None:
                    needs.append(Dependency(placed, DependencyKind.TILE))
                if kind is ActionKind.MOVE:
                    cells[step.robot] = cell
                else:
                    needs += [Dependency(n, DependencyKind.CONNECTED) for n in last_picks]
                    needs += [Dependency(n, DependencyKind.CONNECTED) for n in places_since]
                    picks.append(step.node)
            waits.append(_others(steps, step.robot, needs) if needs else ())
        for node in picks:
            pick_of[steps[node].cell] = node
        for node in places:
            place_of[steps[node].cell] = node
        if picks:
            last_picks, places_since = picks, places
        else:
            places_since = places_since + places
    graph = ActionGraph(
        starts=tuple(schedule.starts),
        steps=tuple(steps),
        waits=tuple(waits),
        of_robot=tuple(tuple(nodes) for nodes in of_robot),
        following=following,
        makespan=schedule.makespan,
    )
    if following:
        check_acyclic(graph, following_ticks)
    return graph


def _others(steps: Sequence[Step], robot: int, needs: list[Dependency]) -> tuple[Dependency, ...]:
    """``needs`` without repeats and without the robot's own steps (robot order has them)."""
    if len(needs) == 1:
        return () if steps[needs[0].node].robot == robot else (needs[0],)
    seen: set[int] = set()
    kept = []
    for need in needs:
        if need.node not in seen and steps[need.node].robot != robot:
            seen.add(need.node)
            kept.append(need)
    return tuple(kept)


def check_acyclic(graph: ActionGraph, ticks: Iterable[int] | None = None) -> None:
    """Raise :class:`DependencyCycle` when the graph's dependencies form a cycle (``ticks``:
    the only ticks with following moves, when the caller knows them)."""
    # Only following moves point within a tick, so a cycle lies among the moves of one tick.
    wanted = None if ticks is None else set(ticks)
    by_tick: dict[int, list[Step]] = {}
    for step in graph.steps:
        if step.action.kind is ActionKind.MOVE and (wanted is None or step.tick in wanted):
            by_tick.setdefault(step.tick, []).append(step)
    for tick, moves in sorted(by_tick.items()):
        inside = {s.node for s in moves}
        after = {s.node: [d.node for d in graph.waits[s.node] if d.node in inside] for s in moves}
        cycle = _find_cycle(after)
        if cycle:
            ring = ", ".join(
                f"robot {graph.steps[n].robot} from {list(graph.steps[n].origin)} to "
                f"{list(graph.steps[n].cell)}"
                for n in cycle
            )
            raise DependencyCycle(
                f"tick {tick}: the robots rotate on a ring of cells ({ring}): each waits for "
                "the next to leave, so no order carries the tick out off lockstep"
            )


def _find_cycle(after: dict[int, list[int]]) -> list[int]:
    """A cycle of the graph ``after`` (node -> nodes it waits for), or []."""
    colour: dict[int, int] = {}
    for root in sorted(after):
        if colour.get(root):
            continue
        path: list[int] = []
        stack = [(root, iter(after[root]))]
        colour[root] = 1
        path.append(root)
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                colour[node] = 2
                stack.pop()
                path.pop()
            elif colour.get(child) == 1:
                return path[path.index(child) :]
            elif not colour.get(child):
                colour[child] = 1
                path.append(child)
                stack.append((child, iter(after.get(child, ()))))
    return []
