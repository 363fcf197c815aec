"""The goal for the survivors of a lost robot (docs/executor.md, "A lost robot's work taken
over"): the plan's goal where the cells the lost robot holds are goal cells, else the goal
with as many of its cells left empty as the lost robot holds outside it, so that the tiles it
stands on count among the goal's ``n``.

The survivors' problem has the held cells as obstacles (nobody walks there, their tiles are
never picked), so what they build must be one piece without them: the goal they are given
(the goal less the held cells and the cells left empty) is connected, and the held cells touch
it, so the tiles at the end are one piece with them too. The cells left empty are chosen one
after the other: leaves of what is left, first those no tile covers yet (a move fewer), then
the nearest to a held cell (the lost robot's tile stands in for the tile that would have gone
there), then the first in row order.
"""

from __future__ import annotations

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
    kept = goal & ~held_mask
    dropped: list[int] = []
    for _ in range(len(held) - len(cells_of(goal & held_mask))):
        choice = _leaf_to_drop(workspace, kept, held, held_mask, tiles)
        if choice is None:
            return None
        kept &= ~(1 << choice)
        dropped.append(choice)
    if not _joined(workspace, kept, held_mask):
        return None
    return kept, tuple(dropped)


def _leaf_to_drop(
    workspace: Workspace, kept: int, held: Collection[int], held_mask: int, tiles: int
) -> int | None:
    width = workspace.width

    def nearest(cell: int) -> int:
        return min(abs(cell // width - h // width) + abs(cell % width - h % width) for h in held)

    candidates = []
    for cell in cells_of(kept):
        rest = kept & ~(1 << cell)
        if rest and _joined(workspace, rest, held_mask):
            candidates.append((bool(tiles >> cell & 1), nearest(cell), cell))
    return min(candidates)[2] if candidates else None


def _joined(workspace: Workspace, kept: int, held_mask: int) -> bool:
    """``kept`` is one piece, and with the held cells too."""
    if not kept or not is_connected_bits(workspace, kept, cells_of(kept)):
        return False
    both = kept | held_mask
    return is_connected_bits(workspace, both, cells_of(both))
