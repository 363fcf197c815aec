"""The workspace: a grid of free and obstacle cells, flat cell indices and geodesic distances.

Cells are addressed by a flat index ``i = row * width + col`` inside the planner, because the
hot paths (RRT*, local planners) work on bit masks and integer tables; the ``(row, col)`` form
is used at the edges (files, CLI, events).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterable
from functools import cached_property

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra, shortest_path
from tilebots.maps.tilemap import NEIGHBOUR_STEPS, Cell, TileMap
from tilebots.planner.compiled import compiled_geodesic

COMPILED = compiled_geodesic()
"""The compiled searches (planner/c/geodesic.c), or ``None``: the Python versions serve."""

UNREACHABLE = 1 << 24
"""Geodesic distance between cells with no free path between them."""

FULL_MATRIX_LIMIT = 2500
"""Largest workspace (in cells) whose all-pairs geodesic matrix is computed in one go."""

ROW_CACHE_BYTES = 256 * 2**20
"""Memory for cached geodesic rows in workspaces above :data:`FULL_MATRIX_LIMIT`."""


def mask_of(cells: Iterable[int], size: int) -> int:
    """The bit mask of a set of flat cell indices, built in one pass (an OR per cell on a
    big ``int`` is quadratic in the number of cells)."""
    flags = np.zeros(size, dtype=np.uint8)
    flags[np.fromiter(cells, dtype=np.int64)] = 1
    return int.from_bytes(np.packbits(flags, bitorder="little").tobytes(), "little")


class Workspace:
    """A rectangular grid; obstacles block tiles, robots and carried tiles alike."""

    def __init__(self, height: int, width: int, obstacles: frozenset[Cell] | set[Cell]) -> None:
        self.height = height
        self.width = width
        self.size = height * width
        free = [True] * self.size
        for r, c in obstacles:
            free[r * width + c] = False
        self.free: tuple[bool, ...] = tuple(free)
        table: list[tuple[int, ...]] = []
        for i in range(self.size):
            r, c = divmod(i, width)
            around = []
            for dr, dc in NEIGHBOUR_STEPS:
                rr, cc = r + dr, c + dc
                if 0 <= rr < height and 0 <= cc < width and free[rr * width + cc]:
                    around.append(rr * width + cc)
            table.append(tuple(around) if free[i] else ())
        # Free neighbours of every cell; the one adjacency the hot paths walk.
        self.neighbours: tuple[tuple[int, ...], ...] = tuple(table)

    @classmethod
    def from_map(cls, tile_map: TileMap) -> Workspace:
        return cls(tile_map.height, tile_map.width, tile_map.obstacles)

    def index(self, cell: Cell) -> int:
        return cell[0] * self.width + cell[1]

    def cell(self, index: int) -> Cell:
        r, c = divmod(index, self.width)
        return (r, c)

    def inside(self, cell: Cell) -> bool:
        return 0 <= cell[0] < self.height and 0 <= cell[1] < self.width

    def is_free(self, cell: Cell) -> bool:
        return self.inside(cell) and self.free[self.index(cell)]

    @cached_property
    def column_masks(self) -> tuple[int, int]:
        """Bit masks (over flat indices) of the cells outside the first column and outside
        the last: a mask shifted one cell left or right is ANDed with them so that no step
        wraps round to another row."""
        columns = np.arange(self.size) % self.width
        return mask_of(np.flatnonzero(columns != 0), self.size), mask_of(
            np.flatnonzero(columns != self.width - 1), self.size
        )

    @cached_property
    def free_bytes(self) -> np.ndarray:
        """One byte per cell, 1 where it is free: the grid as the compiled searches read it."""
        return np.asarray(self.free, dtype=np.uint8)

    @cached_property
    def _graph(self) -> csr_matrix:
        rows, cols = [], []
        for i, around in enumerate(self.neighbours):
            rows.extend([i] * len(around))
            cols.extend(around)
        data = np.ones(len(rows), dtype=np.int8)
        return csr_matrix((data, (rows, cols)), shape=(self.size, self.size))

    @cached_property
    def component(self) -> np.ndarray:
        """Label of the free-space component of every cell (obstacles get their own labels)."""
        _, labels = connected_components(self._graph, directed=False)
        return labels

    @cached_property
    def _full(self) -> np.ndarray | None:
        if self.size > FULL_MATRIX_LIMIT:
            return None
        return _as_distances(shortest_path(self._graph, unweighted=True, directed=False))

    @cached_property
    def _rows(self) -> OrderedDict[int, np.ndarray]:
        return OrderedDict()

    # The matrix of the last geodesic_among and each cell's row in it (-1: not among them).
    _among: tuple[np.ndarray, np.ndarray] | None = None

    def geodesic_row(self, source: int) -> np.ndarray:
        """Geodesic (free-space BFS) distances from ``source`` to every cell, as int32.

        Small workspaces keep the whole matrix; larger ones keep the most recently used rows
        up to :data:`ROW_CACHE_BYTES`, so memory stays bounded however many cells are asked.
        """
        full = self._full
        if full is not None:
            return full[source]
        rows = self._rows
        row = rows.get(source)
        if row is not None:
            rows.move_to_end(source)
            return row
        row = rows[source] = self._bfs_row(source)
        if len(rows) > max(64, ROW_CACHE_BYTES // row.nbytes):
            rows.popitem(last=False)
        return row

    def _bfs_row(self, source: int) -> np.ndarray:
        if COMPILED is not None:
            row = np.empty(self.size, dtype=np.int32)
            sources = np.array([source], dtype=np.int64)
            COMPILED.rows(self.free_bytes, self.height, self.width, sources, row)
            return row
        found = shortest_path(self._graph, unweighted=True, directed=False, indices=[source])
        return _as_distances(found)[0]

    def distance(self, a: int, b: int) -> int:
        return int(self.geodesic_row(a)[b])

    def geodesic_block(self, sources: tuple[int, ...], targets: tuple[int, ...]) -> np.ndarray:
        """The ``len(sources) x len(targets)`` matrix of geodesic distances.

        Small workspaces read the full matrix. Larger ones read the distances among the points
        of the last :meth:`geodesic_among` (a plan's ``S0 ^ G``, computed for its bounds: most
        of what GLC asks) and BFS rows for the other cells, from the side that needs fewer of
        them (the distances are symmetric).
        """
        source_index = np.asarray(sources, dtype=np.intp)
        target_index = np.asarray(targets, dtype=np.intp)
        full = self._full
        if full is not None:
            return full[np.ix_(source_index, target_index)]
        if len(targets) < len(sources):
            return np.ascontiguousarray(self._block(target_index, source_index).T)
        return self._block(source_index, target_index)

    def _block(self, sources: np.ndarray, targets: np.ndarray) -> np.ndarray:
        out = np.empty((len(sources), len(targets)), dtype=np.int32)
        if self._among is None:
            known_sources = np.zeros(len(sources), dtype=bool)
        else:
            position, among = self._among
            at_sources, at_targets = position[sources], position[targets]
            known_sources, known_targets = at_sources >= 0, at_targets >= 0
            if known_sources.any() and known_targets.any():
                out[np.ix_(known_sources, known_targets)] = among[
                    np.ix_(at_sources[known_sources], at_targets[known_targets])
                ]
        for i in np.flatnonzero(~known_sources).tolist():
            out[i] = self.geodesic_row(int(sources[i]))[targets]
        if known_sources.any():
            rest = sources[known_sources]
            for j in np.flatnonzero(~known_targets).tolist():
                out[known_sources, j] = self.geodesic_row(int(targets[j]))[rest]
        return out

    def geodesic_among(self, points: tuple[int, ...]) -> np.ndarray:
        """The ``len(points) x len(points)`` geodesic distances between ``points`` (distinct
        cells), by one BFS per point with the compiled searches (planner/c/geodesic.c: each
        looks for the points after its own and stops once it has reached them), else by
        :meth:`geodesic_among_by_bits`. The matrix (read-only) is kept:
        :meth:`geodesic_block` answers from it for these points."""
        if COMPILED is None:
            return self.geodesic_among_by_bits(points)
        out = np.empty((len(points), len(points)), dtype=np.int32)
        cells = np.asarray(points, dtype=np.int64)
        COMPILED.among(self.free_bytes, self.height, self.width, cells, out)
        return self._keep_among(points, out)

    def geodesic_among_by_bits(
        self, points: tuple[int, ...], words: int | None = None
    ) -> np.ndarray:
        """:meth:`geodesic_among` in numpy (the reference of the compiled version, and the
        fallback), by a bit-parallel BFS: one bit per source, ``64 * words`` sources per
        pass, each BFS level a few shifts of the grid of bit words (the per-source BFS of
        scipy is a heap-based Dijkstra, 30x slower for this). A pass stops once every point
        is reached.

        By default a pass's grid of words takes about 1 MiB, so that it stays in the cache
        (200x200: 3 words, 20 % faster than 16)."""
        if words is None:
            words = max(1, min(16, 2**20 // (8 * self.size)))
        count = len(points)
        out = np.full((count, count), UNREACHABLE, dtype=np.int32)
        if not count:
            return self._keep_among(points, out)
        height, width = self.height, self.width
        # All ones on free cells, zero on obstacles: ANDed in, it keeps the BFS off obstacles.
        free = np.where(
            np.asarray(self.free, dtype=bool).reshape(height, width, 1),
            np.uint64(2**64 - 1),
            np.uint64(0),
        )
        targets = np.asarray(points, dtype=np.intp)
        for first in range(0, count, 64 * words):
            sources = targets[first : first + 64 * words]
            # Distances are symmetric: those to the points of earlier passes are known (the
            # transposed block), so a pass looks for the points from its own first on only,
            # and stops once it has reached them (nearer, the later the pass).
            out[first : first + len(sources), :first] = out[:first, first : first + len(sources)].T
            ahead = targets[first:]
            used = (len(sources) + 63) // 64
            frontier = np.zeros((height, width, used), dtype=np.uint64)
            column = np.arange(len(sources))
            np.bitwise_or.at(
                frontier.reshape(-1, used),
                (sources, column // 64),
                np.left_shift(np.uint64(1), (column % 64).astype(np.uint64)),
            )
            frontier &= free  # a source on an obstacle reaches nothing
            unreached = free & ~frontier
            out[first + column, np.searchsorted(targets, sources)] = 0
            missing = len(sources) * len(ahead) - len(sources)
            level = 0
            grown = np.empty_like(frontier)
            while missing > 0:
                level += 1
                _spread(frontier, grown)
                grown &= unreached
                unreached ^= grown
                frontier, grown = grown, frontier
                # The bytes of the targets' words (little-endian: byte b holds sources
                # 8b..8b+7): only nonzero bytes are unpacked, as a level reaches few.
                hits = frontier.reshape(-1, used)[ahead].view(np.uint8)
                rows, at = np.nonzero(hits)
                if not len(rows):
                    if not frontier.any():
                        break  # the rest is unreachable
                    continue
                bits = np.unpackbits(hits[rows, at][:, None], axis=1, bitorder="little")
                which, bit = np.nonzero(bits)
                out[first + at[which] * 8 + bit, first + rows[which]] = level
                missing -= len(which)
        return self._keep_among(points, out)

    def _keep_among(self, points: tuple[int, ...], out: np.ndarray) -> np.ndarray:
        out.setflags(write=False)
        position = np.full(self.size, -1, dtype=np.intp)
        position[np.asarray(points, dtype=np.intp)] = np.arange(len(points))
        self._among = (position, out)
        return out

    # The cells of the last geodesic_from_set and the distances from them.
    _from_set: tuple[tuple[int, ...], np.ndarray] | None = None

    def geodesic_from_set(self, cells: tuple[int, ...]) -> np.ndarray:
        """The geodesic distance from every cell to the nearest of ``cells``, as int32, by one
        search from all of them at once; the last set asked is kept (GLC asks for its goal
        at every step of its approach)."""
        known = self._from_set
        if known is not None and known[0] == cells:
            return known[1]
        found = dijkstra(self._graph, directed=False, indices=list(cells), unweighted=True,
                         min_only=True)  # fmt: skip
        row = _as_distances(found)[0]
        row.setflags(write=False)
        self._from_set = (cells, row)
        return row

    def closest_pair(
        self, sources: tuple[int, ...], targets: tuple[int, ...]
    ) -> tuple[int, int, int]:
        """``(source, target, distance)`` of the geodesically closest pair; ties go to the
        first source, then the first target, in the order given (ascending cells).

        The first source nearest to any target, then the first target at that distance
        from it: the first minimum of the block in row-major order, from one search from
        all targets and one row instead of the block."""
        block = self.known_block(sources, targets)
        if block is not None:
            i, j = divmod(int(np.argmin(block)), len(targets))
            return sources[i], targets[j], int(block[i, j])
        nearest = self.nearest_distances(sources, targets)
        i = int(np.argmin(nearest))
        if nearest[i] >= UNREACHABLE:
            return sources[0], targets[0], UNREACHABLE
        row = self.geodesic_row(sources[i])[np.asarray(targets, dtype=np.intp)]
        j = int(np.argmin(row))
        return sources[i], targets[j], int(row[j])

    def known_block(self, sources: tuple[int, ...], targets: tuple[int, ...]) -> np.ndarray | None:
        """:meth:`geodesic_block` where it costs no BFS: the full matrix of a small
        workspace, or the last :meth:`geodesic_among` when it holds every one of the cells
        (GLC's plan from ``S0`` to ``G``); else ``None``."""
        full = self._full
        if full is not None:
            rows, columns = np.asarray(sources, dtype=np.intp), np.asarray(targets, dtype=np.intp)
            return full[np.ix_(rows, columns)]
        if self._among is None:
            return None
        position = self._among[0]
        for group in (sources, targets):
            if not (position[np.asarray(group, dtype=np.intp)] >= 0).all():
                return None
        return self.geodesic_block(sources, targets)

    @cached_property
    def _free_grid(self) -> np.ndarray:
        return np.asarray(self.free, dtype=bool).reshape(self.height, self.width)

    def nearest_distances(self, sources: tuple[int, ...], targets: tuple[int, ...]) -> np.ndarray:
        """For each of ``sources``, the geodesic distance to the nearest of ``targets``
        (``geodesic_block(sources, targets).min(axis=1)``; ``targets`` not empty).

        From :meth:`known_block` where it answers; else a search of free space from all the
        targets at once, level by level on a grid of booleans, that stops once every source
        is reached: one search instead of a BFS row per target or source (RRT*'s steps
        toward random samples)."""
        block = self.known_block(sources, targets)
        if block is not None:
            return block.min(axis=1)
        source_index = np.asarray(sources, dtype=np.intp)
        target_index = np.asarray(targets, dtype=np.intp)
        free = self._free_grid
        out = np.full(len(source_index), UNREACHABLE, dtype=np.int32)
        frontier = np.zeros_like(free)
        frontier.flat[target_index] = True
        frontier &= free  # a target on an obstacle reaches nothing
        unreached = free & ~frontier
        flat = frontier.reshape(-1)
        pending = np.flatnonzero(flat[source_index] == 0)
        out[flat[source_index]] = 0
        grown = np.empty_like(frontier)
        level = 0
        while len(pending):
            level += 1
            _spread(frontier, grown)
            grown &= unreached
            unreached ^= grown
            frontier, grown = grown, frontier
            flat = frontier.reshape(-1)
            hit = flat[source_index[pending]]
            if hit.any():
                out[pending[hit]] = level
                pending = pending[~hit]
            elif not flat.any():
                break  # the rest is unreachable
        return out


def _spread(frontier: np.ndarray, out: np.ndarray) -> None:
    """``out`` = the cells edge-adjacent to those of ``frontier``, a grid of rows and columns
    (of booleans, or of bit words with one bit per search)."""
    out[0] = 0
    out[1:] = frontier[:-1]
    out[:-1] |= frontier[1:]
    out[:, 1:] |= frontier[:, :-1]
    out[:, :-1] |= frontier[:, 1:]


def _as_distances(matrix: np.ndarray) -> np.ndarray:
    matrix = np.atleast_2d(matrix)
    out = np.full(matrix.shape, UNREACHABLE, dtype=np.int32)
    finite = np.isfinite(matrix)
    out[finite] = matrix[finite].astype(np.int32)
    return out
