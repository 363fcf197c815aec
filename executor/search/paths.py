"""Robot paths in space-time: tracks, reservations and A* with vertex and swap conflicts.

A *track* says where a robot stands at the end of every tick from its start tick on; after its
last tick the robot holds its last cell until it is given a new track. A robot planning a path
treats the other robots' tracks as reservations: it may not end a tick where another robot
stands (vertex conflict) nor trade cells with one (swap conflict), and it only stops for good
on a cell that no other robot needs afterwards, so holding there never blocks a later tick.

Where the optional extension is built, the search (:func:`find_track` past its estimate) and
the reservation tables are compiled (executor/search/c/tracks.c), with the same results; the Python
versions here (:func:`_find_track`, :func:`_reserve`) stay as the reference and fallback.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Mapping, Sequence
from itertools import pairwise

from tilebots.executor.search.compiled import compiled_searches
from tilebots.executor.search.walks import distances_to

# The compiled search and tables where they are built (compiled.py), else Python.
_searches = compiled_searches()

FOREVER = 1 << 60
"""``last_use`` of a cell a robot holds for good."""


class Track:
    """Cells of one robot at the end of ticks ``start``, ``start + 1``, ..."""

    __slots__ = ("cells", "end", "start")

    def __init__(self, start: int, cells: Sequence[int]) -> None:
        if not cells:
            raise ValueError("a track has at least one cell")
        self.start = start
        self.cells = list(cells)
        self.end = start + len(self.cells) - 1
        """The last tick with a planned cell; the robot holds ``final`` afterwards (a track
        never changes, so this is known once; the scheduler asks it every tick)."""

    @classmethod
    def hold(cls, tick: int, cell: int) -> Track:
        return cls(tick, [cell])

    @property
    def final(self) -> int:
        return self.cells[-1]

    def at(self, tick: int) -> int:
        index = tick - self.start
        if index >= len(self.cells):
            return self.cells[-1]
        return self.cells[max(index, 0)]

    def uses(self, cell: int, since: int) -> bool:
        """Whether the robot stands on ``cell`` at some tick from ``since`` on."""
        first = max(since - self.start, 0)
        return cell in self.cells[first:] or (first >= len(self.cells) and cell == self.final)


TICK_BITS = 32
"""A state of the searches is one integer, ``cell << TICK_BITS | tick`` (ticks stay below
``2 ** TICK_BITS``): cheaper to hash and compare than a pair."""
TICKS = (1 << TICK_BITS) - 1


class Reservations:
    """The other robots' tracks from tick ``now`` on, indexed for the planner's questions."""

    def __init__(self, tracks: Iterable[Track], now: int) -> None:
        self.now = now
        reserve = _reserve if _searches is None else _searches.reserve
        self.at: dict[int, int]
        """The robot on a cell at a tick, by state (``cell << TICK_BITS | tick``)."""
        self.final: dict[int, int]
        """The tick from which a track's robot holds its last cell, by that cell."""
        self.last_use: dict[int, int]
        """The last tick a robot stands on a cell (:data:`FOREVER` for a last cell)."""
        self.horizon: int
        """The last tick with a planned cell (``now`` at least)."""
        self.at, self.final, self.last_use, self.horizon = reserve(tracks, now)

    def occupied(self, cell: int, tick: int) -> bool:
        if cell << TICK_BITS | tick in self.at:
            return True
        since = self.final.get(cell)
        return since is not None and tick >= since

    def swapped(self, source: int, target: int, tick: int) -> bool:
        """Whether some robot moves ``target -> source`` on ``tick`` (a swap with ours)."""
        owner = self.at.get(target << TICK_BITS | tick - 1)
        return owner is not None and self.at.get(source << TICK_BITS | tick) == owner

    def free_after(self, cell: int, tick: int) -> bool:
        """Whether no other robot stands on ``cell`` at ``tick`` or later."""
        return self.last_use.get(cell, -1) < tick

    def first_taken(self, cell: int, tick: int) -> int:
        """The first tick from ``tick`` on that another robot stands on ``cell``
        (:data:`FOREVER`: none)."""
        since = self.final.get(cell, FOREVER)
        for when in range(tick, min(since, self.horizon + 1)):
            if cell << TICK_BITS | when in self.at:
                return when
        return since


