"""The ground state the scheduler works on: the tiles on the ground, the walkable tiles (the
ground minus tiles being picked and relay tiles), the picks under way, the relay tiles resting
on the ground, and tables computed over the walkable tiles, kept until those change.

Cells are the workspace's flat indices; sets of cells are ``int`` bit masks, and the walkable
tiles are also kept as a byte mask for the searches (walks.py, paths.py).
"""

from __future__ import annotations

from bisect import bisect_left, insort
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from tilebots.executor.search.walks import (
    changed_distances,
    connects,
    descends,
    distances_to,
    spread,
    walk,
    walk_back,
)
from tilebots.planner.configuration import Configuration, is_connected_bits

LASTING_TABLES = 16
"""How many distance tables the ground keeps up to date across changes of the walkable tiles."""


class Ground:
    """The tiles of one scheduling run, from the start configuration on."""

    def __init__(self, start: Configuration) -> None:
        self.workspace = start.workspace
        self.neighbours = self.workspace.neighbours
        self.bits = start.bits
        # Tiles a robot may stand on and walk over: the ground minus tiles being picked.
        self.walkable = start.bits
        # The same as a mask over the flat cells, for the path searches.
        self.mask = bytearray(self.workspace.size)
        for cell in start.cells:
            self.mask[cell] = 1
        mask = self.mask
        self._cells = sorted(start.cells)  # the walkable tiles, ascending
        self.adjacent = [tuple(nb for nb in around if mask[nb]) for around in self.neighbours]
        """Each cell's walkable neighbours (in ``neighbours`` order), for the searches: they
        skip the cells no robot may enter. Kept up to date as tiles stop or start being
        walkable; inside :meth:`without` it holds the lifted cell too, so the searches still
        check the mask."""
        self.connected = is_connected_bits(self.workspace, start.bits, start.cells)
        """Whether the walkable tiles are one piece: if the start is, they stay so, since
        a pick must leave them connected and a place lands next to them (pick_rules.py)."""
        self.pending_picks: dict[int, int] = {}
        """Task index by pickup cell, for the picks under way."""
        self.resting: dict[int, int] = {}
        """Relay cells by task, from the relay's decision until the tile there is picked
        again: tiles in flight resting on the ground (never walkable, so no pick relies on
        them)."""
        self.lifted: tuple[int, ...] = ()
        """Cells taken off the walkable mask for the time of a :meth:`without` block: part of
        the key of every cached walk and table."""
        self.version = 0  # counts pick decisions, picks and places, to cache what they change
        self.mask_version = 0  # counts the changes of the walkable tiles alone
        self._tables: dict[object, Any] = {}
        self._tables_version = 0
        self._walks: dict[object, Any] = {}
        self._walks_version = 0
        # Distance tables whose key names their goals, kept up to date as single tiles stop
        # or start being walkable (most changes leave them as they are, or nearly): goals,
        # step and table by key, step and lifted cells, the most recently used last.
        self._lasting: dict[object, tuple[dict[int, int], int, dict[int, int]]] = {}

    # Changes -------------------------------------------------------------------------------

    def begin_pick(self, cell: int, task: int) -> None:
        """Task ``task`` starts picking the tile on ``cell``: no longer walkable."""
        self.pending_picks[cell] = task
        self.resting.pop(task, None)
        self.version += 1
        if not self.mask[cell]:
            return  # a relay tile: never walkable, so the walks and tables stand
        self.walkable &= ~(1 << cell)
        self.mask[cell] = 0
        del self._cells[bisect_left(self._cells, cell)]
        self.mask_version += 1
        self._adjacent_to(cell)
        self._carry_over(cell)

    def end_pick(self, cell: int) -> None:
        """The pick of ``cell`` took effect: the tile has left the ground."""
        self.bits &= ~(1 << cell)
        del self.pending_picks[cell]
        self.version += 1  # the pick rule depends on the tiles still being picked

    def place(self, cell: int) -> None:
        """A tile lands on ``cell`` for good: on the ground and walkable."""
        self.bits |= 1 << cell
        self.walkable |= 1 << cell
        self.mask[cell] = 1
        insort(self._cells, cell)
        self.version += 1
        self.mask_version += 1
        self._adjacent_to(cell)
        self._carry_over(cell)

    def _adjacent_to(self, cell: int) -> None:
        """:attr:`adjacent` after ``cell`` stopped or started being walkable."""
        neighbours, mask, adjacent = self.neighbours, self.mask, self.adjacent
        for nb in neighbours[cell]:
            adjacent[nb] = tuple(c for c in neighbours[nb] if mask[c])

    def rest(self, cell: int) -> None:
        """A relay tile lands on ``cell``: on the ground, but not walkable (it is in flight)."""
        self.bits |= 1 << cell
        self.version += 1

    @contextmanager
    def without(self, cell: int) -> Iterator[None]:
        """The walkable mask without ``cell`` for the time of the block (a carry goes over
        the tiles without the one carried); restored afterwards."""
        kept = self.mask[cell]  # 0 for a relay tile: never walkable
        lifted = self.lifted
        self.mask[cell] = 0
        self.lifted = (*lifted, cell)
        try:
            yield
        finally:
            self.mask[cell] = kept
            self.lifted = lifted

    # Questions -----------------------------------------------------------------------------

    def has_tile(self, cell: int) -> bool:
        return bool(self.bits >> cell & 1)

    def stands(self, cell: int) -> list[int]:
        """The walkable tiles next to ``cell``, where a robot picks or places there."""
        return [c for c in self.adjacent[cell] if self.mask[c]]

    def degree(self, cell: int) -> int:
        """How many walkable tiles touch ``cell``."""
        if not self.lifted:
            return len(self.adjacent[cell])  # exactly the walkable neighbours
        return sum(self.mask[nb] for nb in self.adjacent[cell])

    def cached(self) -> dict[object, Any]:
        """The tables computed since the walkable tiles last changed."""
        if self._tables_version != self.version:
            self._tables.clear()
            self._tables_version = self.version
        return self._tables

    def cached_walks(self) -> dict[object, Any]:
        """The tables computed over the walkable tiles alone (walks, distances) since those
        last changed: they outlive the end of a pick and a relay tile put down."""
        if self._walks_version != self.mask_version:
            self._walks.clear()
            self._walks_version = self.mask_version
        return self._walks

    def walk(
        self, start: int, targets: Sequence[int], held: frozenset[int] = frozenset()
    ) -> list[int] | None:
        """:func:`walk` over the walkable tiles minus ``held``, cached until they change."""
        key = ("walk", start, tuple(targets), held, self.lifted)
        cache = self.cached_walks()
        if key not in cache:
            spread_ = cache.get(("spread", start, held, self.lifted))
            if spread_ is not None:
                cache[key] = walk_back(*spread_, start, targets)
            else:
                cache[key] = walk(self.adjacent, self.mask, start, targets, held)
        return cache[key]

    def spread(self, start: int, held: frozenset[int] = frozenset()) -> None:
        """Search every walk from ``start`` around ``held`` at once (:func:`walks.spread`),
        for the many :meth:`walk` from there to come (until the walkable tiles change)."""
        key = ("spread", start, held, self.lifted)
        cache = self.cached_walks()
        if key not in cache:
            parent = spread(self.adjacent, self.mask, start, held)
            cache[key] = (parent, {cell: index for index, cell in enumerate(parent)})

    def reaches(
        self,
        start: int,
        goals: dict[int, int],
        held: frozenset[int],
        table: dict[int, int],
        step: int,
    ) -> bool:
        """Whether :meth:`walk` from ``start`` to a goal around ``held`` finds one, where
        ``table`` is :meth:`table` of ``goals`` with ``step``: mostly settled by the table
        alone (a cell it lacks reaches no goal; a way down it avoiding ``held`` is a walk)."""
        if start in goals:
            return True
        if start not in table:
            return False
        if descends(self.adjacent, table, goals, start, step, held):
            return True
        key = ("connects", start, tuple(goals), held, self.lifted)
        cache = self.cached_walks()
        found = cache.get(key)
        if found is None:
            found = cache[key] = connects(self.adjacent, self.mask, start, goals, held)
        return found

    def table(
        self, key: object, goals: dict[int, int], step: int, lasting: bool = False
    ) -> dict[int, int]:
        """:func:`distances_to` ``goals`` over the walkable tiles, cached until they change;
        ``lasting``: ``key`` names the goals themselves (they do not depend on the walkable
        tiles), so the table is carried over to the next walkable tiles (a table over the
        tiles without the lifted ones, :meth:`without`, too: once those leave the walkable
        tiles for good, as a carried tile's does when its pick begins, it is the table over
        the walkable tiles)."""
        if lasting:
            lasting_key = (key, step, self.lifted)
            entry = self._lasting.pop(lasting_key, None)
            if entry is None:
                entry = (goals, step, distances_to(self.adjacent, self.mask, goals, step))
            self._lasting[lasting_key] = entry  # the most recently used last
            if len(self._lasting) > LASTING_TABLES:
                del self._lasting[next(iter(self._lasting))]
            return entry[2]
        cache = self.cached_walks()
        key = ("table", key, self.lifted)
        table = cache.get(key)
        if table is None:
            table = cache[key] = distances_to(self.adjacent, self.mask, goals, step)
        return table

    def _carry_over(self, cell: int) -> None:
        """The lasting tables after ``cell`` stopped or started being walkable: updated where
        that is a local change, dropped (computed afresh when asked) where it is not."""
        if self.lifted:
            self._lasting.clear()
            return
        mask = self.mask
        kept: dict[object, tuple[dict[int, int], int, dict[int, int]]] = {}
        for lasting_key, entry in self._lasting.items():
            key, step, lifted = lasting_key
            if cell in lifted:
                if not mask[cell]:
                    # Gone as the table assumed: now a table over the walkable tiles less
                    # the other lifted ones (a tile placed on a lifted cell: never).
                    kept[key, step, tuple(c for c in lifted if c != cell)] = entry
                continue
            goals, _, table = entry
            for lifted_cell in lifted:
                mask[lifted_cell] = 0
            updated = changed_distances(self.adjacent, mask, goals, step, table, cell)
            for lifted_cell in lifted:
                mask[lifted_cell] = self.walkable >> lifted_cell & 1
            if updated is not None:
                kept[lasting_key] = (goals, step, updated)
        self._lasting = kept

    def walkable_cells(self) -> tuple[int, ...]:
        """The walkable tiles, ascending (lifted ones too), cached until they change."""
        cache = self.cached_walks()
        if "cells" not in cache:
            cache["cells"] = tuple(self._cells)
        return cache["cells"]

    def carry_costs(
        self, task: int, pickup: int, dropoff: int, stands: list[int], step: int
    ) -> dict[int, int]:
        """Each stand's cost for task ``task``: the ticks of the carry from there (over the
        tiles without the one carried) to a tile next to ``dropoff``; cached."""
        cache = self.cached_walks()
        # A relay moves a task's pickup: the cells are part of the key.
        key = ("stands", task, pickup, dropoff, tuple(stands), self.lifted)
        cached = cache.get(key)
        if cached is not None:
            return cached
        with self.without(pickup):
            goals = dict.fromkeys(self.stands(dropoff), 0)
            # Lasting: the same table guides the carry once the tile is picked.
            ahead = self.table(tuple(sorted(goals.items())), goals, step, lasting=True)
        costs = {s: ahead[s] for s in stands if s in ahead} or dict.fromkeys(stands, 0)
        cache[key] = costs
        return costs
