"""The goal for the survivors of a lost robot (docs/executor.md, "A lost robot's work taken
over"): the plan's goal where the cells the lost robot holds are goal cells, else the goal
with as many of its cells left empty as the lost robot holds outside it, so that the tiles it
stands on count among the goal's ``n``.

The survivors' problem has the held cells as obstacles (nobody walks there, their tiles are
never picked), so what they build must be one piece without them: the goal they are given
(the goal less the held cells and the cells left empty) is connected, and the held cells touch
it, so the tiles at the end are one piece with them too. Where the held cells part the goal,
the survivors build its largest piece (the others' cells are left empty), grown where it is
too small by the tiles that touch it, then by the nearest free cells. The cells left
empty beyond that are chosen one after the other: leaves of what is left, first those no tile
covers yet (a move fewer), then the nearest to a held cell (the lost robot's tile stands in
for the tile that would have gone there), then the first in row order. A goal that touches
no held cell gets the shortest bridge of free cells to them, never left empty.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Collection

from tilebots.planner.configuration import cells_of, is_connected_bits
from tilebots.planner.workspace import Workspace


def survivors_goal(
    workspace: Workspace, goal: int, held: Collection[int], tiles: int
) -> tuple[int, tuple[int, ...]] | None:
    """The survivors' goal (a mask over ``workspace``, the held cells not in it) and the goal
    cells left empty, or ``None`` where no such goal exists; ``tiles`` are the tiles now."""
    held_mask = 0
    for cell in held:
        held_mask |= 1 << cell
    size = len(cells_of(goal)) - len(held)  # the tiles the survivors have
    kept = goal & ~held_mask
    dropped: list[int] = []
    # Where the held cells part the goal, the survivors build the largest piece of it.
    pieces = _pieces(workspace, kept)
    if len(pieces) > 1:
        largest = max(pieces, key=lambda p: (len(cells_of(p)), -(p & -p)))
        dropped += cells_of(kept & ~largest)
        kept = largest
    if len(cells_of(kept)) < size:
        kept = _grown(workspace, kept, size, tiles & ~held_mask, held_mask)
        if kept is None:
            return None
    # A goal that does not touch the held cells gets a bridge to them, the shortest.
    bridge = 0 if _joined(workspace, kept, held_mask) else _bridge(workspace, kept, held_mask)
    kept |= bridge
    for _ in range(len(cells_of(kept)) - size):
        choice = _leaf_to_drop(workspace, kept, held, held_mask, tiles, bridge)
        if choice is None:
            return None
        kept &= ~(1 << choice)
        dropped.append(choice)
    if not _joined(workspace, kept, held_mask):
        return None
    return kept, tuple(dropped)


def _leaf_to_drop(
    workspace: Workspace,
    kept: int,
    held: Collection[int],
    held_mask: int,
    tiles: int,
    bridge: int,
) -> int | None:
    width = workspace.width

    def nearest(cell: int) -> int:
        return min(abs(cell // width - h // width) + abs(cell % width - h % width) for h in held)

    candidates = []
    for cell in cells_of(kept & ~bridge):
        rest = kept & ~(1 << cell)
        if rest and _joined(workspace, rest, held_mask):
            candidates.append((bool(tiles >> cell & 1), nearest(cell), cell))
    return min(candidates)[2] if candidates else None


def _bridge(workspace: Workspace, kept: int, held_mask: int) -> int:
    """The fewest free cells that join ``kept`` to the held cells (0 where none do)."""
    neighbours, free = workspace.neighbours, workspace.free
    came: dict[int, int] = {c: -1 for c in cells_of(kept)}
    frontier = deque(came)
    while frontier:
        here = frontier.popleft()
        if any(held_mask >> nb & 1 for nb in neighbours[here]):
            bridge = 0
            while came[here] >= 0:
                bridge |= 1 << here
                here = came[here]
            return bridge
        for nb in neighbours[here]:
            if nb not in came and free[nb] and not held_mask >> nb & 1:
                came[nb] = here
                frontier.append(nb)
    return 0


def _grown(workspace: Workspace, kept: int, size: int, tiles: int, held_mask: int) -> int | None:
    """``kept`` grown to ``size`` cells, one piece: first by the tiles that touch it (they
    may stay where they are), then by the free cells nearest to it."""
    neighbours, free = workspace.neighbours, workspace.free
    count = len(cells_of(kept))
    for allowed in (tiles, None):
        frontier = deque(cells_of(kept))
        seen = set(frontier)
        while frontier and count < size:
            for nb in neighbours[frontier.popleft()]:
                if nb in seen or held_mask >> nb & 1 or not free[nb]:
                    continue
                if allowed is not None and not allowed >> nb & 1:
                    continue
                seen.add(nb)
                kept |= 1 << nb
                count += 1
                frontier.append(nb)
                if count == size:
                    break
    return kept if count == size else None


def _pieces(workspace: Workspace, cells: int) -> list[int]:
    """The 4-connected pieces of ``cells``, as masks, in order of their first cell."""
    neighbours = workspace.neighbours
    left = set(cells_of(cells))
    pieces = []
    for root in cells_of(cells):
        if root not in left:
            continue
        left.discard(root)
        piece, stack = 1 << root, [root]
        while stack:
            for nb in neighbours[stack.pop()]:
                if nb in left:
                    left.discard(nb)
                    piece |= 1 << nb
                    stack.append(nb)
        pieces.append(piece)
    return pieces


def _joined(workspace: Workspace, kept: int, held_mask: int) -> bool:
    """``kept`` is one piece, and with the held cells too."""
    if not kept or not is_connected_bits(workspace, kept, cells_of(kept)):
        return False
    both = kept | held_mask
    return is_connected_bits(workspace, both, cells_of(both))
