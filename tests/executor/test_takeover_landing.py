"""The tiles in flight landed after a robot was lost, on a tiny line of tiles: a carrier that
can reach its dropoff walks there and places; one the lost robot bars from it puts its tile
down beside it; a relay tile no one can take on stays where it rests. Every landing's ticks
replayed by the tick rules from the situation, the lost robot waiting."""

from __future__ import annotations

from tilebots.executor.check.rules import TickRules, World
from tilebots.executor.joint.search import Situation
from tilebots.executor.takeover_landing import land
from tilebots.planner.configuration import cells_of
from tilebots.planner.workspace import Workspace
from tilebots.robots.model import ActionKind, Durations, RobotState

# Three rows of five free cells; the tiles are the middle row.
WORKSPACE = Workspace(3, 5, frozenset())
LINE = sum(1 << WORKSPACE.index((1, c)) for c in range(5))


def at(row: int, col: int) -> int:
    return WORKSPACE.index((row, col))


def situation(cells, carrying, dropoffs=(), resting=(), extra=()) -> Situation:
    tiles = LINE | sum(1 << at(*c) for c in extra)
    return Situation(
        tuple(at(*c) for c in cells),
        tuple(carrying),
        (0,) * len(cells),
        tiles,
        (),
        sum(1 << at(*c) for c in dropoffs),
        sum(1 << at(*c) for c in resting),
    )


def replayed(start: Situation, ticks) -> World:
    """The ticks replayed by the tick rules from ``start``: the world after them."""
    cell = WORKSPACE.cell
    robots = tuple(
        RobotState(r, cell(c), k)
        for r, (c, k) in enumerate(zip(start.cells, start.carrying, strict=True))
    )
    tiles = frozenset(cell(c) for c in cells_of(start.tiles))
    rules = TickRules(World(3, 5, frozenset(), tiles, robots))
    for index, tick in enumerate(ticks):
        rules.apply(index + 1, tick, False)
    return rules.world()


def test_a_carrier_that_can_reach_its_dropoff_places_there():
    start = situation([(1, 0), (1, 4)], [True, False], dropoffs=[(0, 1)])
    landing = land(WORKSPACE, start, frozenset({1}), Durations(), 1_000)
    assert landing.landed and landing.situation.dropoffs == 0
    assert not any(landing.situation.carrying)
    world = replayed(start, landing.ticks)
    assert (0, 1) in world.tiles
    assert all(tick[1].kind is ActionKind.WAIT for tick in landing.ticks)


def test_a_carrier_the_lost_robot_bars_puts_its_tile_down_beside_it():
    # Robot 1, lost on (1,2), stands between robot 0 and the dropoff (0,4).
    start = situation([(1, 0), (1, 2)], [True, False], dropoffs=[(0, 4)])
    landing = land(WORKSPACE, start, frozenset({1}), Durations(), 1_000)
    assert landing.landed and landing.situation.dropoffs == 0
    assert [(a.kind, a.cell) for tick in landing.ticks for a in tick if a.robot == 0] == [
        (ActionKind.PLACE, (0, 0))
    ]
    world = replayed(start, landing.ticks)
    assert (0, 0) in world.tiles and (0, 4) not in world.tiles
    assert not any(r.carrying for r in world.robots)


def test_a_relay_tile_no_one_can_take_on_stays_where_it_rests():
    # The relay tile (0,0) rests for the dropoff (0,4); robot 0, beside it, is the only one
    # free, and robot 1 (lost) bars the way.
    start = situation([(1, 0), (1, 2)], [False, False], [(0, 4)], [(0, 0)], [(0, 0)])
    landing = land(WORKSPACE, start, frozenset({1}), Durations(), 1_000)
    assert landing.landed and landing.ticks == ()
    assert landing.situation.dropoffs == 0 and landing.situation.resting == 0
    assert landing.situation.tiles == start.tiles
