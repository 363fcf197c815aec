"""Following moves put off at no cost in ticks (executor/handover.py): the entering robot to
its next idle wait, or the leaving one forward from its last; where neither robot has slack,
the schedule stays; through the front door the makespan never changes."""

from __future__ import annotations

from dataclasses import replace

from tilebots.executor.check.rules import start_world
from tilebots.executor.core.records import Scheduling, SchedulingStatus
from tilebots.executor.dispatch.graph import build_graph
from tilebots.executor.handover import without_following
from tilebots.executor.planning import plan_schedule
from tilebots.executor.settings import ExecutionSettings
from tilebots.robots.model import UNIT_DURATIONS, Action, ActionKind, Durations

from tests.executor.checker import problems_of
from tests.executor.instances import paper_instance

# A row of four tiles and one below its left end.
TILES = frozenset({(0, 0), (0, 1), (0, 2), (0, 3), (1, 0)})
WAIT0, WAIT1 = Action.wait(0), Action.wait(1)


def move(robot: int, row: int, col: int) -> Action:
    return Action(robot, ActionKind.MOVE, (row, col))


def handed(starts, ticks, durations=UNIT_DURATIONS, tiles=TILES):
    world = start_world(2, 4, frozenset(), tiles, starts)
    scheduling = Scheduling(SchedulingStatus.FINISHED, ticks, (), "", 0)
    result, before, after = without_following(world, scheduling, durations)
    return result.ticks, before, after


def test_the_entering_robot_is_put_off_to_its_next_idle_wait():
    ticks = ((move(0, 0, 1), move(1, 0, 2)), (WAIT0, move(1, 0, 3)))
    assert handed(((0, 0), (0, 1)), ticks) == (
        ((WAIT0, move(1, 0, 2)), (move(0, 0, 1), move(1, 0, 3))), 1, 0)  # fmt: skip


def test_the_leaving_robot_is_brought_forward_from_its_last_idle_wait():
    ticks = ((move(0, 0, 0), WAIT1), (move(0, 0, 1), move(1, 0, 2)))
    assert handed(((1, 0), (0, 1)), ticks) == (
        ((move(0, 0, 0), move(1, 0, 2)), (move(0, 0, 1), WAIT1)), 1, 0)  # fmt: skip


def test_without_slack_or_where_a_wait_is_part_of_a_longer_action_the_schedule_stays():
    tight = ((move(0, 0, 1), move(1, 0, 2)),)
    assert handed(((0, 0), (0, 1)), tight) == (tight, 1, 1)
    # Robot 0's wait on tick 2 is the first tick of its two-tick pick on tick 3.
    slow = Durations(pick=2)
    tiles = frozenset({(0, 0), (0, 1), (0, 2), (0, 3), (1, 1), (1, 2)})
    pick = Action(0, ActionKind.PICK, (1, 1))
    ticks = ((move(0, 0, 1), move(1, 0, 2)), (WAIT0, move(1, 0, 3)), (pick, WAIT1))
    assert handed(((0, 0), (0, 1)), ticks, slow, tiles) == (ticks, 1, 1)


def test_through_the_front_door_the_makespan_stays_and_fewer_moves_are_serialised():
    problem, plan = paper_instance(1)
    settings = ExecutionSettings(robots=4)
    full = plan_schedule(problem, plan, settings)
    less = plan_schedule(problem, plan, replace(settings, without={"following"}))
    assert full.schedule.makespan == less.schedule.makespan
    assert build_graph(full.schedule).following < build_graph(less.schedule).following
    assert problems_of(problem, full.schedule) == []
