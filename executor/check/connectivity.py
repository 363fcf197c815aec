"""The tiles stay connected: the tick rule "the tiles on the ground are one piece after the
tick's picks and at its end" (docs/formats.md, "Schedule"), and the local tests that settle it
without a search of all the tiles.

:func:`picks_keep_connected` and :func:`places_keep_connected` are the one statement of the
rule; the tick rules (rules.py), the pick rules (pick_rules.py) and the joint search
(joint/search.py) call them. They ask a :class:`GroundForm`, which holds a set of tiles in one
form. The look round one cell is :data:`RING_JOINED` of planner/configuration.py, read off
a mask in a few shifts (:data:`WINDOW_JOINED`):

- :class:`CellGround`: a set of ``(row, col)`` cells (the tick rules);
- :class:`MaskGround`: a bit mask over a workspace's flat cells, searched tile by tile (the
  pick rules, on workspaces of any size);
- :class:`FloodGround`: the same masks, searched by shifting the whole mask at once (the joint
  search, whose tiles are few).
"""

from __future__ import annotations

from collections.abc import Set
from typing import Protocol, TypeVar

import numpy as np
from scipy.ndimage import label
from tilebots.maps.tilemap import Cell
from tilebots.planner.configuration import RING, RING_JOINED, cells_of, is_connected_bits
from tilebots.planner.workspace import Workspace

Tiles = TypeVar("Tiles")
"""A set of cells in one ground's form."""

Place = TypeVar("Place")
"""One cell in the same ground's form."""


class GroundForm(Protocol[Tiles, Place]):
    """The questions the rule asks of sets of cells."""

    def connected(self, tiles: Tiles) -> bool:
        """Whether ``tiles`` are one 4-connected piece (no tiles count as one)."""
        ...

    def single(self, cells: Tiles) -> Place | None:
        """The one cell of ``cells``; ``None`` when they are more or none."""
        ...

    def ring_joined(self, tiles: Tiles, cell: Place) -> bool:
        """Whether the tiles of ``tiles`` among the eight cells round ``cell`` join its edge
        neighbours round the ring (:data:`RING_JOINED`): then taking the tile at ``cell``
        from one piece leaves one piece."""
        ...

    def touching(self, tiles: Tiles, cells: Tiles) -> bool:
        """Whether every cell of ``cells`` is edge-adjacent to a tile of ``tiles``."""
        ...


def picks_keep_connected(
    ground: GroundForm[Tiles, Place], after: Tiles, picked: Tiles, connected: bool
) -> bool:
    """Whether the tiles ``after`` a tick's picks (of the tiles ``picked``) are one piece.
    ``connected``: the tiles before the picks are known to be; then one pick is often settled
    by a look round it (:meth:`GroundForm.ring_joined`), and otherwise the tiles are searched."""
    if connected:
        cell = ground.single(picked)
        if cell is not None and ground.ring_joined(after, cell):
            return True
    return ground.connected(after)


def places_keep_connected(
    ground: GroundForm[Tiles, Place],
    after_picks: Tiles,
    after: Tiles,
    placed: Tiles,
    connected: bool,
) -> bool:
    """Whether the tiles ``after`` a tick (those ``after_picks`` and the tiles ``placed``) are
    one piece. ``connected``: the tiles after the picks are known to be; then tiles placed
    each next to them keep them so, and otherwise the tiles are searched."""
    if connected and ground.touching(after_picks, placed):
        return True
    return ground.connected(after)


LABELLED_FROM = 256
"""Tiles from which :meth:`CellGround.connected` labels a grid of them (scipy's C labelling
over their bounding box) instead of walking them cell by cell: 3x faster at 4,000 tiles,
where a tick whose pick the look round it does not settle searches them all."""


