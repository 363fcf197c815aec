"""The ground state: picks, places and relay tiles change the tiles and the walkable tiles as
the scheduler needs, ``without`` restores the mask, and cached tables last until a change."""

from __future__ import annotations

import random

import pytest
from tilebots.executor.scheduler.ground import Ground
from tilebots.executor.search import walks

from tests.conftest import make_problem

LINE = """
bbbb
....
"""


def ground_and_index():
    problem = make_problem(LINE)
    return Ground(problem.start), problem.workspace.index


def test_a_pick_makes_the_tile_unwalkable_then_takes_it_off_the_ground():
    ground, at = ground_and_index()
    cell = at((0, 0))
    ground.begin_pick(cell, task=0)
    assert ground.has_tile(cell) and not ground.mask[cell]
    assert not ground.walkable >> cell & 1 and ground.pending_picks == {cell: 0}
    ground.end_pick(cell)
    assert not ground.has_tile(cell) and ground.pending_picks == {}


def test_a_place_is_walkable_and_a_relay_tile_is_not():
    ground, at = ground_and_index()
    placed, relay = at((1, 0)), at((1, 3))
    ground.place(placed)
    ground.rest(relay)
    assert ground.has_tile(placed) and ground.mask[placed] and ground.walkable >> placed & 1
    assert ground.has_tile(relay) and not ground.mask[relay]
    assert at((1, 0)) in ground.stands(at((0, 0)))


def test_without_restores_the_mask_even_on_an_error():
    ground, at = ground_and_index()
    cell = at((0, 1))
    with ground.without(cell):
        assert not ground.mask[cell]
        assert ground.stands(at((0, 0))) == []
    assert ground.mask[cell]
    with pytest.raises(RuntimeError), ground.without(cell):
        raise RuntimeError
    assert ground.mask[cell]


def test_tables_are_cached_until_the_tiles_change():
    ground, at = ground_and_index()
    first = ground.walk(at((0, 0)), [at((0, 3))])
    assert first == [at((0, c)) for c in range(4)]
    assert ground.walk(at((0, 0)), [at((0, 3))]) is first
    assert ground.walkable_cells() == tuple(at((0, c)) for c in range(4))
    ground.begin_pick(at((0, 3)), task=0)
    assert ground.walk(at((0, 0)), [at((0, 3))]) is None
    assert ground.walkable_cells() == tuple(at((0, c)) for c in range(3))


def test_carry_costs_count_the_carry_without_the_tile_carried():
    # Carrying (0, 1) to (0, 3) around a ring: from (0, 0) the carry goes the long way round.
    problem = make_problem(
        """
        bbb.
        b.b.
        bbb.
        """
    )
    ground, at = Ground(problem.start), problem.workspace.index
    stands = ground.stands(at((0, 1)))
    costs = ground.carry_costs(0, at((0, 1)), at((0, 3)), stands, step=1)
    assert costs == {at((0, 0)): 6, at((0, 2)): 0}
    assert ground.mask[at((0, 1))]


def test_reaches_agrees_with_the_walk_around_held_cells():
    problem = make_problem(
        """
        bbbbb
        b.b.b
        bbbbb
        """
    )
    ground, at = Ground(problem.start), problem.workspace.index
    cells = list(problem.start.cells)
    rng = random.Random(3)
    answers = set()
    for _ in range(200):
        start, *rest = rng.sample(cells, 6)
        goals = dict.fromkeys(rest[:2], 0)
        held = frozenset(rest[2:])
        table = ground.table(tuple(sorted(goals.items())), goals, 1, lasting=True)
        found = ground.reaches(start, goals, held, table, 1)
        assert found == (walks.walk(ground.adjacent, ground.mask, start, goals, held) is not None)
        answers.add(found)
    assert answers == {True, False}
    assert ground.reaches(at((0, 0)), {at((0, 0)): 3}, frozenset(), {}, 1)


def test_a_table_without_the_carried_tile_lasts_into_the_carry():
    # The carry's table is computed before the pick, over the tiles without the one carried;
    # once the pick begins it is the table over the walkable tiles, and stays up to date.
    problem = make_problem(
        """
        bbbb.
        b..b.
        bbbbb
        """
    )
    ground, at = Ground(problem.start), problem.workspace.index
    pickup, dropoff = at((0, 1)), at((1, 4))
    stands = ground.stands(pickup)
    costs = ground.carry_costs(0, pickup, dropoff, stands, step=1)
    assert costs == {at((0, 0)): 6, at((0, 2)): 2}
    ground.place(at((1, 1)))  # before the pick: kept up to date without the tile carried
    ground.begin_pick(pickup, task=0)
    ground.place(at((1, 2)))  # after it: over the walkable tiles
    goals = dict.fromkeys(ground.stands(dropoff), 0)
    kept = ground.table(tuple(sorted(goals.items())), goals, 1, lasting=True)
    assert kept == walks.distances_to(ground.adjacent, ground.mask, goals, 1)
    assert kept[at((0, 0))] == 4 and pickup not in kept