def _reserve(
    tracks: Iterable[Track], now: int
) -> tuple[dict[int, int], dict[int, int], dict[int, int], int]:
    """:class:`Reservations`' tables (``at``, ``final``, ``last_use``, ``horizon``) in Python:
    the reference of the compiled ``reserve`` (executor/search/c/tracks.c), which builds the
    same dicts in the same order."""
    at: dict[int, int] = {}
    final: dict[int, int] = {}
    last_use: dict[int, int] = {}
    horizon = now
    for owner, track in enumerate(tracks):
        end = track.end
        if end > horizon:
            horizon = end
        first = max(track.start, now)
        # The cells from ``first`` on, in tick order (a track's cells are its ticks).
        for tick, cell in enumerate(track.cells[first - track.start :], first):
            at[cell << TICK_BITS | tick] = owner
            if last_use.get(cell, -1) < tick:
                last_use[cell] = tick
        final[track.final] = end
        last_use[track.final] = FOREVER
    return at, final, last_use, horizon


def plan_path(
    neighbours: Sequence[tuple[int, ...]],
    walkable: Sequence[int],
    start: int,
    start_tick: int,
    goals: Mapping[int, int],
    reservations: Reservations,
    move_ticks: int = 1,
    budget: int | None = None,
    heuristic: Mapping[int, int] | None = None,
) -> Track | None:
    """The cheapest conflict-free track from ``start`` (held at ``start_tick``) to a goal cell
    it can then hold; a goal's cost (in ticks) is added to the arrival tick. ``None`` when
    there is none, or when ``budget`` state expansions did not find one. ``heuristic`` is
    :func:`distances_to` of the goals when the caller has it already.

    Waiting is only useful while other robots still move, so states after the reservations'
    horizon are merged over time: the search space is finite and the search always ends.
    """
    args = (neighbours, walkable, start, start_tick, goals, reservations, move_ticks)
    return find_track(*args, budget, heuristic)[0]


def find_track(
    neighbours: Sequence[tuple[int, ...]],
    walkable: Sequence[int],
    start: int,
    start_tick: int,
    goals: Mapping[int, int],
    reservations: Reservations,
    move_ticks: int = 1,
    budget: int | None = None,
    heuristic: Mapping[int, int] | None = None,
) -> tuple[Track | None, bool]:
    """:func:`plan_path`, and whether the search settled the question: ``False`` when it
    found no track before its budget ran out (there may be one)."""
    if heuristic is None:
        heuristic = distances_to(neighbours, walkable, goals, move_ticks)
    if start not in heuristic:
        return None, True
    if _searches is None:
        return _find_track(neighbours, start, start_tick, goals, reservations, move_ticks,
                           budget, heuristic)
    cells, settled = _searches.search(
        neighbours,
        start,
        start_tick,
        goals if type(goals) is dict else dict(goals),
        reservations.at,
        reservations.final,
        reservations.last_use,
        reservations.horizon,
        move_ticks,
        -1 if budget is None else budget,
        heuristic if type(heuristic) is dict else dict(heuristic),
    )
    return (None if cells is None else Track(start_tick, cells)), settled


