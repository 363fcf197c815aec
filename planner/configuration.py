"""Configurations ``S``: immutable sets of tile cells, with connectivity, leaves and tile BFS.

A configuration is stored as a Python ``int`` bit mask over the workspace's flat cell indices
(fast hashing, equality, XOR and popcount) together with the sorted tuple of its cells. The
questions RRT* asks hundreds of thousands of times (is it connected, which tiles are leaves,
how far is a tile walk) run over the ``n`` tiles only, never over the whole grid.
"""

from __future__ import annotations

from bisect import bisect_left, insort
from collections import deque
from collections.abc import Iterable

import numpy as np
from tilebots.planner.workspace import COMPILED, Workspace

LARGE_WORKSPACE = 2500
"""Smallest workspace (in cells) handled as large: its tile walks go to the compiled search
(30x faster at 400x400, n = 4,000) and its boundary is gathered in a set, since each
operation on a big ``int`` of its cells is a pass over them. Below it the Python and bit
versions serve: the 30x30 maps of RRT*, whose speed is tuned and measured on those."""


def cells_of(bits: int) -> tuple[int, ...]:
    """The set bits of a mask, ascending."""
    if bits.bit_length() > 4096:
        # One pass over the bytes: peeling bits off a big int costs a pass per bit.
        raw = np.frombuffer(bits.to_bytes((bits.bit_length() + 7) // 8, "little"), np.uint8)
        return tuple(np.flatnonzero(np.unpackbits(raw, bitorder="little")).tolist())
    cells = []
    while bits:
        low = bits & -bits
        cells.append(low.bit_length() - 1)
        bits ^= low
    return tuple(cells)


def is_connected_bits(workspace: Workspace, bits: int, cells: tuple[int, ...]) -> bool:
    """Whether the tiles ``cells`` (mask ``bits``) are one 4-connected piece (empty counts)."""
    if len(cells) <= 1:
        return True
    neighbours = workspace.neighbours
    # Sets, not bit tests: on a large workspace every test of a bit of a big int costs a pass
    # over the whole int (a 200x200 map: 625 words per test).
    unseen = set(cells)
    unseen.discard(cells[0])
    stack = [cells[0]]
    while stack:
        for nb in neighbours[stack.pop()]:
            if nb in unseen:
                unseen.discard(nb)
                stack.append(nb)
    return not unseen


def articulation_points(workspace: Workspace, bits: int, cells: tuple[int, ...]) -> set[int]:
    """Tiles whose removal disconnects the (connected) tiles: iterative Hopcroft-Tarjan."""
    if len(cells) <= 2:
        return set()
    neighbours = workspace.neighbours
    tiles = set(cells)  # see is_connected_bits: no bit tests on a big int
    depth: dict[int, int] = {}
    low: dict[int, int] = {}
    cut: set[int] = set()
    root = cells[0]
    depth[root] = low[root] = 0
    root_children = 0
    # Stack frames: (cell, parent, iterator over tile neighbours).
    stack = [(root, -1, iter(neighbours[root]))]
    while stack:
        cell, parent, it = stack[-1]
        advanced = False
        for nb in it:
            if nb not in tiles:
                continue
            if nb not in depth:
                depth[nb] = low[nb] = depth[cell] + 1
                stack.append((nb, cell, iter(neighbours[nb])))
                advanced = True
                break
            if nb != parent and depth[nb] < low[cell]:
                low[cell] = depth[nb]
        if advanced:
            continue
        stack.pop()
        if parent == -1:
            continue
        if low[cell] < low[parent]:
            low[parent] = low[cell]
        if parent == root:
            root_children += 1
        elif low[cell] >= depth[parent]:
            cut.add(parent)
    if root_children > 1:
        cut.add(root)
    return cut


# The eight cells around a cell, clockwise from north: each is edge-adjacent to the next.
RING = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))


def ring_gaps(pattern: int) -> tuple[int, ...]:
    """For a ring whose tiles are the set bits of ``pattern`` (bit ``k``: ``RING[k]``), one
    ring position in each gap between the runs of tiles that hold an edge neighbour; ``()``
    when there is at most one such gap (the edge neighbours are joined round the ring).

    From an empty cell on, the ring splits into alternating runs of empty cells and of
    tiles. A run of tiles holding an edge neighbour parts two gaps; a run of a corner tile
    alone parts nothing (the empty cells on either side of it touch at a corner). The first
    empty cell after each parting run is one cell of each gap.
    """
    ring = [bool(pattern >> k & 1) for k in range(8)]
    if all(ring):
        return ()
    first = ring.index(False)
    runs: list[tuple[bool, list[int]]] = []
    for step in range(8):
        k = (first + step) % 8
        if runs and runs[-1][0] == ring[k]:
            runs[-1][1].append(k)
        else:
            runs.append((ring[k], [k]))
    gaps = tuple(
        runs[(i + 1) % len(runs)][1][0]
        for i, (tile, ks) in enumerate(runs)
        if tile and any(k % 2 == 0 for k in ks)
    )
    return gaps if len(gaps) > 1 else ()


