"""The exact window of the anytime improver (improve.py, issue 14): the cheapest move
sequence from a configuration ``S_i`` (robot where the plan has it) to ``S_j``, the walk to the
next pickup ``P_j`` after it counted, tiles moved only from and to an allowed set of cells; A*
over ``(configuration, robot cell)`` states with an admissible carry-plus-chain bound.
"""

from __future__ import annotations

import enum
import heapq
from dataclasses import dataclass

from tilebots.planner.astar import MoveTable, move_table
from tilebots.planner.configuration import Configuration, cells_of, tile_distances
from tilebots.planner.move import Move
from tilebots.planner.termination import Progress, Termination
from tilebots.planner.workspace import Workspace


class WindowStatus(enum.Enum):
    FOUND = "found"
    """The cheapest window (under ``upper``): proven optimal within the allowed cells."""
    NONE_CHEAPER = "none cheaper"
    """The search ran dry: no window within the allowed cells (cheaper than ``upper``)."""
    GAVE_UP = "gave up"
    """The state cap or the termination condition stopped the search first."""


@dataclass(frozen=True)
class Window:
    """A window search's outcome: with ``FOUND``, the moves and their cost (the next pickup
    walk included); ``expanded`` the states the search expanded."""

    status: WindowStatus
    moves: tuple[Move, ...] = ()
    cost: int = 0
    expanded: int = 0


class _CarryBound:
    """A cheap admissible bound on the carry still to do from ``bits`` to ``goal``: the larger
    of "every tile of ``bits - goal`` travels at least to its nearest cell of ``goal - bits``"
    and the same from the goal side (both relax the geodesic MWPM, so both are below it).
    Memoised per configuration; the geodesic rows are kept as lists (fast to index)."""

    def __init__(self, workspace: Workspace, goal: int) -> None:
        self.workspace = workspace
        self.goal = goal
        self.memo: dict[int, int] = {}
        self.rows: dict[int, list[int]] = {}

    def row(self, cell: int) -> list[int]:
        found = self.rows.get(cell)
        if found is None:
            found = self.rows[cell] = self.workspace.geodesic_row(cell).tolist()
        return found

    def __call__(self, bits: int) -> int:
        found = self.memo.get(bits)
        if found is None:
            sources = cells_of(bits & ~self.goal)
            targets = cells_of(self.goal & ~bits)
            rows = [self.row(a) for a in sources]
            forward = sum(min(row[b] for b in targets) for row in rows)
            backward = sum(min(row[b] for row in rows) for b in targets)
            found = self.memo[bits] = max(forward, backward)
        return found


def solve_window(
    workspace: Workspace,
    start: Configuration,
    robot: int | None,
    target: Configuration,
    next_pickup: int | None = None,
    allowed: int | None = None,
    max_expanded: int = 4_000,
    termination: Termination | None = None,
    upper: int | None = None,
) -> Window:
    """The cheapest moves from ``(start, robot)`` to ``target`` plus the walk over ``target``
    from the last dropoff to ``next_pickup`` (none: nothing after the window), moving tiles
    only from and to cells of ``allowed`` (a mask; ``None``: anywhere). ``GAVE_UP`` when the
    search expands ``max_expanded`` states first (or ``termination`` fires), ``NONE_CHEAPER``
    when no such sequence costs less than ``upper`` (states whose ``f`` reaches it are not
    even queued: the improver asks only for strictly cheaper windows, and most windows have
    none).

    A*: ``h`` is a carry bound (:class:`_CarryBound`, below ``MWPM(S - T, T - S)``) plus the
    chain bound ``k - 1 + [robot
    given, not in S - T]`` (docs/optimal.md), both lower bounds on the cost to reach ``T``;
    the walk after it is non-negative, so ``h`` is admissible. A state in ``T`` is also a
    candidate end: it is queued once more as *final*, at its cost plus its exact walk to
    ``next_pickup``, and the first final entry taken from the queue is optimal. (A state in
    ``T`` is still expanded: leaving ``T`` and coming back can leave the robot nearer.)
    """
    goal = target.bits
    tables: dict[int, MoveTable] = {}
    walk_after = None if next_pickup is None else tile_distances(workspace, goal, next_pickup)

    def terminal(at: int | None) -> int:
        if walk_after is None or at is None:
            return 0
        return walk_after.get(at, 0)

    carry = _CarryBound(workspace, goal)
    shift = (workspace.size + 1).bit_length()
    mask = (1 << shift) - 1

    def heuristic(bits: int, at: int | None) -> int:
        vacate = bits & ~goal
        if not vacate:
            return 0
        k = vacate.bit_count()
        chain = k - 1 + (0 if at is None or vacate >> at & 1 else 1)
        return carry(bits) + chain

    start_key = start.bits << shift | (0 if robot is None else robot + 1)
    best = {start_key: 0}
    parent: dict[int, tuple[int, int, int]] = {}
    h = heuristic(start.bits, robot)
    limit = upper if upper is not None else 1 << 62
    if h >= limit:
        return Window(WindowStatus.NONE_CHEAPER)
    counter = 0
    # (f, final?, h, counter, key): final entries first among equal f, then deeper states
    queue: list[tuple[int, int, int, int, int]] = [(h, 1, h, counter, start_key)]
    expanded = 0
    while queue:
        f, regular, h, _, key = heapq.heappop(queue)
        bits, at = key >> shift, (key & mask) - 1
        at_cell = None if at < 0 else at
        if not regular:
            moves = []
            while key in parent:
                key, pickup, dropoff = parent[key]
                moves.append(Move(pickup, dropoff))
            return Window(WindowStatus.FOUND, tuple(reversed(moves)), f, expanded)
        g = f - h
        if g > best[key]:
            continue
        if bits == goal:
            end = terminal(at_cell)
            if g + end < limit:
                counter += 1
                heapq.heappush(queue, (g + end, 0, end, counter, key))
        if expanded >= max_expanded:
            return Window(WindowStatus.GAVE_UP, expanded=expanded)
        expanded += 1
        if termination is not None and expanded % 128 == 0 and termination.done(Progress()):
            return Window(WindowStatus.GAVE_UP, expanded=expanded)
        table = tables.get(bits)
        if table is None:
            table = tables[bits] = move_table(workspace, bits, allowed)
        for pickup, walk, options in table:
            base = g if at_cell is None else g + walk[at_cell]
            for dropoff, carry_steps, following in options:
                cost = base + carry_steps
                if cost >= limit:
                    continue
                next_key = following << shift | dropoff + 1
                known = best.get(next_key)
                if known is not None and known <= cost:
                    continue
                best[next_key] = cost
                parent[next_key] = (key, pickup, dropoff)
                h = heuristic(following, dropoff)
                if cost + h >= limit:
                    continue
                counter += 1
                heapq.heappush(queue, (cost + h, 1, h, counter, next_key))
    return Window(WindowStatus.NONE_CHEAPER, expanded=expanded)
