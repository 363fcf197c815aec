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
from tilebots.planner.configuration import Configuration, cells_of
from tilebots.planner.move import Move
from tilebots.planner.workspace import Workspace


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
    """The leaf closest to ``dropoff`` whose removal leaves ``dropoff`` touching ``S - {P}``."""
    workspace = config.workspace
    row = workspace.geodesic_row(dropoff)
    touching = [nb for nb in workspace.neighbours[dropoff] if nb in config]
    best, best_distance = None, None
    for leaf in config.leaves():
        if touching == [leaf]:
            continue  # rule 3: the drop would touch only the carried tile
        distance = row[leaf]
        if best_distance is None or distance < best_distance:
            best, best_distance = leaf, distance
    return best


@dataclass(frozen=True)
class _Grown:
    """``M`` and ``N`` of the configuration a GLC move leads to (toward ``target``), worked
    out from the previous step's: the walk asks for its next move right away."""

    after: int
    target: int
    component: frozenset[int]
    candidates: frozenset[int]


# A GLC step with overlap: (S, G, the move, M, N).
_Step = tuple[Configuration, Configuration, Move, frozenset[int], frozenset[int]]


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
        self._last: _Step | None = None

    def step(self, current: Configuration, target: Configuration) -> Move | None:
        if current.bits == target.bits or len(current) < 2:
            return None
        overlap = current.bits & target.bits
        if not overlap:
            return self._approach(current, target)
        return self._grow(current, target, overlap)

    def _approach(self, current: Configuration, target: Configuration) -> Move | None:
        workspace = current.workspace
        # {S_e, G_e}: the closest pair between S and G
        _, goal_end, _ = workspace.closest_pair(current.cells, target.cells)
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
        else:
            # M, and N: the cells of G - M adjacent to M (never in S: such a tile would
            # belong to M)
            grown = frozenset(largest_component_cells(current, overlap))
            candidates = frozenset(_around(workspace, grown, target.bits) - grown)
        # L: the leaves of S outside M. The closest pair (leaf, candidate) is the pair of the
        # tile outside M closest to N that is a leaf: tiles are tried in the order of their
        # distance to N (the smaller cell first), each asked whether it is a leaf, so the
        # leaves of the whole structure are never computed.
        outside = [c for c in current.cells if c not in grown]
        if not candidates or not outside:
            return None
        ordered = sorted(candidates)
        # the distances among them where known, else one search from N and one row
        block = workspace.known_block(outside, ordered)
        if block is None:
            nearest = workspace.nearest_distances(outside, ordered)
        else:
            nearest = block.min(axis=1)
        order = np.argsort(nearest, kind="stable").tolist()
        found = current.first_leaf(np.asarray(outside)[order].tolist())
        if found is None:
            return None
        if block is None:
            row = workspace.geodesic_row(found)[ordered]
        else:
            row = block[outside.index(found)]
        move = Move(found, ordered[int(np.argmin(row))])
        self._last = (current, target, move, grown, candidates)
        return move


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
) -> _Grown:
    """``M`` and ``N`` after ``move`` (a leaf outside ``M`` dropped on ``N``). The dropoff
    joins ``M`` with the components of ``S & G`` it touches; every other component only
    lost tiles, so the joined one is the largest, and nothing else is."""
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
    return _Grown(after, target.bits, component, frozenset(around))
