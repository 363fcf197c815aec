"""Bad robots and bad plans are refused before any tick, each with a one-line message; chosen
starts are distinct start tiles."""

from __future__ import annotations

import pytest
from tilebots.executor.core.tasks import tasks_of
from tilebots.executor.driving import execute
from tilebots.executor.planning import plan_schedule
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.settings import ExecutionSettings
from tilebots.executor.starts import choose_starts, spread_starts
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan

from tests.conftest import make_problem

ROW = "ssbgg"


def row_plan(problem) -> Plan:
    ws = problem.workspace
    return Plan(
        (
            Move(ws.index((0, 0)), ws.index((0, 3))),
            Move(ws.index((0, 1)), ws.index((0, 4))),
        )
    )


@pytest.mark.parametrize(
    ("robots", "starts", "message"),
    [
        (0, None, "robots: expected at least 1 robot, found 0"),
        (
            3,
            None,
            "robots: 3 robots are more than the structure can hold: it has n = 3 tiles, so at "
            "most n - 1 = 2 robots while tiles move",
        ),
        (1, ((0, 3),), "robot 0: start [0, 3] is not a start tile"),
        (1, ((5, 5),), "robot 0: start [5, 5] is not a start tile"),
        (2, ((0, 1), (0, 1)), "robot 1: start [0, 1] is robot 0's start as well"),
        (2, ((0, 1),), "starts: 1 start cells given for 2 robots"),
    ],
)
def test_impossible_robots_are_refused(robots, starts, message):
    problem = make_problem(ROW)
    seen = []
    result = execute(problem, row_plan(problem), ExecutionSettings(robots, starts), [seen.append])
    assert result.status is ExecutionStatus.REFUSED
    assert result.message == message and result.schedule is None
    assert seen == []  # no tick was executed


def test_an_invalid_plan_is_refused():
    problem = make_problem(ROW)
    ws = problem.workspace
    bad = Plan((Move(ws.index((0, 1)), ws.index((0, 3))),))
    result = plan_schedule(problem, bad)
    assert result.status is ExecutionStatus.INVALID_PLAN
    assert result.message.startswith("invalid plan: move 0 (pickup [0, 1], dropoff [0, 3]): rule 1")


def test_an_empty_plan_takes_no_tick_and_lets_every_tile_hold_a_robot():
    problem = make_problem("bb")
    result = plan_schedule(problem, Plan(()), ExecutionSettings(robots=2))
    assert result.status is ExecutionStatus.FINISHED
    assert result.schedule.makespan == 0 and set(result.starts) == {(0, 0), (0, 1)}
    refused = plan_schedule(problem, Plan(()), ExecutionSettings(robots=3))
    assert refused.status is ExecutionStatus.REFUSED
    assert "so at most n = 2 robots" in refused.message


def test_chosen_starts_are_distinct_start_tiles_off_the_first_pickups():
    problem = make_problem(
        """
        bbbs.
        bbbbg
        bbbbb
        """
    )
    ws = problem.workspace
    plan = Plan((Move(ws.index((0, 3)), ws.index((1, 4))),))
    tasks = tasks_of(plan.moves)
    for chooser in (choose_starts, spread_starts):
        starts = chooser(problem, 4, tasks)
        assert len(set(starts)) == 4 and all(c in problem.start for c in starts)
        assert ws.index((0, 3)) not in starts
    # The first robot starts next to the first pickup; spread robots start apart.
    assert ws.cell(choose_starts(problem, 1, tasks)[0]) in {(0, 2), (1, 3)}
    first, second = spread_starts(problem, 2, tasks)
    assert abs(ws.cell(first)[1] - ws.cell(second)[1]) >= 1
