"""The tiles in flight landed after a robot was lost (docs/executor.md, "A lost robot's work
taken over"): every tile a survivor carries, and every relay tile resting on the ground,
brought to the dropoffs of the tiles in flight, with the lost robot (and a stand-in on each
other cell it holds) frozen.

One tile after the other: a joint search (joint/search.py) in which one survivor acts and
every other robot waits, the situation narrowed to one dropoff (the tiles are alike, so any
tile in flight may go to any dropoff): a carrier walks beside it and places, or a free
survivor takes a resting relay tile up and carries it there. One robot acting makes each
search a walk over the tiles, quick and exact (a search that explores everything says there
is no way). Where no single robot can land any tile (the lost robot bars the way, or they
stand in each other's way), a carrier puts its tile down on the nearest free cell it can
reach (the rest is then replanned from there), relay tiles no one can take on stay where
they rest, and only where no carrier can put its tile down either, one joint search with
every survivor acting, within its budget, lands them all.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace

from tilebots.executor.joint.search import JointResult, JointStatus, Situation, joint_search
from tilebots.planner.configuration import cells_of
from tilebots.planner.workspace import Workspace
from tilebots.robots.model import Action, ActionKind, Durations

ALONE_BUDGET = 20_000
"""States of a search in which one robot acts (its cells times its carrying: a walk)."""


@dataclass(frozen=True)
class Landing:
    """The ticks that landed every tile in flight (every robot in them, the frozen ones
    waiting), the situation after them, and how many of its moves they started; ``states``
    the search states spent; ``ticks`` empty and ``landed`` false where no way was found."""

    landed: bool
    ticks: tuple[tuple[Action, ...], ...]
    situation: Situation
    started: int
    states: int


def land(
    workspace: Workspace,
    situation: Situation,
    frozen: frozenset[int],
    durations: Durations,
    budget: int,
) -> Landing:
    """Every tile in flight of ``situation`` landed, the robots of ``frozen`` only waiting."""
    ticks: list[tuple[Action, ...]] = []
    states = 0
    robots = range(len(situation.cells))
    while situation.dropoffs:
        step = None
        for robot in sorted(robots, key=lambda r: (not situation.carrying[r], r)):
            if robot in frozen or not (situation.carrying[robot] or situation.resting):
                continue
            for dropoff in _nearest(workspace, situation, robot):
                alone = replace(situation, dropoffs=1 << dropoff, moves=())
                found = joint_search(
                    workspace,
                    alone,
                    durations,
                    ALONE_BUDGET,
                    frozen=frozenset(robots) - {robot},
                    until=0,
                )
                states += found.states
                if found.status is JointStatus.FOUND:
                    step = (found, robot, dropoff)
                    break
            if step is not None:
                break
        if step is None:
            put = _put_down(workspace, situation, frozen, durations)
            if put is not None:
                more, situation = put
                ticks += more
                continue
            if situation.resting and not any(situation.carrying):
                # Relay tiles no one can take on rest on the ground: tiles like the others.
                situation = replace(situation, dropoffs=0, resting=0)
                continue
            return _together(workspace, situation, frozen, durations, budget, ticks, states)
        found, robot, dropoff = step
        ticks += found.ticks
        situation = _after(workspace, situation, found, robot, dropoff)
    return Landing(True, tuple(ticks), situation, 0, states)


def _together(
    workspace: Workspace,
    situation: Situation,
    frozen: frozenset[int],
    durations: Durations,
    budget: int,
    ticks: list[tuple[Action, ...]],
    states: int,
) -> Landing:
    """The tiles still in flight landed by one joint search, every survivor acting."""
    found = joint_search(workspace, situation, durations, budget, frozen=frozen, until=0)
    states += found.states
    if found.status is not JointStatus.FOUND:
        return Landing(False, (), situation, 0, states)
    after = _after(workspace, situation, found, None, -1)
    return Landing(True, (*ticks, *found.ticks), after, found.started, states)


def _after(
    workspace: Workspace,
    situation: Situation,
    found: JointResult,
    robot: int | None,
    dropoff: int,
) -> Situation:
    """``situation`` after a landing search's ticks: the robots on their cells, ``robot``
    (``None``: every robot) carrying nothing, the tiles in flight but the one landed on
    ``dropoff`` (``-1``: all of them) still in flight, the relay tiles that rest now."""
    resting = situation.resting
    for tick in found.ticks:
        for action in tick:
            if action.kind is ActionKind.WAIT:
                continue
            assert action.cell is not None
            bit = 1 << workspace.index(action.cell)
            if action.kind is ActionKind.PICK:
                resting &= ~bit
            elif action.kind is ActionKind.PLACE and bit != 1 << dropoff:
                resting |= bit
    everyone = robot is None
    carrying = tuple(
        False if everyone or r == robot else carries for r, carries in enumerate(situation.carrying)
    )
    return replace(
        situation,
        cells=tuple(found.cells),
        carrying=carrying,
        waited=(0,) * len(found.cells),
        tiles=found.tiles,
        dropoffs=0 if everyone else situation.dropoffs & ~(1 << dropoff),
        resting=0 if everyone else resting,
        moves=situation.moves[found.started :],
    )


def _put_down(
    workspace: Workspace, situation: Situation, frozen: frozenset[int], durations: Durations
) -> tuple[list[tuple[Action, ...]], Situation] | None:
    """A carrier that can reach no dropoff puts its tile down on the nearest free cell it
    can reach (no dropoff of a tile in flight): the ticks and the situation after, one
    dropoff fewer in flight (the least attached: tiles are alike); ``None`` where no
    carrier can. The rest then goes from a configuration the plan does not know."""
    tiles, dropoffs, cells = situation.tiles, situation.dropoffs, situation.cells
    neighbours, free = workspace.neighbours, workspace.free
    for robot in range(len(cells)):
        if robot in frozen or not situation.carrying[robot]:
            continue
        others = {c for r, c in enumerate(cells) if r != robot}
        came: dict[int, int] = {cells[robot]: -1}
        queue = deque([cells[robot]])
        while queue:
            here = queue.popleft()
            spot = next(
                (nb for nb in neighbours[here] if free[nb] and not (tiles | dropoffs) >> nb & 1),
                None,
            )
            if spot is not None:
                return _walk_and_place(workspace, situation, robot, came, here, spot, durations)
            for nb in neighbours[here]:
                walkable = tiles >> nb & 1 and not situation.resting >> nb & 1
                if walkable and nb not in others and nb not in came:
                    came[nb] = here
                    queue.append(nb)
    return None


def _walk_and_place(
    workspace: Workspace,
    situation: Situation,
    robot: int,
    came: dict[int, int],
    here: int,
    spot: int,
    durations: Durations,
) -> tuple[list[tuple[Action, ...]], Situation]:
    """The ticks of ``robot`` walking back along ``came`` to ``here`` and placing on
    ``spot`` (each action after its ``d - 1`` waits), and the situation after."""
    path = [here]
    while came[path[-1]] >= 0:
        path.append(came[path[-1]])
    path.reverse()
    robots = len(situation.cells)
    cell = workspace.cell
    steps = [Action(robot, ActionKind.MOVE, cell(c)) for c in path[1:]]
    steps.append(Action(robot, ActionKind.PLACE, cell(spot)))
    ticks: list[tuple[Action, ...]] = []
    waits = tuple(Action.wait(r) for r in range(robots))
    for action in steps:
        ticks += [waits] * (durations.of(action.kind) - 1)
        ticks.append(tuple(action if r == robot else waits[r] for r in range(robots)))
    tiles = situation.tiles | 1 << spot

    def attached(dropoff: int) -> tuple[int, int]:
        return sum(tiles >> nb & 1 for nb in workspace.neighbours[dropoff]), dropoff

    dropped = min(cells_of(situation.dropoffs), key=attached)
    after = replace(
        situation,
        cells=tuple(here if r == robot else c for r, c in enumerate(situation.cells)),
        carrying=tuple(False if r == robot else k for r, k in enumerate(situation.carrying)),
        tiles=tiles,
        dropoffs=situation.dropoffs & ~(1 << dropped),
    )
    return ticks, after


def _nearest(workspace: Workspace, situation: Situation, robot: int) -> list[int]:
    """The dropoffs in flight, nearest to ``robot`` first (Manhattan, then cell order)."""
    width, here = workspace.width, situation.cells[robot]

    def distance(cell: int) -> tuple[int, int]:
        return abs(cell // width - here // width) + abs(cell % width - here % width), cell

    return sorted(cells_of(situation.dropoffs), key=distance)
