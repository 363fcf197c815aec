"""Robot paths in space-time: tracks, reservations and A* with vertex and swap conflicts.

A *track* says where a robot stands at the end of every tick from its start tick on; after its
last tick the robot holds its last cell until it is given a new track. A robot planning a path
treats the other robots' tracks as reservations: it may not end a tick where another robot
stands (vertex conflict) nor trade cells with one (swap conflict), and it only stops for good
on a cell that no other robot needs afterwards, so holding there never blocks a later tick.
"""

from __future__ import annotations

import heapq
from collections.abc import Collection, Iterable, Mapping, Sequence
from itertools import pairwise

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
        self.horizon = now
        self.at: dict[int, int] = {}
        """The robot on a cell at a tick, by state (``cell << TICK_BITS | tick``)."""
        self.final: dict[int, int] = {}
        self.last_use: dict[int, int] = {}
        at, last_use = self.at, self.last_use
        for owner, track in enumerate(tracks):
            end = track.end
            if end > self.horizon:
                self.horizon = end
            first = max(track.start, now)
            # The cells from ``first`` on, in tick order (a track's cells are its ticks).
            for tick, cell in enumerate(track.cells[first - track.start :], first):
                at[cell << TICK_BITS | tick] = owner
                if last_use.get(cell, -1) < tick:
                    last_use[cell] = tick
            self.final[track.final] = end
            last_use[track.final] = FOREVER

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


def distances_to(
    neighbours: Sequence[tuple[int, ...]],
    walkable: Sequence[int],
    goals: Mapping[int, int],
    step: int,
    wanted: Collection[int] = (),
) -> dict[int, int]:
    """Ticks from every walkable cell to the cheapest goal (goal cost + ``step`` per move).

    ``walkable`` is a mask over the flat cells (non-zero: a robot may stand there). With
    ``wanted`` cells the search may stop once it has their distances (the others may then
    be missing).
    """
    # Every step costs the same, so the search goes level by level (Dijkstra without a
    # heap): cells of one cost expand into the next. Goals of several costs each open their
    # own level, and a cell takes its distance when its cheapest level comes up.
    levels: dict[int, list[int]] = {}
    for cell, cost in goals.items():
        if walkable[cell]:
            levels.setdefault(cost, []).append(cell)
    if len(levels) == 1:
        ((cost, frontier),) = levels.items()
        return _levels(neighbours, walkable, frontier, cost, step, wanted)
    found: dict[int, int] = {}
    pending = sorted(levels)
    missing = set(wanted)
    open_ = bytearray(walkable)  # walkable cells without a distance yet
    while pending:
        cost = heapq.heappop(pending)
        following = cost + step
        reached = levels.pop(cost)
        ahead = levels.get(following)
        if ahead is None:
            ahead = []
        for cell in reached:
            if not open_[cell]:
                continue
            open_[cell] = 0
            found[cell] = cost
            for nb in neighbours[cell]:
                if open_[nb]:
                    ahead.append(nb)
        if missing:
            missing.difference_update(reached)
            if not missing:
                break
        if ahead and following not in levels:
            levels[following] = ahead
            heapq.heappush(pending, following)
    return found


def _levels(
    neighbours: Sequence[tuple[int, ...]],
    walkable: Sequence[int],
    frontier: list[int],
    cost: int,
    step: int,
    wanted: Collection[int],
) -> dict[int, int]:
    """:func:`distances_to` of goals that all cost ``cost`` (``frontier``, walkable): a
    breadth-first search, a cell's distance set as the search first reaches it."""
    found = dict.fromkeys(frontier, cost)
    missing = [c for c in wanted if c not in found]
    # The cells still open: walkable and not reached yet.
    open_ = bytearray(walkable)
    for cell in frontier:
        open_[cell] = 0
    while frontier:
        if wanted:
            missing = [c for c in missing if c not in found]
            if not missing:
                break
        cost += step
        following: list[int] = []
        reach = following.append
        for cell in frontier:
            for nb in neighbours[cell]:
                if open_[nb]:
                    open_[nb] = 0
                    found[nb] = cost
                    reach(nb)
        frontier = following
    return found


def changed_distances(
    neighbours: Sequence[tuple[int, ...]],
    walkable: Sequence[int],
    goals: Mapping[int, int],
    step: int,
    table: dict[int, int],
    cell: int,
) -> dict[int, int] | None:
    """:func:`distances_to` after ``cell`` alone changed in the ``walkable`` mask, from
    ``table``, its distances before, when the change is local: a cell no longer walkable
    whose removal leaves every other distance as it was, or a new walkable cell that only
    adds its own distance. ``None`` when the change reaches further (compute afresh).

    A cell's distance stands when a goal costs that much there or a walkable neighbour is
    one step closer (its *support*); each support leads down to a goal by strictly smaller
    distances, so only cells one step farther than the removed cell may lose theirs.
    """
    if not walkable[cell]:
        removed = table.get(cell)
        if removed is None:
            return table  # it was out of reach: no distance went through it
        farther = removed + step
        for nb in neighbours[cell]:
            if table.get(nb) != farther or goals.get(nb) == farther:
                continue
            if not any(o != cell and table.get(o) == removed for o in neighbours[nb]):
                return None  # its distances went through the cell
        updated = dict(table)
        del updated[cell]
        return updated
    known = [table[nb] + step for nb in neighbours[cell] if nb in table]
    if cell in goals:
        known.append(goals[cell])
    if not known:
        # Out of reach, and so is every walkable cell next to it (none has a distance).
        return table
    value = min(known)
    for nb in neighbours[cell]:
        if (walkable[nb] and table.get(nb, -1) == -1) or table.get(nb, 0) > value + step:
            return None  # it brings cells into reach, or closer
    updated = dict(table)
    updated[cell] = value
    return updated


