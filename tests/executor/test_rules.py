"""The tick rules (executor/check/rules.py): every broken rule is named with its tick and
robot, the same by one step and by a whole replay (which checks without building a world per
tick), and the independent checker rejects each one at the same tick for the same rule."""

from __future__ import annotations

import re
from typing import NamedTuple

import pytest
from tilebots.executor.check.replay import replay
from tilebots.executor.check.rules import ScheduleViolation, World, start_world, step
from tilebots.executor.core.schedule import Schedule
from tilebots.robots.model import Action, ActionKind, RobotState

from tests.executor.checker import check_schedule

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


STARTS = ((0, 0), (0, 3))
"""The robots' starts: the two ends of the line."""


class Broken(NamedTuple):
    """Ticks that keep every rule, then one that breaks one: the executor's message, and the
    words of the independent checker (tests/executor/checker.py) for the same rule. The robots
    start on ``starts``, those of ``carrying`` with a tile."""

    before: tuple
    breaking: tuple
    message: str
    says: str
    starts: tuple = STARTS
    carrying: frozenset = frozenset()


BROKEN = [
    Broken(
        (),
        (move(0, (0, 2)), wait(1)),
        "tick 1: robot 0: move [0, 2]: not edge-adjacent",
        "not adjacent",
    ),
    Broken(
        (),
        (move(0, (1, 0)), wait(1)),
        "tick 1: robot 0: move [1, 0]: no tile there",
        "moves off the tiles",
    ),
    Broken(
        (),
        (pick(0, (1, 0)), wait(1)),
        "tick 1: robot 0: pick [1, 0]: no free tile to pick",
        "bad pick",
    ),
    Broken(
        ((wait(0), move(1, (0, 2))), (wait(0), move(1, (0, 1)))),
        (pick(0, (0, 1)), wait(1)),
        "tick 3: robot 0: pick [0, 1]: no free tile to pick",  # robot 1 stands on it
        "bad pick",
    ),
    Broken(
        ((wait(0), move(1, (0, 2))),),
        (pick(0, (0, 1)), pick(1, (0, 1))),
        "tick 2: robot 1: pick [0, 1]: no free tile to pick",  # robot 0 picks it
        "double pick",
    ),
    Broken(
        (),
        (place(0, (1, 0)), wait(1)),
        "tick 1: robot 0: place [1, 0]: carries no tile",
        "bad place",
    ),
    Broken(
        ((move(0, (0, 1)), move(1, (0, 2))), (wait(0), pick(1, (0, 3)))),
        (wait(0), pick(1, (0, 3))),
        "tick 3: robot 1: pick [0, 3]: already carries a tile",
        "bad pick",
    ),
    Broken(
        ((move(0, (0, 1)), move(1, (0, 2))), (wait(0), pick(1, (0, 3)))),
        (wait(0), place(1, (0, 1))),
        "tick 3: robot 1: place [0, 1]: the cell is not free",
        "bad place",
    ),
    Broken(
        ((move(0, (0, 1)),),),
        (move(0, (0, 2)), move(1, (0, 2))),
        "tick 2: two robots share a cell",
        "two robots share a cell",
    ),
    Broken(
        ((move(0, (0, 1)), move(1, (0, 2))),),
        (move(0, (0, 2)), move(1, (0, 1))),
        "tick 2: robots 0 and 1 swap cells",
        "robots 0 and 1 swap",
    ),
    Broken(
        ((wait(0), move(1, (0, 2))),),
        (move(0, (0, 1)), pick(1, (0, 1))),
        "tick 2: robot 0 ends off the tiles",
        "robot 0 stands on no tile",
    ),
    Broken(
        ((wait(0), move(1, (0, 2))),),
        (pick(0, (0, 1)), wait(1)),
        "tick 2: the tiles come apart after the picks",
        "disconnected after picks",
    ),
    # A robot places beside the tile it stands on, which no pick of its tick can take: from a
    # world the rules built, a place always touches the ground. Only a world where a carrier
    # stands off the tiles (built by hand here; the checker sees a start off the tiles and a
    # place without a tile too) lets a place come loose: (1, 4) touches no tile of the line.
    Broken(
        (),
        (wait(0), place(1, (1, 4))),
        "tick 1: the tiles come apart at the end of the tick",
        "disconnected at the end",
        starts=((0, 0), (0, 4)),
        carrying=frozenset({1}),
    ),
]


def world_of(case: Broken) -> World:
    """The world before the first tick of ``case``."""
    if not case.carrying:
        return start_world(2, 5, frozenset(), LINE, case.starts)
    robots = tuple(RobotState(r, cell, r in case.carrying) for r, cell in enumerate(case.starts))
    return World(2, 5, frozenset(), LINE, robots)


@pytest.mark.parametrize("case", BROKEN, ids=lambda case: case.message)
def test_every_broken_rule_is_named_alike_by_a_step_and_a_replay(case):
    world = world_of(case)
    for tick, actions in enumerate(case.before, start=1):
        world = step(world, tick, actions)
    with pytest.raises(ScheduleViolation, match=re.escape(case.message)):
        step(world, len(case.before) + 1, case.breaking)
    schedule = Schedule("line", case.starts, (*case.before, case.breaking))
    with pytest.raises(ScheduleViolation, match=re.escape(case.message)):
        replay(world_of(case), schedule, LINE)


@pytest.mark.parametrize("case", BROKEN, ids=lambda case: case.message)
def test_the_independent_checker_rejects_every_broken_rule_at_its_tick(case):
    # The ticks before keep every rule for the checker too; the breaking one breaks the same.
    schedule = Schedule("line", case.starts, (*case.before, case.breaking))
    problems = check_schedule(schedule.to_json(), 2, 5, [], LINE, LINE)
    broken = len(case.before) + 1
    ticks = [int(p.split(":")[0].split()[1]) for p in problems if p.startswith("tick ")]
    assert ticks and min(ticks) == broken, problems
    assert any(p.startswith(f"tick {broken}: ") and case.says in p for p in problems), problems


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
