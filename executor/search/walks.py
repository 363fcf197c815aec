"""Walks and distance tables over the walkable tiles, ignoring time: breadth-first searches
on the tiles a robot may stand on (a byte mask over the workspace's flat cells), their
distance tables kept up to date after one cell changes, and the cheap can-it-be-reached
answers the scheduler asks most (paths.py plans in space-time on top of these).

Every step costs the same, so the searches go level by level rather than with a heap.

Where the optional extension is built, the names ``distances_to``, ``changed_distances``,
``walk``, ``spread`` and ``connects`` are its compiled versions (executor/search/c/walks.c),
with the same results; the Python ones here stay as the reference (:data:`REFERENCE`) and
fallback.
"""

from __future__ import annotations

import heapq
from collections.abc import Collection, Iterable, Mapping, Sequence

from tilebots.executor.search.compiled import compiled_searches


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


REFERENCE = {f.__name__: f for f in (distances_to, changed_distances, walk, spread, connects)}
"""The Python versions of the searches that executor/search/c/walks.c compiles: the reference its
versions are tested against (the same results, dict order included)."""

_compiled = compiled_searches()
COMPILED = _compiled is not None
"""Whether the compiled searches serve (:func:`compiled_searches`)."""
if _compiled is not None:
    distances_to = _compiled.distances_to
    changed_distances = _compiled.changed_distances
    walk = _compiled.walk
    spread = _compiled.spread
    connects = _compiled.connects