def walk(
    neighbours: Sequence[tuple[int, ...]],
    walkable: Sequence[int],
    start: int,
    targets: Iterable[int],
    blocked: Collection[int] = frozenset(),
) -> list[int] | None:
    """A shortest walk over the ``walkable`` mask (1 where a robot may stand, else 0) minus
    ``blocked`` from ``start`` to any target (BFS), ignoring time; ``None`` when there is
    none."""
    goal = set(targets)
    if start in goal:
        return [start]
    # One mask of the cells still open: walkable, not blocked, not reached yet; 2 marks a
    # target.
    open_ = bytearray(walkable)
    for cell in blocked:
        open_[cell] = 0
    for cell in goal:
        if open_[cell]:
            open_[cell] = 2
    open_[start] = 0
    parent: dict[int, int] = {}
    frontier = [start]
    while frontier:
        following: list[int] = []
        reach = following.append
        for cell in frontier:
            for nb in neighbours[cell]:
                mark = open_[nb]
                if mark:
                    open_[nb] = 0
                    parent[nb] = cell
                    if mark == 2:
                        route = [nb]
                        while route[-1] != start:
                            route.append(parent[route[-1]])
                        return route[::-1]
                    reach(nb)
        frontier = following
    return None


def spread(
    neighbours: Sequence[tuple[int, ...]],
    walkable: Sequence[int],
    start: int,
    blocked: Collection[int] = frozenset(),
) -> dict[int, int]:
    """Every cell :func:`walk` from ``start`` can reach, in the order it reaches them, with
    the cell it reaches each from (``start``'s own: -1): the walk to any targets is the
    way back from the first of them (:func:`walk_back`)."""
    open_ = bytearray(walkable)
    for cell in blocked:
        open_[cell] = 0
    open_[start] = 0
    parent = {start: -1}
    frontier = [start]
    while frontier:
        following: list[int] = []
        reach = following.append
        for cell in frontier:
            for nb in neighbours[cell]:
                if open_[nb]:
                    open_[nb] = 0
                    parent[nb] = cell
                    reach(nb)
        frontier = following
    return parent


def walk_back(
    parent: dict[int, int], order: dict[int, int], start: int, targets: Iterable[int]
) -> list[int] | None:
    """:func:`walk` from ``start`` to ``targets``, from its :func:`spread` (``parent``, and
    ``order``: each cell's place in it): the search reaches the cells in the same order and
    stops at the first target it reaches."""
    goal = set(targets)
    if start in goal:
        return [start]
    reached = [cell for cell in goal if cell in order]
    if not reached:
        return None
    route = [min(reached, key=order.__getitem__)]
    while route[-1] != start:
        route.append(parent[route[-1]])
    return route[::-1]


def connects(
    neighbours: Sequence[tuple[int, ...]],
    walkable: Sequence[int],
    start: int,
    targets: Iterable[int],
    blocked: Collection[int] = frozenset(),
) -> bool:
    """Whether :func:`walk` finds a walk (the same question, answered by searching from both
    ends, the smaller side first: a robot cut off from its goals by a robot standing on
    the way mostly has few cells on one side)."""
    goal = set(targets)
    if start in goal:
        return True
    open_ = bytearray(walkable)
    for cell in blocked:
        open_[cell] = 0
    open_[start] = 0
    # Cells reached from the start side (1) and from the targets side (2), and each side's
    # last level.
    side = bytearray(len(open_))
    side[start] = 1
    levels = [[], [start], [cell for cell in goal if open_[cell]]]
    for cell in levels[2]:
        side[cell] = 2
    while levels[1] and levels[2]:
        mine = 1 if len(levels[1]) <= len(levels[2]) else 2
        other = 3 - mine
        following: list[int] = []
        for cell in levels[mine]:
            for nb in neighbours[cell]:
                seen = side[nb]
                if seen == other:
                    return True
                if not seen and open_[nb]:
                    side[nb] = mine
                    following.append(nb)
        levels[mine] = following
    return False


def descends(
    neighbours: Sequence[tuple[int, ...]],
    table: Mapping[int, int],
    goals: Mapping[int, int],
    start: int,
    step: int,
    blocked: Collection[int] = frozenset(),
) -> bool:
    """Whether the walk from ``start`` down ``table`` (:func:`distances_to` ``goals``), to
    the first neighbour one ``step`` closer each move, reaches a goal and avoids ``blocked``:
    proof that :func:`walk` finds a walk there (``False`` proves nothing)."""
    # Each cell's distance is its goal's cost there or one step more than a neighbour's, so
    # going down always ends on a goal.
    cell = start
    while True:
        value = table[cell]
        if goals.get(cell) == value:
            return True
        closer = value - step
        for nb in neighbours[cell]:
            if table.get(nb) == closer and nb not in blocked:
                cell = nb
                break
        else:
            return False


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
    if move_ticks == 1:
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
