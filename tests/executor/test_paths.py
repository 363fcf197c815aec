"""Space-time paths: reservations with vertex and swap conflicts, holding, durations."""

from __future__ import annotations

import random

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from tilebots.executor.search import paths
from tilebots.executor.search.paths import Reservations, Track, plan_path
from tilebots.executor.search.walks import distances_to, walk
from tilebots.planner.workspace import Workspace

from tests.executor.helpers import MASK, NB, WORKSPACE, at


def cells(track: Track) -> list[tuple[int, int]]:
    return [WORKSPACE.cell(c) for c in track.cells]


def test_free_corridor_gives_the_shortest_walk():
    track = plan_path(NB, MASK, at(1, 0), 0, {at(1, 4): 0}, Reservations([], 0))
    assert track is not None
    assert cells(track) == [(1, 0), (1, 1), (1, 2), (1, 3), (1, 4)]


def test_head_on_robots_never_swap_and_one_uses_the_side_cell():
    other = Track(0, [at(1, 4), at(1, 4), at(1, 4), at(1, 3), at(1, 2), at(1, 1), at(1, 0)])
    track = plan_path(NB, MASK, at(1, 0), 0, {at(1, 4): 0}, Reservations([other], 0))
    # The other robot comes straight at us and ends on our start cell: we can only get past
    # it by waiting in the side cell.
    assert track is not None
    assert (0, 2) in cells(track)
    for tick in range(track.start, track.end + 1):
        assert track.at(tick) != other.at(tick)
        if tick > track.start:
            swapped = track.at(tick) == other.at(tick - 1) and track.at(tick - 1) == other.at(tick)
            assert not swapped


def test_a_goal_another_robot_passes_later_is_not_held():
    other = Track(0, [at(0, 2), at(0, 2), at(0, 2), at(1, 2), at(1, 3)])
    track = plan_path(NB, MASK, at(1, 0), 0, {at(1, 3): 0, at(1, 1): 5}, Reservations([other], 0))
    # (1,3) is the other robot's last cell: it holds it for good, so only (1,1) remains.
    assert track is not None and track.final == at(1, 1)


def test_unreachable_goal_gives_none_and_walk_respects_blocked_cells():
    blocked = Reservations([Track.hold(0, at(1, 2))], 0)
    assert plan_path(NB, MASK, at(1, 0), 0, {at(1, 4): 0}, blocked) is None
    assert walk(NB, MASK, at(1, 0), [at(1, 4)], frozenset({at(1, 2)})) is None
    assert walk(NB, MASK, at(1, 0), [at(1, 4)]) == [at(1, c) for c in range(5)]


def test_moves_of_two_ticks_keep_the_robot_on_its_cell_until_the_last():
    track = plan_path(NB, MASK, at(1, 0), 3, {at(1, 2): 0}, Reservations([], 3), move_ticks=2)
    assert track is not None and track.start == 3
    assert cells(track) == [(1, 0), (1, 0), (1, 1), (1, 1), (1, 2)]


def test_track_holds_its_last_cell_and_knows_what_it_uses():
    track = Track(2, [at(1, 0), at(1, 1)])
    assert track.end == 3 and track.at(1) == at(1, 0) and track.at(9) == at(1, 1)
    assert track.uses(at(1, 1), 5) and not track.uses(at(1, 0), 3)


def test_the_shortcut_along_a_free_shortest_way_gives_the_search_own_track():
    # Random open grids with a few other robots walking about: wherever the way is free the
    # track comes from the dive along it (paths._dive), which must be the search's own.
    rng = random.Random(7)
    space = Workspace(6, 7, frozenset({(2, 2), (2, 3), (3, 5), (4, 1)}))
    mask = bytes(1 if ok else 0 for ok in space.free)
    free = [i for i in range(space.size) if space.free[i]]
    cases = []
    for _ in range(60):
        start, *goals = rng.sample(free, 4)
        others = []
        for _ in range(rng.randrange(3)):
            cell = rng.choice([c for c in free if c != start])
            route = [cell]
            for _ in range(rng.randrange(6)):
                route.append(rng.choice([n for n in space.neighbours[route[-1]] if mask[n]]))
            others.append(Track(0, route))
        costs = {g: rng.randrange(3) for g in goals}
        cases.append((start, costs, others))

    def searched(start: int, costs: dict[int, int], others: list[Track], dive=True):
        # The Python search (the compiled one is held to it below).
        table = distances_to(space.neighbours, mask, costs, 1)
        reservations = Reservations(others, 0)
        args = (space.neighbours, start, 0, costs, reservations, 1, None, table)
        return paths._find_track(*args, dive=dive)[0]

    found = [searched(s, g, o) for s, g, o in cases]
    dived = 0
    for start, costs, others in cases:
        table = distances_to(space.neighbours, mask, costs, 1)
        track = paths._dive(space.neighbours, start, 0, costs, Reservations(others, 0), None, table)
        dived += track is not None
    assert 10 < dived < len(cases)  # both the dive and the search give the tracks here
    without_dive = [searched(s, g, o, dive=False) for s, g, o in cases]
    assert [None if t is None else (t.start, t.cells) for t in found] == [
        None if t is None else (t.start, t.cells) for t in without_dive
    ]
    assert sum(t is not None for t in found) > 40


