"""The tiles stay connected: the tick rule "the tiles on the ground are one piece after the
tick's picks and at its end" (docs/formats.md, "Schedule"), and the local tests that settle it
without a search of all the tiles.

:func:`picks_keep_connected` and :func:`places_keep_connected` are the one statement of the
rule; the tick rules (rules.py) and the pick rules (pick_rules.py) call them. They ask a
:class:`Ground`, which holds a set of tiles in one form:

- :class:`CellGround`: a set of ``(row, col)`` cells (the tick rules);
- :class:`MaskGround`: a bit mask over a workspace's flat cells, searched tile by tile (the
  pick rules, on workspaces of any size).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable
from typing import Protocol, TypeVar

from tilebots.maps.tilemap import Cell
from tilebots.planner.configuration import RING, RING_JOINED, cells_of, is_connected_bits
from tilebots.planner.workspace import Workspace

Tiles = TypeVar("Tiles")
"""A set of tiles in one ground's form."""

Place = TypeVar("Place")
"""One cell in the same ground's form."""


class Ground(Protocol[Tiles, Place]):
    """The questions the rule asks of a set of tiles."""

    def connected(self, tiles: Tiles) -> bool:
        """Whether ``tiles`` are one 4-connected piece (no tiles count as one)."""
        ...

    def ring_joined(self, tiles: Tiles, cell: Place) -> bool:
        """Whether the tiles of ``tiles`` among the eight cells round ``cell`` join its edge
        neighbours round the ring (:data:`RING_JOINED`): then taking the tile at ``cell``
        from one piece leaves one piece."""
        ...

    def touches(self, tiles: Tiles, cell: Place) -> bool:
        """Whether ``cell`` is edge-adjacent to a tile of ``tiles``."""
        ...


def picks_keep_connected(
    ground: Ground[Tiles, Place], after: Tiles, picked: Collection[Place], connected: bool
) -> bool:
    """Whether the tiles ``after`` a tick's picks (of the tiles ``picked``) are one piece.
    ``connected``: the tiles before the picks are known to be; then one pick is often settled
    by a look round it (:meth:`Ground.ring_joined`), and otherwise the tiles are searched."""
    if connected and len(picked) == 1:
        (cell,) = picked
        if ground.ring_joined(after, cell):
            return True
    return ground.connected(after)


def places_keep_connected(
    ground: Ground[Tiles, Place],
    after_picks: Tiles,
    after: Tiles,
    placed: Iterable[Place],
    connected: bool,
) -> bool:
    """Whether the tiles ``after`` a tick (those ``after_picks`` and the tiles ``placed``) are
    one piece. ``connected``: the tiles after the picks are known to be; then tiles placed
    each next to them keep them so, and otherwise the tiles are searched."""
    if connected:
        for cell in placed:
            if not ground.touches(after_picks, cell):
                break
        else:
            return True
    return ground.connected(after)


class CellGround:
    """Tiles as a set of ``(row, col)`` cells."""

    @staticmethod
    def connected(tiles: frozenset[Cell]) -> bool:
        if not tiles:
            return True
        start = next(iter(tiles))
        seen = {start}
        stack = [start]
        while stack:
            r, c = stack.pop()
            for nb in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
                if nb in tiles and nb not in seen:
                    seen.add(nb)
                    stack.append(nb)
        return len(seen) == len(tiles)

    @staticmethod
    def ring_joined(tiles: frozenset[Cell], cell: Cell) -> bool:
        r, c = cell
        # No cell outside the map is a tile, so the ring needs no bounds.
        pattern = sum(1 << k for k, (dr, dc) in enumerate(RING) if (r + dr, c + dc) in tiles)
        return RING_JOINED[pattern]

    @staticmethod
    def touches(tiles: frozenset[Cell], cell: Cell) -> bool:
        r, c = cell
        return any(nb in tiles for nb in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)))


class MaskGround:
    """Tiles as a bit mask over the flat cells of ``workspace``, searched tile by tile (a
    search's cost grows with the tiles, not with the map)."""

    def __init__(self, workspace: Workspace) -> None:
        self.workspace = workspace
        self.neighbours = workspace.neighbours

    def connected(self, tiles: int) -> bool:
        return is_connected_bits(self.workspace, tiles, cells_of(tiles))

    def ring_joined(self, tiles: int, cell: int) -> bool:
        height, width = self.workspace.height, self.workspace.width
        row, col = divmod(cell, width)
        pattern = 0
        for k, (dr, dc) in enumerate(RING):
            # Flat indices wrap round at the map's edges: a ring cell off the map is no tile.
            inside = 0 <= row + dr < height and 0 <= col + dc < width
            if inside and tiles >> (cell + dr * width + dc) & 1:
                pattern |= 1 << k
        return RING_JOINED[pattern]

    def touches(self, tiles: int, cell: int) -> bool:
        # The workspace's neighbours leave obstacles out, and no tile lies on one.
        return any(tiles >> nb & 1 for nb in self.neighbours[cell])
