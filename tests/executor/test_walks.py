"""Walks and distance tables over the walkable tiles, ignoring time (walks.py): the cheap
can-it-be-reached answers agree with a breadth-first walk."""

from __future__ import annotations

import random

from tilebots.executor import walks
from tilebots.executor.walks import distances_to, walk
from tilebots.planner.workspace import Workspace

from tests.executor.test_paths import MASK, NB, at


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
