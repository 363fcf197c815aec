"""The `TileMap` value type: a grid of free and obstacle cells with start and goal tiles."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

Cell = tuple[int, int]
"""A grid cell as ``(row, col)``, row 0 at the top."""

NEIGHBOUR_STEPS: tuple[Cell, ...] = ((-1, 0), (1, 0), (0, -1), (0, 1))


@dataclass(frozen=True)
class TileMap:
    """A workspace and a reconfiguration instance as read from a `.map` file.

    ``obstacles`` are blocked cells; every other cell inside ``height`` x ``width`` is free.
    ``start`` is ``S0`` and ``goal`` is ``G``, both as frozensets of cells.
    """

    name: str
    height: int
    width: int
    obstacles: frozenset[Cell]
    start: frozenset[Cell]
    goal: frozenset[Cell]
    comments: tuple[str, ...] = ()

    def inside(self, cell: Cell) -> bool:
        return 0 <= cell[0] < self.height and 0 <= cell[1] < self.width

    def is_free(self, cell: Cell) -> bool:
        return self.inside(cell) and cell not in self.obstacles

    @property
    def n(self) -> int:
        """The number of tiles."""
        return len(self.start)

    @property
    def free_cells(self) -> int:
        return self.height * self.width - len(self.obstacles)


def neighbours(cell: Cell) -> Iterable[Cell]:
    """The four edge neighbours of a cell (they may lie outside the grid)."""
    r, c = cell
    for dr, dc in NEIGHBOUR_STEPS:
        yield (r + dr, c + dc)


def components(cells: Iterable[Cell]) -> list[set[Cell]]:
    """The 4-connected components of a set of cells, largest first."""
    remaining = set(cells)
    found: list[set[Cell]] = []
    while remaining:
        seed = remaining.pop()
        component = {seed}
        stack = [seed]
        while stack:
            for nb in neighbours(stack.pop()):
                if nb in remaining:
                    remaining.discard(nb)
                    component.add(nb)
                    stack.append(nb)
        found.append(component)
    found.sort(key=len, reverse=True)
    return found
