"""Where the robots of a schedule wait and why (bench/waits.py), on a hand-made schedule."""

from __future__ import annotations

from tilebots.bench.waits import waits_of
from tilebots.executor.core.records import Assignment
from tilebots.executor.core.schedule import Schedule
from tilebots.robots.model import UNIT_DURATIONS, Action, ActionKind, Durations

#   ss.      robot 0 on (1, 0) picks the tile (0, 0) and puts it back, twice;
#   sss      robot 1 stands on (1, 1) all along (4 tile neighbours: not narrow),
#   .s.      robot 0's stand (1, 0) has 2 tile neighbours (narrow), 1 while (0, 0) is up.
TILES = {(0, 0), (0, 1), (1, 0), (1, 1), (1, 2), (2, 1)}
PICK = Action(0, ActionKind.PICK, (0, 0))
PLACE = Action(0, ActionKind.PLACE, (0, 0))
WAIT = Action.wait(0)
ROBOT_0 = [WAIT, PICK, WAIT, PLACE, WAIT, PICK, PLACE, WAIT]
SCHEDULE = Schedule("plus", ((1, 0), (1, 1)), tuple((action, Action.wait(1)) for action in ROBOT_0))


def test_every_robot_tick_has_its_kind():
    waits = waits_of(SCHEDULE, TILES, UNIT_DURATIONS)
    assert dict(waits.ticks) == {
        "work": 4,
        "unstarted": 1,
        "carrying": 1,
        "fetching": 1,
        "done": 1,
        "parked": 8,
    }
    assert waits.total == 16 and waits.share("parked") == 0.5
    assert waits.narrow == 4 and waits.narrow_share == 4 / 12


def test_the_waits_of_a_longer_action_are_work():
    # With picks of 2 ticks the wait before each pick is part of it.
    waits = waits_of(SCHEDULE, TILES, Durations(pick=2))
    assert waits.ticks["work"] == 6 and waits.ticks["unstarted"] == 0
    assert waits.ticks["fetching"] == 0 and waits.ticks["carrying"] == 1


def test_waits_add_up():
    one = waits_of(SCHEDULE, TILES, UNIT_DURATIONS)
    both = one + one
    assert both.total == 32 and both.narrow == 8 and both.ticks["done"] == 2


def test_assignments_tell_idle_from_fetching():
    # Robot 0 got its first task at tick 1 and its second only at tick 6 (its 6th tick):
    # tick 1 waits with the task (fetching), tick 5 waits without one (idle).
    given = (Assignment(1, 0, 0, (0, 0), (0, 0)), Assignment(6, 0, 1, (0, 0), (0, 0)))
    waits = waits_of(SCHEDULE, TILES, UNIT_DURATIONS, given)
    assert waits.ticks["fetching"] == 1 and waits.ticks["idle"] == 1
    assert waits.ticks["unstarted"] == 0
    # Given at tick 2 (the pick's tick), the first wait had no task yet.
    late = (Assignment(2, 0, 0, (0, 0), (0, 0)), Assignment(5, 0, 1, (0, 0), (0, 0)))
    waits = waits_of(SCHEDULE, TILES, UNIT_DURATIONS, late)
    assert waits.ticks["unstarted"] == 1 and waits.ticks["fetching"] == 1
    assert waits.ticks["idle"] == 0
