"""Reordering a plan for several robots: each robot takes the moves near it, and the moves robots
carry out at the same time lie apart.

GLC grows the goal from one side, so consecutive moves work next to each other and robots
carrying them at once get in each other's way. The dependency that matters between moves is
whether a new order is still a valid move sequence (the same tile carried twice, a place where
a pick must happen first, and connectivity, which is not pairwise). The reordering keeps the
scheduler's invariant (docs/executor.md, "The concurrency rule"): the moves chosen so far,
followed by the others in plan order, form a valid sequence. A move may be taken ahead of the
earlier moves not yet taken only if it and then those are valid from the configuration so far;
the tiles afterwards are the same as in plan order, so the rest stays valid and the goal is the
same. Which move goes next is decided either by list scheduling on estimated times
(:func:`scheduled_order`) or by spreading consecutive moves apart (:func:`spread_order`): among
the next ``window`` moves the one farthest from the last ``k - 1`` taken goes next, when it is
clearly farther than the first.

Cells are the workspace's flat indices.
"""

from __future__ import annotations

from collections.abc import Sequence

from tilebots.executor.check.pick_rules import valid_in_order
from tilebots.executor.core.tasks import tasks_of
from tilebots.maps.tilemap import Cell
from tilebots.planner.configuration import Configuration
from tilebots.planner.move import Move
from tilebots.robots.model import Durations

MARGIN = 4
"""How many cells farther a later move must be to be taken ahead of the first."""


def spread_order(
    start: Configuration, moves: Sequence[Move], robots: int, window: int
) -> tuple[int, ...]:
    """The indices of ``moves`` in a valid order that spreads consecutive moves apart."""
    cell = start.workspace.cell
    spots = [(cell(m.pickup), cell(m.dropoff)) for m in moves]

    def apart(i: int, j: int) -> int:
        return min(abs(a[0] - b[0]) + abs(a[1] - b[1]) for a in spots[i] for b in spots[j])

    pending = list(range(len(moves)))
    order: list[int] = []
    config = start
    while pending:
        recent = order[-(robots - 1) :] if robots > 1 else []

        def spread(i: int, recent: list[int] = recent) -> int:
            return min((apart(i, r) for r in recent), default=0)

        first = spread(pending[0])
        ranked = sorted(range(1, min(window, len(pending))), key=lambda p: -spread(pending[p]))
        chosen = 0
        for position in ranked:
            if spread(pending[position]) < first + MARGIN:
                break
            ahead = [moves[pending[position]], *(moves[i] for i in pending[:position])]
            if valid_in_order(config, ahead):
                chosen = position
                break
        index = pending.pop(chosen)
        order.append(index)
        config = config.moved(moves[index].pickup, moves[index].dropoff)
    return tuple(order)


NEAR = 8
"""Moves under way at once whose pickups and dropoffs come closer than this many cells (in
Manhattan distance) get in each other's way: the closer, the dearer (:func:`scheduled_order`)."""

CROWDING = 8
"""Ticks added to a move's estimated end per cell it comes closer than :data:`NEAR` to a
move under way at the same time (8 rather than 2: robots working further apart wait less
for each other; docs/executor.md, "Reordering")."""


def scheduled_order(
    start: Configuration,
    moves: Sequence[Move],
    starts: Sequence[int],
    durations: Durations,
    window: int,
) -> tuple[int, ...]:
    """The indices of ``moves`` in a valid order for robots starting on ``starts``, by list
    scheduling on estimated times.

    The robot free first (on estimates) takes, among the next ``window`` moves not yet taken
    that keep the invariant above, the one it would end soonest: its walk to the pickup and
    the carry (Manhattan distances), the pick and the place, after the move that brought the
    tile has ended, plus a crowding cost for coming close to the moves the other robots are
    doing meanwhile. So the moves robots carry out at the same time lie apart and each robot
    takes the moves near where it is, while the order stays a valid plan with the same goal.
    """
    cell = start.workspace.cell
    pickups = [cell(m.pickup) for m in moves]
    dropoffs = [cell(m.dropoff) for m in moves]
    tasks = tasks_of(tuple(moves))
    step, handling = durations.move, durations.pick + durations.place

    def distance(a: Cell, b: Cell) -> int:
        return abs(a[0] - b[0]) + abs(a[1] - b[1])

    def apart(i: int, j: int) -> int:
        ends_i, ends_j = (pickups[i], dropoffs[i]), (pickups[j], dropoffs[j])
        return min(distance(a, b) for a in ends_i for b in ends_j)

    robots = len(starts)
    where = [cell(s) for s in starts]
    free = [0] * robots  # when each robot is done with its last move, on estimates
    doing: list[int | None] = [None] * robots
    ends: dict[int, int] = {}
    pending = list(range(len(moves)))
    order: list[int] = []
    config = start
    while pending:
        robot = min(range(robots), key=lambda r: (free[r], r))
        now = free[robot]
        under_way = [
            m for r, m in enumerate(doing) if r != robot and m is not None and ends[m] > now
        ]
        # Each candidate's end by this robot, and that end with the crowding cost.
        estimates: dict[int, tuple[int, int]] = {}
        for i in pending[:window]:
            brought = tasks[i].waits_for
            begin = now if brought is None else max(now, ends.get(brought, 0))
            walk = max(distance(where[robot], pickups[i]) - 1, 0)
            carry = max(distance(pickups[i], dropoffs[i]) - 2, 0)
            end = begin + (walk + carry) * step + handling
            crowding = sum(max(NEAR - apart(i, j), 0) for j in under_way) * CROWDING * step
            estimates[i] = (end, end + crowding)
        ranked = sorted(range(len(estimates)), key=lambda p: (estimates[pending[p]][1], p))
        # The first move not yet taken is always valid; a later one if it and then the moves
        # it overtakes are.
        chosen = next(
            p
            for p in ranked
            if p == 0
            or valid_in_order(config, [moves[pending[p]], *(moves[i] for i in pending[:p])])
        )
        index = pending.pop(chosen)
        order.append(index)
        ends[index] = estimates[index][0]
        free[robot], doing[robot], where[robot] = ends[index], index, dropoffs[index]
        config = config.moved(moves[index].pickup, moves[index].dropoff)
    return tuple(order)