RING_JOINED = tuple(not ring_gaps(p) for p in range(256))
"""For every ring pattern: whether its tiles join the centre's edge neighbours round the ring
(at most one gap), so that a connected structure stays connected without the centre."""


# ring_gaps of every pattern, as rows of 4 ring positions (-1: none); at most 4 gaps.
RING_GAPS = np.array([(ring_gaps(p) + (-1,) * 4)[:4] for p in range(256)], dtype=np.intp)
RING_ROWS = np.array([dr for dr, _ in RING], dtype=np.intp)
RING_COLS = np.array([dc for _, dc in RING], dtype=np.intp)


# Up to this many tiles a leaf is told by walking over the tiles (a few microseconds per tile
# asked); larger structures label the empty space once with numpy instead.
SMALL_STRUCTURE = 64


class LeafTest:
    """Whether tiles of one connected structure are leaves (``S - {P}`` connected), asked
    tile by tile: an answer costs a look at the tile's ring of eight cells, and at most once
    per structure a labelling of the empty space (:meth:`_gap_labels`), never a pass over
    every tile as :func:`articulation_points` makes.

    Consecutive ring cells are edge-adjacent, so the edge neighbours on one run of ring tiles
    are joined, and a single gap between such runs settles it (:func:`ring_gaps`).
    Otherwise the runs are cut apart exactly when the empty space (the cells without a tile,
    8-connected, the outside of the grid included) joins two of the gaps between them: a
    closed curve through ``P`` and empty cells then separates them, and tiles joined by
    edges cannot cross a curve of empty cells joined at corners (the planar duality of 4-
    and 8-connectivity).
    """

    # The labelling of the last structure asked about: a walk asks its move's rule 1 of the
    # structure the local planner has just asked about.
    _last: tuple[Workspace, int, tuple[int, int, np.ndarray]] | None = None

    def __init__(self, workspace: Workspace, bits: int) -> None:
        self.workspace = workspace
        self.bits = bits
        # Bytes, not bit tests: on a large workspace every test of a bit of a big int costs a
        # pass over the whole int.
        self.tiles = bits.to_bytes((workspace.size + 7) // 8, "little")
        self.small = bits.bit_count() <= SMALL_STRUCTURE
        self._labels: tuple[int, int, np.ndarray] | None = None

    def __call__(self, cell: int) -> bool:
        pattern = self._pattern(cell)
        if RING_JOINED[pattern]:
            return True
        if self.small:
            return self._walk_joins(cell)
        gaps = [int(k) for k in RING_GAPS[pattern] if k >= 0]
        row, col = divmod(cell, self.workspace.width)
        top, left, labels = self._gap_labels()
        found = {int(labels[row - top + RING[k][0], col - left + RING[k][1]]) for k in gaps}
        return len(found) == len(gaps)

    def _pattern(self, cell: int) -> int:
        """The ring of ``cell`` as a bit pattern (bit ``k``: a tile at ``RING[k]``)."""
        workspace, tiles = self.workspace, self.tiles
        height, width = workspace.height, workspace.width
        row, col = divmod(cell, width)
        pattern = 0
        for k, (dr, dc) in enumerate(RING):
            r, c = row + dr, col + dc
            index = r * width + c
            if 0 <= r < height and 0 <= c < width and tiles[index >> 3] >> (index & 7) & 1:
                pattern |= 1 << k
        return pattern

    def _walk_joins(self, cell: int) -> bool:
        """Whether the tiles beside ``cell`` are joined over the other tiles: a walk from one
        of them that stops once it has met them all (on a small structure a few dozen set
        operations, far cheaper than labelling the empty space with numpy)."""
        tiles, neighbours = self.tiles, self.workspace.neighbours
        beside = [nb for nb in neighbours[cell] if tiles[nb >> 3] >> (nb & 7) & 1]
        wanted = set(beside[1:])
        seen = {cell, beside[0]}
        stack = [beside[0]]
        while stack and wanted:
            for nb in neighbours[stack.pop()]:
                if nb not in seen and tiles[nb >> 3] >> (nb & 7) & 1:
                    seen.add(nb)
                    wanted.discard(nb)
                    stack.append(nb)
        return not wanted

    def first(self, cells: list[int]) -> int | None:
        """The first of the tiles ``cells`` that is a leaf (``None``: none is): on a small
        structure tile by tile (:meth:`first_walked`), else all at once with numpy
        (:meth:`first_labelled`); both give the same answer."""
        if self.small:
            return self.first_walked(cells)
        return self.first_labelled(cells)

    def first_walked(self, cells: list[int]) -> int | None:
        """:meth:`first` tile by tile: each tile's ring, and where the ring does not settle
        it a walk over the other tiles (:meth:`_walk_joins`)."""
        for cell in cells:
            if RING_JOINED[self._pattern(cell)] or self._walk_joins(cell):
                return cell
        return None

    def first_labelled(self, cells: list[int]) -> int | None:
        """:meth:`first` with numpy: all rings at once; the empty space is labelled only if
        a tile before the first leaf the rings settle needs it."""
        if not cells:
            return None
        workspace = self.workspace
        width = workspace.width
        at = np.asarray(cells, dtype=np.intp)
        rows, cols = at // width, at % width
        grid = self._grid()  # framed: row r, column c at [r + 1, c + 1]
        pattern = np.zeros(len(at), dtype=np.intp)
        for k, (dr, dc) in enumerate(RING):
            pattern |= grid[rows + 1 + dr, cols + 1 + dc].astype(np.intp) << k
        gaps = RING_GAPS[pattern]
        leaf = gaps[:, 0] < 0
        settled = int(np.argmax(leaf)) if leaf.any() else len(at)
        unsettled = np.flatnonzero(~leaf[:settled])
        if len(unsettled):
            top, left, labels = self._gap_labels()
            ask = gaps[unsettled]
            missing = ask < 0
            found = labels[
                rows[unsettled, None] - top + RING_ROWS[ask],
                cols[unsettled, None] - left + RING_COLS[ask],
            ]
            # A missing gap gets its own negative label, never equal to another.
            found = np.where(missing, -1 - np.arange(4), found)
            alone = np.ones(len(unsettled), dtype=bool)
            for i in range(4):
                for j in range(i + 1, 4):
                    alone &= found[:, i] != found[:, j]
            leaf[unsettled] = alone
        hits = np.flatnonzero(leaf[: settled + 1])
        return cells[int(hits[0])] if len(hits) else None

    def _grid(self) -> np.ndarray:
        """The tiles as a boolean grid with a frame of one empty cell round it."""
        workspace = self.workspace
        raw = np.frombuffer(self.tiles, np.uint8)
        tiles = np.unpackbits(raw, bitorder="little")[: workspace.size]
        grid = np.zeros((workspace.height + 2, workspace.width + 2), dtype=bool)
        grid[1:-1, 1:-1] = tiles.reshape(workspace.height, workspace.width)
        return grid

    def _gap_labels(self) -> tuple[int, int, np.ndarray]:
        """``(top, left, labels)``: the 8-connected pieces of the empty cells, labelled over
        the tiles' bounding box and a frame of one cell round it (``labels[r - top, c - left]``
        is cell ``(r, c)``'s). Everything beyond the box is empty and of one piece with the
        frame, so the box is all that needs labelling."""
        if self._labels is None:
            last = LeafTest._last
            if last is not None and last[0] is self.workspace and last[1] == self.bits:
                self._labels = last[2]
                return self._labels
            from scipy.ndimage import label  # imported when first needed (start-up time)

            workspace = self.workspace
            raw = np.frombuffer(self.tiles, np.uint8)
            tiles = np.unpackbits(raw, bitorder="little")[: workspace.size]
            tiles = tiles.reshape(workspace.height, workspace.width).astype(bool)
            rows = np.flatnonzero(tiles.any(axis=1))
            cols = np.flatnonzero(tiles.any(axis=0))
            top, left = int(rows[0]), int(cols[0])
            box = tiles[top : rows[-1] + 1, left : cols[-1] + 1]
            empty = np.ones((box.shape[0] + 2, box.shape[1] + 2), dtype=bool)
            empty[1:-1, 1:-1] = ~box
            labels, _ = label(empty, structure=np.ones((3, 3), dtype=bool))
            # Shifted by the frame once here, so that a lookup is labels[r - top, c - left].
            self._labels = (top - 1, left - 1, labels)
            LeafTest._last = (workspace, self.bits, self._labels)
        return self._labels


def neighbours_stay_joined(workspace: Workspace, bits: int, cell: int) -> bool:
    """Whether the tiles edge-adjacent to ``cell`` stay connected to one another over the
    tiles of ``bits`` without ``cell``: for a connected structure, exactly whether the tile
    at ``cell`` is a leaf (:class:`LeafTest`)."""
    return LeafTest(workspace, bits)(cell)


def tile_distance(workspace: Workspace, bits: int, source: int, target: int) -> int:
    """Shortest walk from ``source`` to ``target`` over the tiles of ``bits``; -1 if none."""
    if source == target:
        return 0
    if COMPILED is not None and workspace.size >= LARGE_WORKSPACE:
        return _compiled_levels(workspace, bits, source, target, -1)[0]
    return _levels_reached(workspace, bits, source, [1 << target])[0]


def move_distances(
    workspace: Workspace, bits: int, robot: int | None, pickup: int, dropoff: int
) -> tuple[int, int]:
    """``(d_P, d_D)`` of a move of the tile at ``pickup`` to ``dropoff`` in the structure
    ``bits`` with the robot at ``robot`` (docs/formats.md, "Model"; -1 where there is no
    walk; ``d_P`` is 0 without a robot), both from one BFS over ``S`` from the pickup.

    ``d_P`` is the walk from the robot to the pickup over ``S``. ``d_D`` is the walk from the
    pickup to the dropoff over ``S + {D}``; a shortest one enters ``D`` only at its end, so
    it is one step more than the walk over ``S`` to the nearest tile beside ``D``.
    """
    if COMPILED is not None and workspace.size >= LARGE_WORKSPACE:
        to_robot, beside = _compiled_levels(
            workspace, bits, pickup, -1 if robot is None else robot, dropoff
        )
        return max(to_robot, 0) if robot is None else to_robot, -1 if beside < 0 else beside + 1
    around = 0
    for nb in workspace.neighbours[dropoff]:
        around |= 1 << nb
    if robot is None or robot == pickup:
        (beside,) = _levels_reached(workspace, bits, pickup, [around])
        return 0, -1 if beside < 0 else beside + 1
    to_robot, beside = _levels_reached(workspace, bits, pickup, [1 << robot, around])
    return to_robot, -1 if beside < 0 else beside + 1


def _compiled_levels(
    workspace: Workspace, bits: int, source: int, robot: int, dropoff: int
) -> tuple[int, int]:
    """The compiled search of :func:`_levels_reached` (planner/c/geodesic.c): the levels that
    reach ``robot`` and a free neighbour of ``dropoff`` (-1 for either: not asked)."""
    tiles = bits.to_bytes((workspace.size + 7) // 8, "little")
    return COMPILED.tile_levels(
        workspace.free_bytes, workspace.height, workspace.width, tiles, source, robot, dropoff
    )


def _levels_reached(workspace: Workspace, bits: int, source: int, goals: list[int]) -> list[int]:
    """For each mask of ``goals``, the first BFS level from ``source`` over the tiles of
    ``bits`` that reaches one of its cells (0: ``source`` is one; -1: never).

    A BFS on bit masks: each level is a few shifts of the frontier's big ``int`` (one bit a
    cell), twice as fast as walking the cells one by one on a 1,000-tile structure. The masks
    start at the row of the lowest tile (or of ``source``), so rows below cost nothing.
    """
    found = [0 if goal >> source & 1 else -1 for goal in goals]
    if min(found) >= 0:
        return found
    if not workspace.free[source]:
        return found  # no step leaves an obstacle
    width = workspace.width
    lowest = min(source, (bits & -bits).bit_length() - 1)
    base = lowest - lowest % width  # a whole row, so the column masks still line up
    not_first, not_last = workspace.column_masks
    frontier = 1 << (source - base)
    unseen = (bits >> base) & ~frontier
    pending = [(i, goal >> base) for i, goal in enumerate(goals) if found[i] < 0]
    level = 0
    while frontier:
        level += 1
        # Left and right steps must not wrap round to the next row; the tiles bound the rest.
        frontier = (
            ((frontier << 1) & not_first)
            | ((frontier >> 1) & not_last)
            | (frontier << width)
            | (frontier >> width)
        ) & unseen
        for i, goal in pending:
            if frontier & goal:
                found[i] = level
        pending = [(i, goal) for i, goal in pending if found[i] < 0]
        if not pending:
            break
        unseen ^= frontier
    return found


def tile_distances(workspace: Workspace, bits: int, source: int) -> dict[int, int]:
    """BFS distances from ``source`` to every tile reachable over the tiles of ``bits``."""
    neighbours = workspace.neighbours
    found = {source: 0}
    queue = deque([source])
    while queue:
        cell = queue.popleft()
        step = found[cell] + 1
        for nb in neighbours[cell]:
            if bits >> nb & 1 and nb not in found:
                found[nb] = step
                queue.append(nb)
    return found


class Configuration:
    """An immutable set of tile cells of one workspace; equal and hashed by its bit mask."""

    __slots__ = ("_boundary", "_leaves", "bits", "cells", "workspace")

    def __init__(self, workspace: Workspace, bits: int, cells: tuple[int, ...] | None = None):
        self.workspace = workspace
        self.bits = bits
        self.cells = cells_of(bits) if cells is None else cells
        self._leaves: tuple[int, ...] | None = None
        self._boundary: tuple[int, ...] | None = None

    @classmethod
    def from_cells(cls, workspace: Workspace, cells: Iterable[int]) -> Configuration:
        bits = 0
        for cell in cells:
            bits |= 1 << cell
        return cls(workspace, bits)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Configuration) and other.bits == self.bits

    def __hash__(self) -> int:
        return hash(self.bits)

    def __len__(self) -> int:
        return len(self.cells)

    def __contains__(self, cell: int) -> bool:
        return bool(self.bits >> cell & 1)

    def __iter__(self):
        return iter(self.cells)

    def __repr__(self) -> str:
        shown = ", ".join(str(self.workspace.cell(c)) for c in self.cells)
        return f"Configuration({shown})"

    def is_connected(self) -> bool:
        return is_connected_bits(self.workspace, self.bits, self.cells)

    def leaves(self) -> tuple[int, ...]:
        """Tiles ``P`` with ``S - {P}`` connected (the paper's leaf tiles), ascending."""
        if self._leaves is None:
            cut = articulation_points(self.workspace, self.bits, self.cells)
            self._leaves = tuple(c for c in self.cells if c not in cut)
        return self._leaves

    def is_leaf(self, cell: int) -> bool:
        """Whether the tile at ``cell`` is a leaf, asked of that tile alone (no pass over all
        tiles as :meth:`leaves` makes). Like :meth:`leaves` it holds for a connected
        configuration, as every one reached by valid moves from a connected start is."""
        leaves = self._leaves
        if leaves is not None:
            at = bisect_left(leaves, cell)
            return at < len(leaves) and leaves[at] == cell
        return neighbours_stay_joined(self.workspace, self.bits, cell)

    def first_leaf(self, cells: Iterable[int]) -> int | None:
        """The first of the tiles ``cells`` that is a leaf (``None``: none is), each asked
        alone as :meth:`is_leaf` does, with one :class:`LeafTest` for them all."""
        return LeafTest(self.workspace, self.bits).first(list(cells))

    def boundary(self) -> tuple[int, ...]:
        """Free cells outside ``S`` edge-adjacent to it, ascending."""
        if self._boundary is None and self.workspace.size >= LARGE_WORKSPACE:
            neighbours = self.workspace.neighbours
            around = {nb for cell in self.cells for nb in neighbours[cell]}
            self._boundary = tuple(sorted(around.difference(self.cells)))
        if self._boundary is None:
            bits = self.bits
            around = 0
            neighbours = self.workspace.neighbours
            for cell in self.cells:
                for nb in neighbours[cell]:
                    around |= 1 << nb
            self._boundary = cells_of(around & ~bits)
        return self._boundary

    def moved(self, pickup: int, dropoff: int) -> Configuration:
        """The configuration after moving the tile at ``pickup`` to ``dropoff`` (unchecked)."""
        bits = (self.bits & ~(1 << pickup)) | (1 << dropoff)
        if not (self.bits >> pickup & 1) or self.bits >> dropoff & 1:
            return Configuration(self.workspace, bits)  # not a tile-to-free move: recount
        cells = list(self.cells)
        del cells[bisect_left(cells, pickup)]
        insort(cells, dropoff)
        return Configuration(self.workspace, bits, tuple(cells))

    def overlap(self, other: Configuration) -> int:
        return (self.bits & other.bits).bit_count()
