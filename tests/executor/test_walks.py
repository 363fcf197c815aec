"""Walks and distance tables over the walkable tiles, ignoring time (walks.py): the cheap
can-it-be-reached answers agree with a breadth-first walk."""

from __future__ import annotations

import random
import sys
import types

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tilebots.executor.search import walks
from tilebots.executor.search.walks import distances_to, walk
from tilebots.planner.workspace import Workspace

from tests.executor.helpers import MASK, NB, at


def test_a_way_down_the_distances_proves_a_walk_and_a_blocked_one_proves_nothing():
    goals = {at(1, 4): 0}
    table = distances_to(NB, MASK, goals, 1)
    assert walks.descends(NB, table, goals, at(1, 0), 1)
    # Held in the corridor: no way down, and indeed no walk; held off it: a way down.
    assert not walks.descends(NB, table, goals, at(1, 0), 1, frozenset({at(1, 2)}))
    assert walk(NB, MASK, at(1, 0), list(goals), frozenset({at(1, 2)})) is None
    assert walks.descends(NB, table, goals, at(1, 0), 1, frozenset({at(0, 2)}))
    # Around (1, 2) by the side cell is no way down (it is no shorter): that proves nothing.
    ring = Workspace(3, 3, frozenset({(1, 1)}))
    ring_mask = bytes(1 if ok else 0 for ok in ring.free)
    target = {ring.index((2, 2)): 0}
    ring_table = distances_to(ring.neighbours, ring_mask, target, 1)
    held = frozenset({ring.index((0, 1)), ring.index((1, 0))})
    assert not walks.descends(ring.neighbours, ring_table, target, ring.index((0, 0)), 1, held)
    held = frozenset({ring.index((0, 1))})
    assert walks.descends(ring.neighbours, ring_table, target, ring.index((0, 0)), 1, held)


def test_connects_answers_whether_walk_finds_a_walk():
    # Random grids, starts (walkable or not), targets and blocked cells: both ends agree.
    rng = random.Random(11)
    space = Workspace(6, 7, frozenset())
    answers = []
    for _ in range(300):
        mask = bytes(1 if rng.random() < 0.6 else 0 for _ in range(space.size))
        adjacent = [tuple(nb for nb in around if mask[nb]) for around in space.neighbours]
        start = rng.randrange(space.size)
        targets = rng.sample(range(space.size), rng.randint(0, 3))
        blocked = frozenset(rng.sample(range(space.size), rng.randint(0, 4)))
        found = walks.connects(adjacent, mask, start, targets, blocked)
        assert found == (walk(adjacent, mask, start, targets, blocked) is not None)
        answers.append(found)
    assert 30 < sum(answers) < 270


def test_a_spread_from_a_start_gives_every_walk_from_there():
    rng = random.Random(5)
    space = Workspace(6, 7, frozenset({(2, 2), (2, 3), (3, 5)}))
    mask = bytes(1 if ok else 0 for ok in space.free)
    free = [i for i in range(space.size) if space.free[i]]
    for _ in range(20):
        start = rng.choice(free)
        blocked = frozenset(rng.sample(free, 3)) - {start}
        parent = walks.spread(space.neighbours, mask, start, blocked)
        order = {cell: index for index, cell in enumerate(parent)}
        for _ in range(10):
            targets = rng.sample(free, rng.randint(1, 3))
            expected = walk(space.neighbours, mask, start, targets, blocked)
            assert walks.walk_back(parent, order, start, targets) == expected


# The compiled searches (executor/search/c/walks.c) against the Python versions ------


