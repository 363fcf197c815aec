"""Property test: several robots are never slower than fewer where the others can be parked.

For random small instances (the families of test_property.py) and 1 to 4 robots, every
schedule passes the independent checker, and the K-robot makespan is at most the J-robot
makespan (J < K) whenever the J-robot schedule leaves ``K - J`` start tiles that it never
stands on and no move picks: robots parked there from the start bar nothing (docs/executor.md,
"Never slower"). That condition is read off the J-robot schedule here, independently of the
executor's parking search, which also finds parkings that need the robots to move. The order
the robots executed the moves in (reordered or not) is a valid plan that ends at the goal."""

from __future__ import annotations

from collections import Counter

from hypothesis import given, settings
from hypothesis import strategies as st
from tilebots.executor.execution import ExecutionSettings, ExecutionStatus, plan_schedules
from tilebots.planner.validator import validate_plan
from tilebots.robots.model import ActionKind

from tests.executor.checker import problems_of
from tests.executor.test_property import FAMILIES


def idle_tiles(problem, plan, schedule) -> int:
    """Start tiles the schedule's robots never stand on and no move picks."""
    ws = problem.workspace
    used = {ws.index(c) for c in schedule.starts}
    used |= {ws.index(a.cell) for t in schedule.ticks for a in t if a.kind is ActionKind.MOVE}
    used |= {m.pickup for m in plan.moves}
    return sum(c not in used for c in problem.start.cells)


@settings(max_examples=12, deadline=None, derandomize=True, database=None)
@given(family=st.sampled_from(sorted(FAMILIES)), seed=st.integers(0, 10**6))
def test_more_robots_are_never_slower_than_fewer_where_the_others_fit_aside(family, seed):
    problem, plan = FAMILIES[family](seed)
    counts = [k for k in (1, 2, 3, 4) if k <= max(problem.n - 1, 1)]
    results = plan_schedules(problem, plan, counts, ExecutionSettings())
    assert results[1].schedule is not None
    # room[j]: start tiles the j-robot schedule leaves to robots parked from the start.
    room = {}
    for robots, result in results.items():
        if result.status is ExecutionStatus.BLOCKED:
            assert idle_tiles(problem, plan, results[1].schedule) < robots - 1, result.message
            continue
        assert result.status is ExecutionStatus.FINISHED, result.message
        assert problems_of(problem, result.schedule) == []
        assert Counter(result.executed.moves) == Counter(plan.moves)
        assert validate_plan(problem, result.executed).valid
        for fewer, tiles in room.items():
            if tiles >= robots - fewer:
                assert result.schedule.makespan <= results[fewer].schedule.makespan, (
                    robots,
                    fewer,
                )
        room[robots] = idle_tiles(problem, plan, result.schedule)
