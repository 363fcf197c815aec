"""The exact window of the anytime improver (improve.py): the cheapest move sequence from a
configuration ``S_i`` (robot where the plan has it) to ``S_j``, the walk to the next pickup
``P_j`` after it counted, tiles moved only from and to an allowed set of cells; the A* of
:mod:`planner.astar` with an admissible carry-plus-chain bound.
"""

from __future__ import annotations

from tilebots.planner.astar import SearchBudget, SearchResult, SearchTask, search
from tilebots.planner.configuration import Configuration, cells_of, tile_distances
from tilebots.planner.termination import Never, Termination
from tilebots.planner.workspace import Workspace

CHECK_EVERY = 128
"""Expansions between two polls of the termination condition: often enough that a time limit
is honoured inside a window (its cap can be 256,000 states), not only between windows."""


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
) -> SearchResult:
    """The cheapest moves from ``(start, robot)`` to ``target`` plus the walk over ``target``
    from the last dropoff to ``next_pickup`` (none: nothing after the window), moving tiles
    only from and to cells of ``allowed`` (a mask; ``None``: anywhere). ``CAPPED`` when the
    search expands ``max_expanded`` states first, ``STOPPED`` when ``termination`` fires
    (polled every :data:`CHECK_EVERY` expansions with the search's own counts: a planner
    hands it its condition :class:`planner.termination.AsOf` its progress), ``EXHAUSTED``
    when no such sequence costs less than ``upper`` (states whose ``f`` reaches it are not
    even queued: the improver asks only for strictly cheaper windows, and most windows have
    none).

    A*: ``h`` is a carry bound (:class:`_CarryBound`, below ``MWPM(S - T, T - S)``) plus the
    chain bound ``k - 1 + [robot given, not in S - T]`` (docs/optimal.md), both lower bounds
    on the cost to reach ``T``; the walk after it is non-negative, so ``h`` is admissible. A
    state in ``T`` is also a candidate end: the walk to ``next_pickup`` is the search's
    *finish*, so the state is queued once more as a final entry at its cost plus that walk
    (the first final entry taken is optimal) and still expanded (leaving ``T`` and coming
    back can leave the robot nearer).
    """
    goal = target.bits
    walk_after = None if next_pickup is None else tile_distances(workspace, goal, next_pickup)

    def finish(at: int | None) -> int:
        if walk_after is None or at is None:
            return 0
        return walk_after.get(at, 0)

    carry = _CarryBound(workspace, goal)

    def heuristic(bits: int, at: int | None) -> int:
        vacate = bits & ~goal
        if not vacate:
            return 0
        k = vacate.bit_count()
        chain = k - 1 + (0 if at is None or vacate >> at & 1 else 1)
        return carry(bits) + chain

    task = SearchTask(workspace, start.bits, robot, goal, heuristic, allowed, upper, finish)
    condition = Never() if termination is None else termination
    return search(task, SearchBudget(max_expanded, CHECK_EVERY), condition)
