"""The shared exact search (planner/astar.py) on a tiny inline map against its hand-computed
optimum: with and without a heuristic, a finish after the goal, an upper bound, allowed
cells, the state cap and the termination condition."""

from __future__ import annotations

import pytest
from tilebots.planner.astar import SearchBudget, SearchStatus, SearchTask, search
from tilebots.planner.bounds import RemainingCostBound
from tilebots.planner.configuration import tile_distances
from tilebots.planner.move import Move
from tilebots.planner.problem import Problem
from tilebots.planner.termination import (
    AsOf,
    MaxExpanded,
    MaxIterations,
    Never,
    Progress,
    StopReason,
)

from tests.conftest import make_problem

# ssbgg, cells 0..4: only (0,0) -> (0,3) is valid first (carry 3, the first pickup free),
# then only (0,1) -> (0,4) makes progress (walk 3 -> 1 is 2, carry 1 -> 4 is 3): total 8.
ROW = "ssbgg"
ROW_MOVES = (Move(0, 3), Move(1, 4))
PLENTY = SearchBudget(max_expanded=1_000, check_every=1)


def zero(bits: int, robot: int | None) -> int:
    return 0


def task(problem: Problem, **fields) -> SearchTask:
    return SearchTask(
        problem.workspace,
        problem.start.bits,
        problem.robot_start,
        problem.goal.bits,
        fields.pop("heuristic", zero),
        **fields,
    )


@pytest.mark.parametrize("bounded", [False, True])
@pytest.mark.parametrize(("robot", "optimum"), [(None, 8), ((0, 2), 10)])
def test_the_row_optimum_is_hand_computed(bounded, robot, optimum):
    # with the robot on (0,2) it first walks 2 to (0,0): 2 + 3 + 2 + 3
    problem = make_problem(ROW, robot)
    bound = RemainingCostBound(problem.workspace, problem.start, problem.goal)
    heuristic = bound.total if bounded else zero
    found = search(task(problem, heuristic=heuristic), PLENTY, Never())
    assert found.status is SearchStatus.FOUND and found.stop is StopReason.COMPLETED
    assert found.moves == ROW_MOVES and found.cost == optimum
    # the start and the state after (0,0) -> (0,3) are expanded, and without a heuristic also
    # the detour (0,3) -> (0,0) back to the start tiles with the robot on (0,0) (cost 6 or 8)
    assert found.expanded == (2 if bounded else 3) and found.configurations == 2


def test_a_finish_is_paid_after_the_goal_and_the_goal_is_still_expanded():
    problem = make_problem(ROW)
    walk = tile_distances(problem.workspace, problem.goal.bits, 3)
    bound = RemainingCostBound(problem.workspace, problem.start, problem.goal)
    finish = lambda at: walk.get(at, 0)  # noqa: E731
    found = search(task(problem, heuristic=bound.total, finish=finish), PLENTY, Never())
    # the last drop is (0,4) whichever order, one step from a next pickup on (0,3)
    assert found.status is SearchStatus.FOUND and found.cost == 8 + 1
    assert found.moves == ROW_MOVES
    # a goal state with a finish is a candidate end: it is expanded (one more than without a
    # finish) before its final entry is taken
    assert found.expanded == 3


@pytest.mark.parametrize(("upper", "status"), [(8, SearchStatus.EXHAUSTED), (9, None)])
def test_an_upper_bound_asks_for_strictly_cheaper(upper, status):
    found = search(task(make_problem(ROW), upper=upper), PLENTY, Never())
    assert found.status is (status or SearchStatus.FOUND)
    assert found.cost == (0 if status else 8)


def test_allowed_cells_restrict_the_moves():
    problem = make_problem(ROW)
    without_last = (1 << 4) - 1  # (0,4) may not be dropped on: the goal is out of reach
    found = search(task(problem, allowed=without_last), PLENTY, Never())
    assert found.status is SearchStatus.EXHAUSTED and found.moves == ()


def test_the_state_cap_and_the_termination_stop_the_search():
    problem = make_problem(ROW)
    capped = search(task(problem), SearchBudget(max_expanded=1, check_every=1), Never())
    assert capped.status is SearchStatus.CAPPED and capped.stop is StopReason.MAX_EXPANDED
    assert capped.expanded == 1 and not capped.status.finished
    seen: list[Progress] = []
    stopped = search(task(problem), PLENTY, MaxIterations(1), seen.append)
    assert stopped.status is SearchStatus.STOPPED and stopped.stop is StopReason.MAX_ITERATIONS
    # polled after the first expansion, before its successors are stored
    assert [(p.iterations, p.nodes, p.expanded) for p in seen] == [(1, 1, 1)]
    # polled only every check_every expansions: the goal comes first (after 2 expansions)
    bound = RemainingCostBound(problem.workspace, problem.start, problem.goal)
    rare = search(task(problem, heuristic=bound.total), SearchBudget(1_000, 3), MaxExpanded(1))
    assert rare.status is SearchStatus.FOUND and rare.status.finished and rare.expanded == 2


def test_an_owners_condition_ignores_the_searchs_counts():
    # the improver's MaxIterations counts windows: an expansion must not count as one
    owner = AsOf(MaxIterations(1), Progress(iterations=0))
    found = search(task(make_problem(ROW)), PLENTY, owner)
    assert found.status is SearchStatus.FOUND and found.cost == 8
