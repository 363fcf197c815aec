"""The exact solver: hand-computed optima, budgets, infeasibility, agreement with a plain
uniform-cost search, and never worse than any other planner of the registry."""

from __future__ import annotations

import heapq

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.planner.bounds import carry_lower_bound, lower_bounds
from tilebots.planner.configuration import Configuration
from tilebots.planner.cost import step_cost
from tilebots.planner.exact import ExactSettings, OptimalPlanner
from tilebots.planner.interface import PlannerResult, PlannerStatus
from tilebots.planner.move import Move, check_move
from tilebots.planner.problem import Problem
from tilebots.planner.registry import PlannerOptions, make_planner, planner_names
from tilebots.planner.termination import MaxExpanded, MaxNodes, Never, StopReason
from tilebots.planner.validator import validate_plan

from tests.conftest import make_problem
from tests.planner.helpers import random_problem

ROW = "ssbgg"
GAP_ROW = "ss.gg"
CORNER = """
bs
bg
"""
AROUND_OBSTACLE = """
sbg
s#g
...
"""


def solve(problem: Problem, **settings) -> PlannerResult:
    return OptimalPlanner(ExactSettings(**settings)).solve(problem, Never())


def cells(problem: Problem, result: PlannerResult) -> list[tuple]:
    ws = problem.workspace
    return [(ws.cell(m.pickup), ws.cell(m.dropoff)) for m in result.plan.moves]


@pytest.mark.parametrize(
    ("text", "robot_start", "optimum", "moves"),
    [
        # Only (0,0) -> (0,3) is valid first (cost 3, first pickup free); then only
        # (0,1) -> (0,4) makes progress: walk 3 -> 1 is 2, carry 1 -> 4 is 3. Total 8.
        (ROW, None, 8, [((0, 0), (0, 3)), ((0, 1), (0, 4))]),
        # Same forced moves, but the robot first walks (0,2) -> (0,0): 2 + 3 + 2 + 3.
        (ROW, (0, 2), 10, [((0, 0), (0, 3)), ((0, 1), (0, 4))]),
        # A caterpillar: 0 -> 2 (carry 2), 1 -> 3 (walk 1, carry 2), 2 -> 4 (walk 1,
        # carry 2) = 8, and carry >= MWPM 6 plus pickup >= 2 (two column cuts) = 8.
        (GAP_ROW, None, 8, [((0, 0), (0, 2)), ((0, 1), (0, 3)), ((0, 2), (0, 4))]),
        # One step from (0,1) down to (1,1), the first pickup free.
        (CORNER, None, 1, [((0, 1), (1, 1))]),
        # The robot at (1,0) walks 2 to (0,1); picking (1,0) first (free) can only drop on
        # (1,1) and must come back: 3.
        (CORNER, (1, 0), 3, [((0, 1), (1, 1))]),
        # Around the obstacle: (1,0) -> (0,2) carried 3, walk 2 back to (0,0), carried 3 to
        # (1,2) = 8 = MWPM 6 + pickup 2 (the column cuts at 0|1 and 1|2 each need a walk).
        (AROUND_OBSTACLE, None, 8, [((1, 0), (0, 2)), ((0, 0), (1, 2))]),
    ],
)
def test_hand_computed_optima(text, robot_start, optimum, moves):
    problem = make_problem(text, robot_start)
    result = solve(problem)
    assert result.status is PlannerStatus.OPTIMAL
    assert result.cost.total == optimum == result.stats["optimum"]
    assert cells(problem, result) == moves
    check = validate_plan(problem, result.plan)
    assert check.valid and check.cost == result.cost
    assert result.stats["expanded"] >= 1 and result.stats["generated"] >= result.stats["expanded"]


def test_start_equal_to_goal_is_solved_by_no_moves():
    result = solve(make_problem("bb"))
    assert result.status is PlannerStatus.OPTIMAL
    assert result.plan.moves == () and result.cost.total == 0


@pytest.mark.parametrize("text", ["s.g", "sg", "s#\n.g"])
def test_one_tile_cannot_move(text):
    # n = 1: S - {P} is empty, so no dropoff touches it (rule 3); the space is exhausted.
    result = solve(make_problem(text))
    assert result.status is PlannerStatus.INFEASIBLE
    assert result.plan is None and result.cost is None
    assert "single tile" in result.message and result.stats["expanded"] == 0