class CellGround:
    """Sets of ``(row, col)`` cells."""

    @staticmethod
    def connected(tiles: Set[Cell]) -> bool:
        if not tiles:
            return True
        if len(tiles) >= LABELLED_FROM:
            at = np.array(list(tiles), dtype=np.intp)
            at -= at.min(axis=0)
            grid = np.zeros(at.max(axis=0) + 1, dtype=bool)
            grid[at[:, 0], at[:, 1]] = True
            return label(grid)[1] == 1  # 4-connected pieces: the default structure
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
    def single(cells: Set[Cell]) -> Cell | None:
        if len(cells) != 1:
            return None
        (cell,) = cells
        return cell

    @staticmethod
    def ring_joined(tiles: Set[Cell], cell: Cell) -> bool:
        r, c = cell
        # No cell outside the map is a tile, so the ring needs no bounds.
        pattern = sum(1 << k for k, (dr, dc) in enumerate(RING) if (r + dr, c + dc) in tiles)
        return RING_JOINED[pattern]

    @staticmethod
    def touching(tiles: Set[Cell], cells: Set[Cell]) -> bool:
        return all(
            (r - 1, c) in tiles or (r + 1, c) in tiles or (r, c - 1) in tiles or (r, c + 1) in tiles
            for r, c in cells
        )


WINDOW_JOINED = tuple(
    RING_JOINED[
        sum(1 << k for k, (dr, dc) in enumerate(RING) if window >> (3 * (dr + 1) + dc + 1) & 1)
    ]
    for window in range(512)
)
""":data:`RING_JOINED` for the 3x3 window round a cell as 9 bits, row by row from the north-west
(bit ``3 * (dr + 1) + dc + 1`` holds the cell at ``(dr, dc)`` from the centre): the ring read
off a mask in a few shifts instead of eight bit tests."""

WEST, EAST = 0b001_001_001, 0b100_100_100
"""The window's west and east columns."""


class MaskGround:
    """Sets of cells as bit masks over the flat cells of ``workspace``, searched tile by tile
    (a search's cost grows with the tiles, not with the map)."""

    def __init__(self, workspace: Workspace) -> None:
        self.workspace = workspace
        self.neighbours = workspace.neighbours
        self.width = workspace.width
        self.two_rows = 2 * workspace.width
        self.three_rows = (1 << (2 * workspace.width + 3)) - 1
        self.not_first, self.not_last = workspace.column_masks

    def connected(self, tiles: int) -> bool:
        return is_connected_bits(self.workspace, tiles, cells_of(tiles))

    @staticmethod
    def single(cells: int) -> int | None:
        return cells.bit_length() - 1 if cells and not cells & (cells - 1) else None

    def ring_joined(self, tiles: int, cell: int) -> bool:
        width = self.width
        corner = cell - width - 1  # the window's north-west cell
        # Three rows of the mask from that corner on, cut out in one shift (no cells above
        # the map: zeros come in), then each row's three cells round the cell's column.
        rows = (tiles >> corner if corner >= 0 else tiles << -corner) & self.three_rows
        window = (rows & 7) | (rows >> width & 7) << 3 | (rows >> self.two_rows & 7) << 6
        # Flat indices wrap round at the map's sides: a window column off the map is no tile.
        column = cell % width
        if column == 0:
            window &= ~WEST
        if column == width - 1:
            window &= ~EAST
        return WINDOW_JOINED[window]

    def touching(self, tiles: int, cells: int) -> bool:
        # The cells a step from a tile, all at once; left and right steps must not wrap round
        # to another row.
        width = self.width
        beside = (
            ((tiles << 1) & self.not_first)
            | ((tiles >> 1) & self.not_last)
            | (tiles << width)
            | (tiles >> width)
        )
        return not cells & ~beside

    def touches(self, tiles: int, cell: int) -> bool:
        """Whether ``cell`` is edge-adjacent to a tile of ``tiles`` (:meth:`touching` for one
        cell, asked of its neighbours alone)."""
        # The workspace's neighbours leave obstacles out, and no tile lies on one.
        return any(tiles >> nb & 1 for nb in self.neighbours[cell])


class FloodGround(MaskGround):
    """Sets of cells as bit masks, as :class:`MaskGround`, searched by growing a mask from one
    tile a step in every direction at once: a few operations on the whole mask per step,
    quicker than a search tile by tile where the tiles are few."""

    def connected(self, tiles: int) -> bool:
        if not tiles:
            return True
        grown = tiles & -tiles
        width, not_first, not_last = self.width, self.not_first, self.not_last
        while True:
            # The step of touching(), inline: the flood is the joint search's hottest test.
            wider = (
                grown
                | ((grown << 1) & not_first)
                | ((grown >> 1) & not_last)
                | (grown << width)
                | (grown >> width)
            ) & tiles
            if wider == grown:
                return grown == tiles
            grown = wider
