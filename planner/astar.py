"""The exact search: A* over states ``(configuration, robot cell)``, the one that the exact
solver (exact.py) and the improver's windows (window.py) run.

A state is a tile set ``S`` (a bit mask) and the cell the robot stands on: the last dropoff,
or the start's robot cell (``None``, nowhere, before the first move when none is given, so
the first pickup is free). Its successors are the valid moves ``(P, D)`` of docs/formats.md,
"Model", each costing ``d_P + d_D`` exactly as :func:`planner.cost.step_cost` computes them
(:func:`move_table`), optionally only from and to an allowed set of cells.

What a caller searches for is a :class:`SearchTask`: the start, the goal configuration, an
admissible heuristic, the allowed cells, an optional upper bound (only strictly cheaper
sequences are wanted; states whose ``f`` reaches it are not queued) and an optional cost to
pay after the goal (``finish``, which depends on where the robot ends). Without ``finish``
the first goal state taken from the queue ends the search; with it, a goal state is queued
once more as a *final* entry at its cost plus its finish, and is still expanded (leaving the
goal and coming back can leave the robot nearer); the first final entry taken is optimal.
The heuristic need not be consistent: a state whose best cost improves is queued again
(stale entries are skipped).

A :class:`SearchBudget` caps the expanded states and says how often the termination
condition is polled. Determinism: moves are generated in ascending cell order and queue ties
go to final entries, then to lower ``h`` (deeper states), then to insertion order.
"""

from __future__ import annotations

import enum
import heapq
import time
from collections.abc import Callable
from dataclasses import dataclass

from tilebots.planner.configuration import Configuration, tile_distances
from tilebots.planner.interface import ProgressCallback
from tilebots.planner.move import Move
from tilebots.planner.termination import Progress, StopReason, Termination
from tilebots.planner.workspace import Workspace

MoveTable = tuple[tuple[int, dict[int, int], tuple[tuple[int, int, int], ...]], ...]
"""Per leaf ``P``: its tile distances over ``S`` and the valid ``(D, d_D, S - P + D)``."""

Heuristic = Callable[[int, int | None], int]
"""A lower bound on the cost from ``(bits, robot)`` to the goal (its finish included)."""

Finish = Callable[[int | None], int]
"""The exact cost still to pay once the goal is reached with the robot at a cell."""

_FINAL, _REGULAR = 0, 1
"""Queue entry kinds: a final entry sorts before a state of the same ``f``."""


def move_table(workspace: Workspace, bits: int, allowed: int | None = None) -> MoveTable:
    """Every valid move from the configuration ``bits`` with its carry distance ``d_D``;
    with ``allowed`` (a mask), only the moves from and to its cells (the improver's windows),
    and the tile walks only from the leaves that may move.

    ``d_P`` and ``d_D`` come from one BFS per leaf ``P`` over ``S``: ``d_P`` is that BFS read
    at the robot cell (tile walks are symmetric) and ``d_D`` is one more than the nearest tile
    neighbour of ``D`` (a walk over ``S + {D}`` enters ``D`` last)."""
    config = Configuration(workspace, bits)
    neighbours = workspace.neighbours
    boundary = config.boundary()
    if allowed is not None:
        boundary = tuple(cell for cell in boundary if allowed >> cell & 1)
    table = []
    for pickup in config.leaves():
        if allowed is not None and not allowed >> pickup & 1:
            continue
        rest = bits & ~(1 << pickup)
        walk = tile_distances(workspace, bits, pickup)
        moves = []
        for dropoff in boundary:
            # Rule 3 asks for a neighbour in S - P; the carry may still enter D from P.
            if not any(rest >> nb & 1 for nb in neighbours[dropoff]):
                continue
            carry = 1 + min(walk[nb] for nb in neighbours[dropoff] if bits >> nb & 1)
            moves.append((dropoff, carry, rest | 1 << dropoff))
        table.append((pickup, walk, tuple(moves)))
    return tuple(table)


@dataclass(frozen=True)
class SearchTask:
    """What one search looks for.

    - ``workspace``; ``start`` and ``goal``: configurations as bit masks; ``robot``: the
      robot's cell at the start (``None``: nowhere, the first pickup is free).
    - ``heuristic``: admissible from every state; 0 at the goal when there is no ``finish``.
    - ``allowed``: the cells tiles may move from and to (``None``: all).
    - ``upper``: only sequences costing strictly less are wanted (``None``: any).
    - ``finish``: the cost after the goal, by the robot's cell there (``None``: nothing, and
      the first goal state taken from the queue ends the search).
    """

    workspace: Workspace
    start: int
    robot: int | None
    goal: int
    heuristic: Heuristic
    allowed: int | None = None
    upper: int | None = None
    finish: Finish | None = None


@dataclass(frozen=True)
class SearchBudget:
    """``max_expanded``: the cap on expanded states; ``check_every``: expansions between two
    polls of the termination condition and the progress callback."""

    max_expanded: int
    check_every: int


