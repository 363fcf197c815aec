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
from tilebots.executor.planning import plan_schedule, plan_schedules
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan
from tilebots.planner.validator import validate_plan
from tilebots.robots.model import ActionKind

from tests.conftest import make_problem
from tests.executor.checker import problems_of
from tests.executor.instances import FAMILIES, bay_instance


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


# Four robots block each other (every attempt of the scheduler), yet the joint search finds a
# schedule faster than any for fewer robots, even where robots could be parked instead.
CROWDED_CORNER = """
.#.#sb
...bbb
.#.#bs
..#gg#
"""


def test_a_blocked_attempt_gets_its_joint_search_even_where_robots_could_be_parked():
    problem = make_problem(CROWDED_CORNER)
    at = problem.workspace.index
    pairs = [((0, 5), (3, 4)), ((1, 5), (0, 5)), ((2, 5), (1, 5)), ((0, 4), (3, 3))]
    pairs += [((1, 3), (0, 4)), ((0, 4), (1, 3))]
    plan = Plan(tuple(Move(at(p), at(d)) for p, d in pairs))
    fewer = plan_schedules(problem, plan, (1, 2, 3), ExecutionSettings())
    quickest = min(r.schedule.makespan for r in fewer.values())
    parked = plan_schedule(problem, plan, ExecutionSettings(robots=4, joint_budget=0))
    assert parked.status is ExecutionStatus.FINISHED and parked.schedule.makespan >= quickest
    result = plan_schedule(problem, plan, ExecutionSettings(robots=4))
    assert result.status is ExecutionStatus.FINISHED, result.message
    assert problems_of(problem, result.schedule) == []
    assert result.schedule.makespan < quickest
    assert result.parked == () and "fewer acting" not in result.message



def test_robots_are_parked_into_the_own_schedule_too_where_the_best_has_robots_parked():
    problem, plan = bay_instance()
    results = plan_schedules(problem, plan, (1, 2, 3, 4), ExecutionSettings())
    assert results[3].parked  # the three robots' best: one parked
    assert results[4].status is ExecutionStatus.FINISHED, results[4].message
    assert problems_of(problem, results[4].schedule) == []
    # With the schedules only as they are (no robots put off: "parking-timings"), the own
    # schedule is what saves ticks; with them, the best one serves as well (49 ticks).
    as_is = ExecutionSettings(without={"parking-timings"})
    own = plan_schedules(problem, plan, (1, 2, 3, 4), as_is)
    neither = ExecutionSettings(without={"parking-timings", "parking-into-own"})
    only_best = plan_schedules(problem, plan, (1, 2, 3, 4), neither)
    assert results[4].schedule.makespan < own[4].schedule.makespan < only_best[4].schedule.makespan