def searches(seed: int) -> tuple:
    """A grid with random walkable cells, its neighbours (all of them, or only the walkable
    ones as the ground's ``adjacent``), goals with costs, a step, wanted cells, a start,
    targets and blocked cells (hypothesis draws the seed: many cheap cases)."""
    rng = random.Random(seed)
    space = Workspace(rng.randint(1, 7), rng.randint(1, 7), frozenset())
    cells = range(space.size)
    mask = bytes(rng.choice((0, 1, 1)) for _ in cells)
    neighbours = list(space.neighbours)
    if rng.random() < 0.5:
        neighbours = [tuple(nb for nb in around if mask[nb]) for around in neighbours]

    def some(most: int) -> list[int]:
        return rng.sample(cells, rng.randint(0, min(most, len(cells))))

    goals = {cell: rng.choice((0, 0, 1, 2, 5)) for cell in some(4)}
    step = rng.choice((1, 1, 2, 3))
    wanted = some(3)
    start = rng.choice(cells)
    targets = some(3)
    blocked = frozenset(some(3))
    return neighbours, mask, goals, step, wanted, start, targets, blocked


@settings(max_examples=400, deadline=None)
@given(st.integers(0, 2**32))
def test_the_compiled_searches_give_what_the_python_ones_give(compiled, seed):
    neighbours, mask, goals, step, wanted, start, targets, blocked = searches(seed)
    python = walks.REFERENCE
    # Tables in the same order too: callers iterate them, and ties go to the first.
    for asked in ((), wanted):
        expected = python["distances_to"](neighbours, mask, goals, step, asked)
        found = compiled.distances_to(neighbours, mask, goals, step, asked)
        assert list(found.items()) == list(expected.items())
    assert compiled.walk(neighbours, mask, start, targets, blocked) == python["walk"](
        neighbours, mask, start, targets, blocked
    )
    assert compiled.walk(neighbours, mask, start, targets) == python["walk"](
        neighbours, mask, start, targets
    )
    expected_spread = python["spread"](neighbours, mask, start, blocked)
    assert list(compiled.spread(neighbours, mask, start, blocked).items()) == list(
        expected_spread.items()
    )
    assert compiled.connects(neighbours, mask, start, targets, blocked) == python["connects"](
        neighbours, mask, start, targets, blocked
    )
    # A table after one cell (the start) stops or starts being walkable: the same table
    # itself, the same changed copy, or None from both.
    table = python["distances_to"](neighbours, mask, goals, step)
    changed = bytearray(mask)
    changed[start] ^= 1
    expected = python["changed_distances"](neighbours, changed, goals, step, table, start)
    found = compiled.changed_distances(neighbours, changed, goals, step, table, start)
    assert (found is table, found is None) == (expected is table, expected is None)
    assert found is None or list(found.items()) == list(expected.items())


def test_walks_uses_the_compiled_searches(compiled):
    assert walks.COMPILED and walks.compiled_searches() is compiled
    assert walks.walk is compiled.walk and walks.distances_to is compiled.distances_to
    assert walks.spread is compiled.spread and walks.connects is compiled.connects
    assert walks.changed_distances is compiled.changed_distances


def test_the_compiled_searches_refuse_cells_outside_the_mask(compiled):
    # A C search must not read past its arrays: a clear error instead.
    neighbours = [(1,), (0, 2), (1,)]
    with pytest.raises(IndexError, match="outside the mask"):
        compiled.walk(neighbours, bytes([1, 1]), 0, [2])
    with pytest.raises(IndexError, match="outside the mask"):
        compiled.distances_to(neighbours, bytes([1, 1, 1]), {7: 0}, 1)
    with pytest.raises(IndexError, match="outside the neighbours"):
        compiled.spread(neighbours[:2], bytes([1, 1, 1]), 0)
    with pytest.raises(TypeError, match="tuples"):
        compiled.connects([[1], [0]], bytes([1, 1]), 0, [1])
    with pytest.raises(ValueError, match="step"):
        compiled.distances_to(neighbours, bytes([1, 1, 1]), {0: 0}, 0)


def test_a_build_older_than_the_sources_is_not_used(monkeypatch):
    # A build that lacks a search (the sources moved on, nobody reinstalled): the Python
    # versions serve instead of failing halfway through a schedule.
    stale = types.ModuleType("tilebots.executor.search._searches")
    stale.walk = walks.REFERENCE["walk"]
    monkeypatch.setitem(sys.modules, "tilebots.executor.search._searches", stale)
    assert walks.compiled_searches() is None
