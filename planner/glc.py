"""GLC, "Grow Largest Component" (paper Algorithm 1), as a local planner.

Without overlap it closes the gap between ``S`` and ``G``; with overlap it grows ``M``, the
largest connected component of ``S & G``, by moving a leaf of ``S`` outside ``M`` onto a goal
cell next to ``M``. All distances in its choices are geodesic (free-space BFS).

Ties, deterministic: among equal distances the smaller flat cell index (row-major order) wins,
sources before targets; among equally large components of ``S & G`` the one holding the
smallest cell.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from tilebots.planner.configuration import SMALL_STRUCTURE, Configuration, cells_of
from tilebots.planner.move import Move
from tilebots.planner.workspace import Workspace

UNREACHED = np.iinfo(np.int32).max
"""The distance to an empty set of cells."""


def components_of(config: Configuration, bits: int) -> list[list[int]]:
    """The 4-connected components of the cells of ``bits``, as cell lists, in the order of
    their smallest cells. Walked over a set (a bit test on a big int costs a pass over it)."""
    neighbours = config.workspace.neighbours
    unseen = set(cells_of(bits))
    found = []
    for seed in sorted(unseen):
        if seed not in unseen:
            continue
        unseen.discard(seed)
        component = [seed]
        stack = [seed]
        while stack:
            for nb in neighbours[stack.pop()]:
                if nb in unseen:
                    unseen.discard(nb)
                    component.append(nb)
                    stack.append(nb)
        found.append(component)
    return found


def largest_component_cells(config: Configuration, bits: int) -> list[int]:
    """The cells of the largest component of ``bits``; the first found (smallest cell) wins
    a tie (``max`` keeps the first of equally large ones)."""
    return max(components_of(config, bits), key=len, default=[])


def closest_valid_leaf(config: Configuration, dropoff: int) -> int | None:
    """The leaf closest to ``dropoff`` whose removal leaves ``dropoff`` touching ``S - {P}``
    (the smaller cell among equally close ones). The tiles are asked in the order of their
    distance, each alone (:meth:`Configuration.first_leaf`): on a large structure the leaves
    of all its tiles take a pass over it per step."""
    workspace = config.workspace
    row = workspace.geodesic_row(dropoff)
    touching = [nb for nb in workspace.neighbours[dropoff] if nb in config]
    # Rule 3: a drop that would touch only the carried tile.
    barred = touching[0] if len(touching) == 1 else None
    if len(config) <= SMALL_STRUCTURE:
        # A small structure's leaves are told fast all at once (configuration.py).
        leaves = [leaf for leaf in config.leaves() if leaf != barred]
        return min(leaves, key=lambda leaf: (row[leaf], leaf), default=None)
    cells = np.asarray([c for c in config.cells if c != barred], dtype=np.intp)
    order = np.argsort(row[cells], kind="stable")
    return config.first_leaf(cells[order].tolist())


@dataclass(frozen=True)
class _Grown:
    """``M`` and ``N`` of the configuration a GLC move leads to (toward ``target``), worked
    out from the previous step's: the walk asks for its next move right away. ``outside``
    holds the tiles outside ``M`` (ascending) and ``reach`` their geodesic distances to the
    nearest cell of ``N``, updated from the previous step's by the few cells that joined or
    left ``N`` (a 4,000-tile structure has thousands of tiles and hundreds of candidates)."""

    after: int
    target: int
    component: frozenset[int]
    candidates: frozenset[int]
    outside: np.ndarray
    reach: np.ndarray


class GrowLargestComponent:
    """GLC as a local planner: ``step(S, G)`` returns the next move ``(P, D)``.

    It remembers its last move with ``M`` and ``N``, so a walk's next step extends them by
    the dropoff instead of finding the components of ``S & G`` again; any other question is
    answered from scratch, with the same result."""

    name = "glc"

    def __init__(self) -> None:
        # The last move and what led to it; its M and N are worked out only when the next
        # step asks about the configuration it leads to (a walk does; RRT*'s extensions of
        # one dropoff never do).
        self._last: tuple | None = None

    def step(self, current: Configuration, target: Configuration) -> Move | None:
        if current.bits == target.bits or len(current) < 2:
            return None
        overlap = current.bits & target.bits
        if not overlap:
            return self._approach(current, target)
        return self._grow(current, target, overlap)

    def _approach(self, current: Configuration, target: Configuration) -> Move | None:
        workspace = current.workspace
        # {S_e, G_e}: the closest pair between S and G (the first tile nearest to G, then
        # the first goal cell nearest to it), from one search from all of G
        tiles = np.asarray(current.cells, dtype=np.intp)
        tile_end = int(tiles[np.argmin(workspace.geodesic_from_set(target.cells)[tiles])])
        goal_end = target.cells[int(np.argmin(workspace.geodesic_block((tile_end,), target.cells)))]
        # D: the free neighbour of S closest to G_e
        boundary = current.boundary()
        if not boundary:
            return None
        row = workspace.geodesic_row(goal_end)
        order = sorted(boundary, key=lambda c: (row[c], c))
        for dropoff in order:
            pickup = closest_valid_leaf(current, dropoff)
            if pickup is not None:
                return Move(pickup, dropoff)
        return None

    def _grow(self, current: Configuration, target: Configuration, overlap: int) -> Move | None:
        workspace = current.workspace
        last, self._last = self._last, None
        known = None
        if last is not None and last[1].bits == target.bits:
            before, move = last[0], last[2]
            if (before.bits & ~(1 << move.pickup)) | (1 << move.dropoff) == current.bits:
                known = _follow(*last)
        if known is not None:
            grown, candidates = known.component, known.candidates
            outside, reach = known.outside, known.reach
        else:
            # M, and N: the cells of G - M adjacent to M (never in S: such a tile would
            # belong to M)
            grown = frozenset(largest_component_cells(current, overlap))
            candidates = frozenset(_around(workspace, grown, target.bits) - grown)
            outside = np.array([c for c in current.cells if c not in grown], dtype=np.intp)
            reach = _nearest(workspace, outside, candidates)
        # L: the leaves of S outside M. The closest pair (leaf, candidate) is the pair of the
        # tile outside M closest to N that is a leaf: tiles are tried in the order of their
        # distance to N (the smaller cell first), each asked whether it is a leaf, so the
        # leaves of the whole structure are never computed.
        if not candidates or not len(outside):
            return None
        order = np.argsort(reach, kind="stable")
        found = current.first_leaf(outside[order].tolist())
        if found is None:
            return None
        ordered = sorted(candidates)
        row = workspace.geodesic_block((found,), tuple(ordered))[0]
        move = Move(found, ordered[int(np.argmin(row))])
        self._last = (current, target, move, grown, candidates, outside, reach)
        return move


def _nearest(workspace: Workspace, tiles: np.ndarray, candidates: Iterable[int]) -> np.ndarray:
    """The geodesic distance of each of ``tiles`` to the nearest of ``candidates``."""
    cells = tuple(sorted(candidates))
    if not len(tiles) or not cells:
        return np.full(len(tiles), UNREACHED, dtype=np.int32)
    return workspace.geodesic_block(tuple(tiles.tolist()), cells).min(axis=1)


def _around(workspace: Workspace, cells: Iterable[int], goal_bits: int) -> set[int]:
    """The goal cells edge-adjacent to ``cells``."""
    neighbours = workspace.neighbours
    goal = goal_bits.to_bytes((workspace.size + 7) // 8, "little")
    return {nb for cell in cells for nb in neighbours[cell] if goal[nb >> 3] >> (nb & 7) & 1}


def _follow(
    current: Configuration,
    target: Configuration,
    move: Move,
    grown: frozenset[int],
    candidates: frozenset[int],
    outside: np.ndarray,
    reach: np.ndarray,
) -> _Grown:
    """``M``, ``N`` and the tiles outside ``M`` with their distances to ``N`` after ``move``
    (a leaf outside ``M`` dropped on ``N``). The dropoff joins ``M`` with the components of
    ``S & G`` it touches; every other component only lost tiles, so the joined one is the
    largest, and nothing else is. The tiles outside ``M`` lose the pickup and the joined
    ones; ``N`` loses the dropoff (its other cells are not tiles, so none joined) and gains
    the goal cells around the joined ones."""
    workspace = current.workspace
    after = (current.bits & ~(1 << move.pickup)) | (1 << move.dropoff)
    both = (after & target.bits).to_bytes((workspace.size + 7) // 8, "little")
    neighbours = workspace.neighbours
    added = [move.dropoff]
    seen = set(grown)
    seen.add(move.dropoff)
    stack = [move.dropoff]
    while stack:
        for nb in neighbours[stack.pop()]:
            if nb not in seen and both[nb >> 3] >> (nb & 7) & 1:
                seen.add(nb)
                added.append(nb)
                stack.append(nb)
    component = frozenset(seen)
    around = (candidates | _around(workspace, added, target.bits)) - component
    keep = ~np.isin(outside, [move.pickup, *added])
    outside, reach = outside[keep], reach[keep]
    # Gaining cells can only lower a tile's distance to N; losing the dropoff can raise it
    # only where the dropoff was nearest and no new cell is as near: those are recomputed.
    fresh = sorted(around - candidates)
    columns = workspace.geodesic_block(tuple(outside.tolist()), (move.dropoff, *fresh))
    lowered = columns[:, 1:].min(axis=1) if fresh else np.full_like(reach, UNREACHED)
    again = (columns[:, 0] == reach) & (lowered > reach)
    reach = np.minimum(reach, lowered)
    if again.any():
        reach[again] = _nearest(workspace, outside[again], around)
    return _Grown(after, target.bits, component, frozenset(around), outside, reach)