def _find_track(
    neighbours: Sequence[tuple[int, ...]],
    start: int,
    start_tick: int,
    goals: Mapping[int, int],
    reservations: Reservations,
    move_ticks: int,
    budget: int | None,
    heuristic: Mapping[int, int],
    *,
    dive: bool = True,
) -> tuple[Track | None, bool]:
    """:func:`find_track` once ``start`` has an estimate, in Python: the reference of the
    compiled search (executor/search/c/tracks.c), which gives the same tracks. ``dive``:
    moves of one tick try :func:`_dive` first (``False``: the search alone, which gives the
    same tracks; a test compares the two)."""
    if move_ticks == 1 and dive:
        dived = _dive(neighbours, start, start_tick, goals, reservations, budget, heuristic)
        if dived is not None:
            return dived, True
    horizon = reservations.horizon
    at, final, last_use = reservations.at, reservations.final, reservations.last_use
    # A state is ``cell << TICK_BITS | tick``; the closed states past the horizon merge into
    # the tick after it. A heap entry is one integer ordered as (f, h, sequence) would be;
    # the sequence (the push's number) indexes ``pushed``: the state, or its complement for a
    # reached goal.
    bits, ticks = TICK_BITS, TICKS
    merged = horizon + 1
    first = start << bits | start_tick
    h = heuristic[start]
    heap = [(h << bits | h) << bits]
    pushed = [first]
    parent: dict[int, int] = {first: -1}
    closed: set[int] = set()
    sequence = 0
    expanded = 0
    pop, push, record = heapq.heappop, heapq.heappush, pushed.append
    while heap:
        entry = pop(heap)
        state = pushed[entry & ticks]
        if state < 0:
            return _track(parent, ~state, start_tick, move_ticks), True
        cell, tick = state >> bits, state & ticks
        if tick > merged:
            if (cell << bits | merged) in closed:
                continue
            closed.add(cell << bits | merged)
        elif state in closed:
            continue
        else:
            closed.add(state)
        expanded += 1
        if budget is not None and expanded > budget:
            return None, False
        cost = goals.get(cell)
        if cost is not None and last_use.get(cell, -1) <= tick:
            sequence += 1
            push(heap, (tick - start_tick + cost) << 2 * bits | sequence)
            record(~state)
        # The states that follow, in order: waiting a tick, then each neighbour.
        since = final.get(cell)
        if tick <= horizon and not (state + 1 in at or (since is not None and tick >= since - 1)):
            waited = state + 1  # never past ``merged``
            # A state pushed before comes off the heap before this push would (the same
            # cost and estimate, an earlier sequence), so this one would find it closed.
            if waited not in parent and waited not in closed:
                parent[waited] = state
                h = entry >> bits & ticks  # the cell's own estimate
                sequence += 1
                push(heap, ((tick + 1 - start_tick + h) << bits | h) << bits | sequence)
                record(waited)
        arrive = tick + move_ticks
        if move_ticks > 1 and any(
            state + k in at or (since is not None and tick + k >= since)
            for k in range(1, move_ticks)
        ):
            continue  # it must stay on its cell for the move's first ticks
        here = cell << bits | arrive
        spent = arrive - start_tick
        for nb in neighbours[cell]:
            h = heuristic.get(nb)
            if h is None:
                continue
            there = nb << bits | arrive
            if there in at:
                continue
            since = final.get(nb)
            if since is not None and arrive >= since:
                continue
            # A swap: the robot on ``nb`` the tick before is on our cell at the arrival.
            owner = at.get(there - 1)
            if owner is not None and at.get(here) == owner:
                continue
            if there in parent or (there if arrive <= merged else nb << bits | merged) in closed:
                continue
            parent[there] = state
            sequence += 1
            push(heap, ((spent + h) << bits | h) << bits | sequence)
            record(there)
    return None, True


def _dive(
    neighbours: Sequence[tuple[int, ...]],
    start: int,
    start_tick: int,
    goals: Mapping[int, int],
    reservations: Reservations,
    budget: int | None,
    heuristic: Mapping[int, int],
) -> Track | None:
    """The track :func:`plan_path` finds (moves of one tick) when a shortest way is free,
    without its queue; ``None`` where the way is not (the search then decides).

    With nothing in the way the search only ever takes the first state it reached among those
    of least cost and estimate: from each cell, the first neighbour (in ``neighbours`` order)
    one step closer that is free when it gets there, down to the first goal it may hold that
    costs what the estimate promised. Any other case goes to the search.
    """
    at, final, last_use = reservations.at, reservations.final, reservations.last_use
    bits = TICK_BITS
    best = heuristic[start]
    cell, tick, cells = start, start_tick, [start]
    # The search expands every cell of the dive, and before it returns at most one state more
    # per neighbour (goals of the same cost beside the last step): the dive leaves a budget
    # that close to the search.
    while budget is None or len(cells) + 4 <= budget:
        spent = len(cells) - 1
        cost = goals.get(cell)
        if cost is not None and spent + cost == best and last_use.get(cell, -1) <= tick:
            return Track(start_tick, cells)
        closer = heuristic[cell] - 1
        tick += 1
        for nb in neighbours[cell]:
            if heuristic.get(nb) != closer:
                continue
            there = nb << bits | tick
            if there in at:
                continue
            since = final.get(nb)
            if since is not None and tick >= since:
                continue
            owner = at.get(there - 1)
            if owner is not None and at.get(cell << bits | tick) == owner:
                continue  # a swap
            cell = nb
            break
        else:
            return None  # no free step closer: the search goes round or waits
        cells.append(cell)
    return None


def _track(parent: dict[int, int], state: int, start_tick: int, move_ticks: int) -> Track:
    """The track of the states that lead to ``state`` (``parent``: each state's origin)."""
    states = [state]
    while (step := parent[states[-1]]) != -1:
        states.append(step)
    states.reverse()
    cells = [states[0] >> TICK_BITS]
    for before, here in pairwise(states):
        # A move of `move_ticks` ticks keeps the robot on its cell until the last one.
        cells.extend([cells[-1]] * ((here & TICKS) - (before & TICKS) - 1))
        cells.append(here >> TICK_BITS)
    return Track(start_tick, cells)