class SearchStatus(enum.Enum):
    FOUND = "found"
    """The cheapest sequence (under ``upper``, its finish included): proven optimal."""
    EXHAUSTED = "exhausted"
    """The queue ran dry: no sequence reaches the goal (for less than ``upper``)."""
    CAPPED = "capped"
    """``max_expanded`` states were expanded first."""
    STOPPED = "stopped"
    """The termination condition fired first (``SearchResult.stop`` says why)."""

    @property
    def finished(self) -> bool:
        """The search ran to its end: its answer is proven."""
        return self in (SearchStatus.FOUND, SearchStatus.EXHAUSTED)


@dataclass(frozen=True)
class SearchResult:
    """A search's outcome: with ``FOUND``, the moves and their cost (the finish included).
    ``expanded`` states expanded, ``generated`` queue entries pushed (the start's included),
    ``states`` distinct states stored, ``configurations`` move tables built; ``stop`` is
    ``MAX_EXPANDED`` when ``CAPPED``, the condition's reason when ``STOPPED``."""

    status: SearchStatus
    moves: tuple[Move, ...] = ()
    cost: int = 0
    expanded: int = 0
    generated: int = 0
    states: int = 0
    configurations: int = 0
    stop: StopReason = StopReason.COMPLETED


def search(
    task: SearchTask,
    budget: SearchBudget,
    termination: Termination,
    progress: ProgressCallback | None = None,
) -> SearchResult:
    """The cheapest move sequence of ``task`` (the module docstring), within ``budget``.

    Every ``budget.check_every`` expansions the search makes one :class:`Progress` snapshot of
    its own counts (``iterations`` and ``expanded``: expanded states, ``nodes``: states
    stored), hands it to ``progress`` and asks ``termination.reason`` of it; a caller that
    runs the search as a step of its own (the improver's windows) hands it its condition
    :class:`planner.termination.AsOf` its own progress.
    """
    workspace, goal, heuristic, finish = task.workspace, task.goal, task.heuristic, task.finish
    allowed = task.allowed
    limit = task.upper if task.upper is not None else 1 << 62  # no bound: never reached
    shift = (workspace.size + 1).bit_length()
    robot_mask = (1 << shift) - 1
    # a state's key: bits << shift | robot + 1 (0: no robot yet)
    start_key = task.start << shift | (0 if task.robot is None else task.robot + 1)
    best = {start_key: 0}
    parent: dict[int, tuple[int, int, int]] = {}
    tables: dict[int, MoveTable] = {}
    began = time.perf_counter()

    def result(
        status: SearchStatus,
        expanded: int,
        stop: StopReason = StopReason.COMPLETED,
        key: int | None = None,
        cost: int = 0,
    ) -> SearchResult:
        """The outcome; with ``key`` (a goal state), the moves that reach it."""
        steps = []
        while key in parent:
            key, pickup, dropoff = parent[key]
            steps.append(Move(pickup, dropoff))
        return SearchResult(
            status,
            tuple(reversed(steps)),
            cost,
            expanded,
            queued,
            len(best),
            len(tables),
            stop,
        )

    h = heuristic(task.start, task.robot)
    queued = 1
    if h >= limit:
        return result(SearchStatus.EXHAUSTED, 0)
    # (f, kind, h, insertion counter, key); a final entry's h is its finish
    queue: list[tuple[int, int, int, int, int]] = [(h, _REGULAR, h, 0, start_key)]
    expanded = 0
    cap, every = budget.max_expanded, budget.check_every
    while queue:
        f, kind, h, _, key = heapq.heappop(queue)
        if kind == _FINAL:
            return result(SearchStatus.FOUND, expanded, key=key, cost=f)
        g = f - h
        if g > best[key]:
            continue
        bits, robot = key >> shift, (key & robot_mask) - 1
        if bits == goal:
            if finish is None:
                return result(SearchStatus.FOUND, expanded, key=key, cost=g)
            end = finish(None if robot < 0 else robot)
            if g + end < limit:
                heapq.heappush(queue, (g + end, _FINAL, end, queued, key))
                queued += 1
        if expanded >= cap:
            return result(SearchStatus.CAPPED, expanded, StopReason.MAX_EXPANDED)
        expanded += 1
        # The search's own counts, not an empty snapshot: counting conditions (MaxExpanded,
        # MaxNodes) then see what it did, and the caller learns why it stopped. A clock read
        # and a snapshot per check_every expansions cost nothing beside an expansion's move
        # table and heuristics, so the exact solver and the windows poll alike.
        if expanded % every == 0:
            snapshot = Progress(
                iterations=expanded,
                nodes=len(best),
                elapsed=time.perf_counter() - began,
                expanded=expanded,
            )
            if progress is not None:
                progress(snapshot)
            reason = termination.reason(snapshot)
            if reason is not None:
                return result(SearchStatus.STOPPED, expanded, reason)
        table = tables.get(bits)
        if table is None:
            table = tables[bits] = move_table(workspace, bits, allowed)
        for pickup, walk, moves in table:
            base = g if robot < 0 else g + walk[robot]
            for dropoff, carry, following in moves:
                cost = base + carry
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
                heapq.heappush(queue, (cost + h, _REGULAR, h, queued, next_key))
                queued += 1
    return result(SearchStatus.EXHAUSTED, expanded)