def test_state_cap_reports_exceeded():
    problem = make_problem(GAP_ROW)
    result = solve(problem, max_expanded=1)
    assert result.status is PlannerStatus.EXCEEDED
    assert result.plan is None
    assert result.stats["expanded"] == 1
    assert result.message == "state cap reached: 1 expanded states (max_expanded 1)"
    registry = make_planner("optimal", PlannerOptions(max_expanded=2))
    assert registry.solve(problem, Never()).status is PlannerStatus.EXCEEDED
    assert registry.settings()["max_expanded"] == 2


def test_termination_condition_reports_exceeded():
    planner = OptimalPlanner(ExactSettings(check_every=1))
    seen = []
    result = planner.solve(make_problem(GAP_ROW), MaxExpanded(2), seen.append)
    assert result.status is PlannerStatus.EXCEEDED
    assert result.message == (
        "stopped by the termination condition (max_expanded) after 2 expanded states"
    )
    assert result.stop is StopReason.MAX_EXPANDED and result.stats["stop"] == "max_expanded"
    assert [p.expanded for p in seen] == [1, 2]


def reference_optimum(problem: Problem) -> int | None:
    """Plain uniform-cost search built on check_move and step_cost only: every pair of a
    tile and a free cell is tried, no heuristic, no move table."""
    ws = problem.workspace
    free = [i for i in range(ws.size) if ws.free[i]]
    start = (problem.start.bits, problem.robot_start)
    best = {start: 0}
    queue = [(0, 0, start)]
    count = 1
    while queue:
        g, _, state = heapq.heappop(queue)
        if g > best[state]:
            continue
        bits, robot = state
        if bits == problem.goal.bits:
            return g
        config = Configuration(ws, bits)
        for pickup in config.cells:
            for dropoff in free:
                move = Move(pickup, dropoff)
                if check_move(config, move) is not None:
                    continue
                d_p, d_d = step_cost(config, robot, move)
                following = ((bits & ~(1 << pickup)) | 1 << dropoff, dropoff)
                if g + d_p + d_d < best.get(following, 1 << 30):
                    best[following] = g + d_p + d_d
                    heapq.heappush(queue, (g + d_p + d_d, count, following))
                    count += 1
    return None


instances = st.builds(
    lambda side, n, density, seed, robot: (side, n, density, seed, robot),
    st.integers(3, 5),
    st.integers(2, 5),
    st.sampled_from([0.0, 0.15, 0.3]),
    st.integers(0, 10_000),
    st.integers(-1, 3),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances)
def test_optimum_matches_uniform_cost_search_and_bounds_hold(instance):
    problem = random_problem(*instance)
    result = solve(problem)
    assert result.status is PlannerStatus.OPTIMAL
    assert validate_plan(problem, result.plan).valid
    assert result.cost.total == reference_optimum(problem)
    bounds = lower_bounds(problem, problem.robot_start)
    assert bounds["lower_bound"] <= bounds["total_lower_bound"] <= result.cost.total
    # The carry bound holds for every valid plan, the optimal one included.
    assert bounds["lower_bound"] <= result.cost.carry


def other_planners() -> list[tuple[str, object, object]]:
    """Every registry planner but the exact one that imports now (RRT* on small budgets)."""
    found = []
    for name in planner_names():
        if name == "optimal":
            continue
        try:
            planner = make_planner(name, PlannerOptions(nodes=150, seed=1))
        except (ImportError, AttributeError):
            continue  # being written; the test compares with those that exist
        termination = MaxNodes(150) if name == "rrt*" else Never()
        found.append((name, planner, termination))
    return found


SMALL_MAPS = [
    GeneratorSettings(5, 5, 4, 0.0),
    GeneratorSettings(6, 6, 4, 0.2),
    GeneratorSettings(6, 6, 5, 0.1),
    GeneratorSettings(7, 7, 5, 0.3),
]


def test_never_above_any_other_planner():
    solved_by: dict[str, int] = {}
    for index, generator in enumerate(SMALL_MAPS):
        problem = Problem.from_map(generate(generator, index))
        optimum = solve(problem)
        assert optimum.status is PlannerStatus.OPTIMAL
        total = optimum.cost.total
        assert total >= lower_bounds(problem)["total_lower_bound"]
        for name, planner, termination in other_planners():
            result = planner.solve(problem, termination)
            if not result.status.solved:
                continue  # MWPMexpand may be stuck: it then has no cost to compare
            assert validate_plan(problem, result.plan).valid
            assert total <= result.cost.total, name
            assert carry_lower_bound(problem.start, problem.goal) <= result.cost.carry
            solved_by[name] = solved_by.get(name, 0) + 1
    # GLC is complete: when it exists, it solved every map and was compared on each.
    if "glc" in {name for name, _, _ in other_planners()}:
        assert solved_by["glc"] == len(SMALL_MAPS)
