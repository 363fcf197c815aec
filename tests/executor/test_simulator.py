"""The simulator's rule check: every broken rule is named with its tick and robot, the same
by one step and by a whole replay (which checks without building a world per tick)."""

from __future__ import annotations

import re

import pytest
from tilebots.executor.check.replay import replay
from tilebots.executor.check.rules import ScheduleViolation, start_world, step
from tilebots.executor.core.schedule import Schedule
from tilebots.robots.model import Action, ActionKind

LINE = frozenset({(0, 0), (0, 1), (0, 2), (0, 3)})
"""Four tiles in a row, on a map 2 x 5 without obstacles."""


def move(robot, cell):
    return Action(robot, ActionKind.MOVE, cell)


def pick(robot, cell):
    return Action(robot, ActionKind.PICK, cell)


def place(robot, cell):
    return Action(robot, ActionKind.PLACE, cell)


def wait(robot):
    return Action.wait(robot)


BROKEN = [
    # (ticks before, the tick that breaks a rule, its message)
    ((), (move(0, (0, 2)), wait(1)), "tick 1: robot 0: move [0, 2]: not edge-adjacent"),
    ((), (move(0, (1, 0)), wait(1)), "tick 1: robot 0: move [1, 0]: no tile there"),
    ((), (pick(0, (1, 0)), wait(1)), "tick 1: robot 0: pick [1, 0]: no free tile to pick"),
    (
        ((wait(0), move(1, (0, 2))), (wait(0), move(1, (0, 1)))),
        (pick(0, (0, 1)), wait(1)),
        "tick 3: robot 0: pick [0, 1]: no free tile to pick",  # robot 1 stands on it
    ),
    ((), (place(0, (1, 0)), wait(1)), "tick 1: robot 0: place [1, 0]: carries no tile"),
    (
        ((move(0, (0, 1)), move(1, (0, 2))), (wait(0), pick(1, (0, 3)))),
        (wait(0), pick(1, (0, 3))),
        "tick 3: robot 1: pick [0, 3]: already carries a tile",
    ),
    (
        ((move(0, (0, 1)), move(1, (0, 2))), (wait(0), pick(1, (0, 3)))),
        (wait(0), place(1, (0, 1))),
        "tick 3: robot 1: place [0, 1]: the cell is not free",
    ),
    (
        ((move(0, (0, 1)),),),
        (move(0, (0, 2)), move(1, (0, 2))),
        "tick 2: two robots share a cell",
    ),
    (
        ((move(0, (0, 1)), move(1, (0, 2))),),
        (move(0, (0, 2)), move(1, (0, 1))),
        "tick 2: robots 0 and 1 swap cells",
    ),
    (
        ((wait(0), move(1, (0, 2))),),
        (move(0, (0, 1)), pick(1, (0, 1))),
        "tick 2: robot 0 ends off the tiles",
    ),
    (
        ((wait(0), move(1, (0, 2))),),
        (pick(0, (0, 1)), wait(1)),
        "tick 2: the tiles come apart after the picks",
    ),
]


@pytest.mark.parametrize(("before", "breaking", "message"), BROKEN)
def test_every_broken_rule_is_named_alike_by_a_step_and_a_replay(before, breaking, message):
    world = start_world(2, 5, frozenset(), LINE, ((0, 0), (0, 3)))
    for tick, actions in enumerate(before, start=1):
        world = step(world, tick, actions)
    with pytest.raises(ScheduleViolation, match=re.escape(message)):
        step(world, len(before) + 1, breaking)
    schedule = Schedule("line", ((0, 0), (0, 3)), (*before, breaking))
    start = start_world(2, 5, frozenset(), LINE, ((0, 0), (0, 3)))
    with pytest.raises(ScheduleViolation, match=re.escape(message)):
        replay(start, schedule, LINE)


def test_a_replay_ends_where_the_steps_end():
    # Robot 1 carries the end tile of the line to the cell below its neighbour.
    ticks = (
        (wait(0), move(1, (0, 2))),
        (move(0, (0, 1)), pick(1, (0, 3))),
        (wait(0), place(1, (1, 2))),
    )
    starts = ((0, 0), (0, 3))
    world = start_world(2, 5, frozenset(), LINE, starts)
    for tick, actions in enumerate(ticks, start=1):
        world = step(world, tick, actions)
    goal = LINE - {(0, 3)} | {(1, 2)}
    fresh = start_world(2, 5, frozenset(), LINE, starts)
    replayed = replay(fresh, Schedule("line", starts, ticks), goal)
    assert replayed == world and world.tiles == goal
    assert [(r.cell, r.carrying) for r in world.robots] == [((0, 1), False), ((0, 2), False)]
    with pytest.raises(ScheduleViolation, match="after tick 2: 1 goal cells are empty, a robot"):
        replay(fresh, Schedule("line", starts, ticks[:2]), goal)


def test_a_tick_out_of_robot_order_or_leaving_a_robot_out_is_read_by_robot():
    starts = ((0, 0), (0, 3))
    in_order = ((wait(0), move(1, (0, 2))), (move(0, (0, 1)), wait(1)))
    loose = ((move(1, (0, 2)), wait(0)), (move(0, (0, 1)),))
    ends = [
        replay(start_world(2, 5, frozenset(), LINE, starts), Schedule("line", starts, t), LINE)
        for t in (in_order, loose)
    ]
    assert ends[0] == ends[1]
    assert [r.cell for r in ends[0].robots] == [(0, 1), (0, 2)]


def test_a_swap_is_named_by_the_two_robots_that_swap_while_a_third_moves():
    starts = ((0, 0), (0, 2), (0, 3))
    swap = ((move(0, (0, 1)), move(1, (0, 3)), move(2, (0, 2))),)
    start = start_world(2, 5, frozenset(), LINE, starts)
    with pytest.raises(ScheduleViolation, match=re.escape("tick 1: robots 1 and 2 swap cells")):
        replay(start, Schedule("line", starts, swap), LINE)
    # Moving on into cells just left is no swap: the three robots shift along the line.
    shift = ((wait(0), move(1, (0, 1)), move(2, (0, 2))),)
    ended = replay(start, Schedule("line", starts, shift), LINE)
    assert [r.cell for r in ended.robots] == [(0, 0), (0, 1), (0, 2)]
