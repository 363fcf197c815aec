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
import gc
from collections.abc import Sequence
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
    """Steps the graph serialises that the schedule overlaps: following moves (an entry on the
    tick of the exit it waits for) and, with actions longer than a tick, steps the schedule
    starts while a step they wait for is still under way. Lockstep is safe for none of them."""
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
    # The construction makes objects by the ten thousand and no reference cycle, so the
    # cyclic collector, set off by the allocations, would only scan the growing graph (and
    # the caller's whole heap) for nothing: a third of the time on the longest schedules.
    collecting = gc.isenabled()
    gc.disable()
    try:
        return _built(schedule, durations)
    finally:
        if collecting:
            gc.enable()


def _built(schedule: Schedule, durations: Durations) -> ActionGraph:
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
    ticks_of = {kind: durations.of(kind) for kind in ActionKind}
    for index, actions in enumerate(schedule.ticks):
        tick = index + 1
        first = len(steps)
        for action in _exits_first(tick, actions, cells):
            robot = action.robot
            node = len(steps)
            ticks = ticks_of[action.kind]
            step = Step(node, robot, len(of_robot[robot]), tick, action, ticks, cells[robot])
            steps.append(step)
            of_robot[robot].append(node)
        made = steps[first:]
        # Exits first: an entry on the tick of an exit waits for it (a following move).
        for step in made:
            if step.action.kind is ActionKind.MOVE:
                exit_of[step.origin] = step.node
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
                elif placed is not None:
                    needs.append(Dependency(placed, DependencyKind.TILE))
                if kind is ActionKind.MOVE:
                    cells[step.robot] = cell
                else:
                    needs += [Dependency(n, DependencyKind.CONNECTED) for n in last_picks]
                    needs += [Dependency(n, DependencyKind.CONNECTED) for n in places_since]
                    picks.append(step.node)
            kept = _others(steps, step.robot, needs) if needs else ()
            # The schedule starts this step before a step it waits for is done: on the exit's
            # tick (a following move) or, with longer actions, while that step is under way.
            start = step.planned_start
            following += any(steps[d.node].tick >= start for d in kept)
            waits.append(kept)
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


def _exits_first(tick: int, actions: Sequence[Action], cells: Sequence[Cell]) -> list[Action]:
    """The tick's actions without waits, a robot that leaves a cell before the one that enters
    it on the same tick (so the steps' order is one the dependencies allow), or
    :class:`DependencyCycle` for robots rotating on a ring of cells."""
    steps = [a for a in actions if a.kind is not ActionKind.WAIT]
    moves = {cells[a.robot]: a for a in steps if a.kind is ActionKind.MOVE}
    if not any(a.cell in moves for a in moves.values()):
        return steps
    # Each cell is left by one robot at most and entered by one at most: the moves of the
    # tick form chains (a robot enters the cell the next one leaves) and rings.
    entered_by = {a.cell: a for a in moves.values()}
    order: list[Action] = []
    placed: set[int] = set()
    for action in steps:
        if action.robot in placed:
            continue
        if action.kind is not ActionKind.MOVE:
            order.append(action)
            placed.add(action.robot)
            continue
        # Walk back to the head of the chain: the move whose target nobody leaves.
        chain = [action]
        while chain[-1].cell in moves and moves[chain[-1].cell].robot not in placed:
            after = moves[chain[-1].cell]
            if after is action:
                ring = ", ".join(
                    f"robot {a.robot} from {list(cells[a.robot])} to {list(a.cell or ())}"
                    for a in chain
                )
                raise DependencyCycle(
                    f"tick {tick}: the robots rotate on a ring of cells ({ring}): each waits "
                    "for the next to leave, so no order carries the tick out off lockstep"
                )
            chain.append(after)
        # The chain's far end leaves first; then, back along it, each robot that enters.
        for move in reversed(chain):
            order.append(move)
            placed.add(move.robot)
        # Robots entering the cell this one leaves come after it (the rest of the chain).
        follower = entered_by.get(cells[action.robot])
        while follower is not None and follower.robot not in placed:
            order.append(follower)
            placed.add(follower.robot)
            follower = entered_by.get(cells[follower.robot])
    return order