def test_first_taken_is_the_first_tick_another_robot_stands_on_the_cell():
    passing = Track(0, [at(1, 0), at(1, 1), at(1, 2), at(1, 3)])
    staying = Track(0, [at(0, 2), at(1, 2)])
    reservations = Reservations([passing, staying], 0)
    assert reservations.first_taken(at(1, 1), 0) == 1
    assert reservations.first_taken(at(1, 1), 2) == paths.FOREVER
    assert reservations.first_taken(at(1, 2), 0) == 1  # held from tick 1 on
    assert reservations.first_taken(at(1, 3), 0) == 3


def space_time_search(seed: int) -> tuple:
    """A grid with random walkable cells, other robots' tracks over them from random ticks,
    a start with goals of random costs, a move duration and a budget (hypothesis draws the
    seed: many cheap cases)."""
    rng = random.Random(seed)
    space = Workspace(rng.randint(1, 6), rng.randint(1, 6), frozenset())
    mask = bytes(rng.choice((0, 1, 1, 1)) for _ in range(space.size))
    free = [cell for cell in range(space.size) if mask[cell]] or [0]
    adjacent = [tuple(nb for nb in around if mask[nb]) for around in space.neighbours]
    now = rng.randint(0, 4)
    others = []
    for _ in range(rng.randint(0, 3)):
        route = [rng.choice(free)]
        for _ in range(rng.randint(0, 8)):
            route.append(rng.choice((*adjacent[route[-1]], route[-1])))
        others.append(Track(rng.randint(0, now + 3), route))
    start = rng.choice(free)
    goals = {cell: rng.choice((0, 0, 1, 3)) for cell in rng.sample(free, min(3, len(free)))}
    move_ticks = rng.choice((1, 1, 2))
    budget = rng.choice((None, None, 3, 10, 50))
    return adjacent, mask, start, now, goals, Reservations(others, now), move_ticks, budget


@settings(max_examples=400, deadline=None)
@given(st.integers(0, 2**32))
def test_the_compiled_search_finds_the_python_search_own_track(compiled, seed):
    adjacent, mask, start, now, goals, reservations, move_ticks, budget = space_time_search(seed)
    table = distances_to(adjacent, mask, goals, move_ticks)
    assume(start in table)
    expected, settled = paths._find_track(
        adjacent, start, now, goals, reservations, move_ticks, budget, table
    )
    track, compiled_settled = paths.find_track(
        adjacent, mask, start, now, goals, reservations, move_ticks, budget, table
    )
    assert compiled_settled == settled
    assert (track and (track.start, track.cells)) == (expected and (expected.start, expected.cells))


def test_find_track_uses_the_compiled_search(compiled):
    assert paths._searches is compiled


def test_the_compiled_search_refuses_a_start_without_an_estimate(compiled):
    reservations = Reservations([], 0)
    with pytest.raises(KeyError, match="no estimate"):
        compiled.search(NB, at(1, 0), 0, {at(1, 4): 0}, {}, {}, {}, 0, 1, -1, {})
    with pytest.raises(ValueError, match="move_ticks"):
        compiled.search(NB, at(1, 0), 0, {}, reservations.at, {}, {}, 0, 0, -1, {at(1, 0): 1})


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32))
def test_the_compiled_reservations_are_the_python_ones(compiled, seed):
    # Tracks starting before, at and after ``now``, over shared cells: the same tables in the
    # same order (the searches iterate none of them, but equal means equal).
    rng = random.Random(seed)
    now = rng.randint(0, 12)
    tracks = [
        Track(rng.randint(0, 10), [rng.randint(0, 20) for _ in range(rng.randint(1, 10))])
        for _ in range(rng.randint(0, 4))
    ]
    python = paths._reserve(tracks, now)
    from_c = compiled.reserve(tracks, now)
    assert [list(table.items()) for table in from_c[:3]] == [
        list(table.items()) for table in python[:3]
    ]
    assert from_c[3] == python[3]
    reservations = Reservations(tracks, now)
    assert (reservations.at, reservations.horizon) == (python[0], python[3])


def test_the_compiled_reservations_refuse_a_track_without_cells(compiled):
    class Empty:
        start, end, cells = 0, -1, []

    with pytest.raises(ValueError, match="at least one cell"):
        compiled.reserve([Empty()], 0)
    with pytest.raises(AttributeError):
        compiled.reserve([object()], 0)
