"""The anytime improver (planner/improve.py), the chained planner ``best`` (planner/best.py)
and ``--improve``: costs never rise, plans stay valid, windows solved exactly agree with the
exact solver, the same seed gives the same plan, a time limit and a cancel are honoured."""

from __future__ import annotations

import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.planner.astar import SearchStatus
from tilebots.planner.best import BestPlanner, BestSettings, deadline
from tilebots.planner.exact import ExactSettings, OptimalPlanner
from tilebots.planner.improve import Improver, ImproverSettings, _Trace, grow
from tilebots.planner.interface import PlannerStatus
from tilebots.planner.iterated import glc_planner
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.planner.registry import PlannerOptions, make_planner
from tilebots.planner.termination import (
    Cancel,
    CancelToken,
    MaxIterations,
    Never,
    StopReason,
    TimeLimit,
)
from tilebots.planner.validator import validate_plan
from tilebots.planner.window import solve_window

from tests.conftest import make_problem
from tests.executor.instances import random_instance
from tests.planner.helpers import random_problem


def generated(seed: int, size: int = 30, n: int = 15, density: float = 0.3) -> Problem:
    settings = GeneratorSettings(height=size, width=size, n=n, obstacle_density=density)
    return Problem.from_map(generate(settings, seed))


SMALL = ImproverSettings(max_window=4, window_expanded=2_000)


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(seed=st.integers(0, 10**6), robot=st.booleans())
def test_the_improver_never_raises_a_cost_and_keeps_plans_valid(seed, robot):
    # random-walk plans (tests/executor/instances.py) are full of detours to remove
    problem, plan = random_instance(seed, moves=5)
    if robot:
        problem = problem.with_robot_start(problem.start.cells[0])
        plan = Plan(plan.moves, problem.robot_start)
    before = plan.cost(problem)
    result = Improver(SMALL).improve(problem, plan, MaxIterations(12))
    check = validate_plan(problem, result.plan)
    assert check.valid, check.message
    assert check.cost == result.cost and result.cost.total <= before.total
    assert result.plan.robot_start == plan.robot_start
    history = [cost for _, cost in result.stats["improve_history"]]
    assert history[0] == before.total and history[-1] == result.cost.total
    assert history == sorted(history, reverse=True)


def test_the_row_window_is_hand_computed():
    # ssbgg: (0,0)->(0,3) costs 0 + 3 with no robot; then (0,1)->(0,4) costs 2 + 3
    problem = make_problem("ssbgg")
    found = solve_window(problem.workspace, problem.start, None, problem.goal)
    assert found.status is SearchStatus.FOUND and found.cost == 8
    assert found.moves == (Move(0, 3), Move(1, 4))
    # the walk to a next pickup counts: with one at (0,3), the robot ends on (0,4) whichever
    # order (the last drop is always (0,4): (0,3) first leaves (0,1) the only leaf), one step
    after = solve_window(problem.workspace, problem.start, None, problem.goal, next_pickup=3)
    assert after.status is SearchStatus.FOUND and after.cost == 8 + 1
    # asking for less than the optimum proves that there is nothing cheaper
    none = solve_window(problem.workspace, problem.start, None, problem.goal, upper=8)
    assert none.status is SearchStatus.EXHAUSTED


@settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(
    st.tuples(
        st.integers(4, 6),
        st.integers(2, 5),
        st.sampled_from([0.0, 0.2]),
        st.integers(0, 10_000),
        st.integers(-1, 4),
    )
)
def test_a_window_over_the_whole_plan_is_the_exact_solvers_problem(instance):
    problem = random_problem(*instance)
    optimum = OptimalPlanner(ExactSettings(max_expanded=50_000)).solve(problem, Never())
    if optimum.status is not PlannerStatus.OPTIMAL:
        return  # too large for the reference: nothing to compare
    found = solve_window(
        problem.workspace, problem.start, problem.robot_start, problem.goal, max_expanded=10**6
    )
    assert found.status is SearchStatus.FOUND and found.cost == optimum.cost.total
    plan = Plan(found.moves, problem.robot_start)
    assert validate_plan(problem, plan).cost.total == found.cost


@pytest.mark.parametrize("seed", range(3))
def test_every_window_splices_exactly(seed):
    # every (i, j) of a random-walk plan, solved over all cells: never dearer than the moves
    # it replaces (their next pickup walk included), and the splice costs exactly that less
    problem, plan = random_instance(seed, moves=4)
    total = plan.cost(problem).total
    configs, robots, moves = [problem.start], [problem.robot_start], plan.moves
    for move in moves:
        configs.append(configs[-1].moved(move.pickup, move.dropoff))
        robots.append(move.dropoff)
    for i in range(len(moves)):
        for j in range(i + 1, len(moves) + 1):
            after = moves[j].pickup if j < len(moves) else None
            old = Plan(moves[:j], problem.robot_start).cost(problem).total - (
                Plan(moves[:i], problem.robot_start).cost(problem).total
            )
            if after is not None:
                walked = Plan(moves[: j + 1], problem.robot_start).cost(problem)
                old = walked.total - Plan(moves[:i], problem.robot_start).cost(problem).total
                old -= walked.carry - Plan(moves[:j], problem.robot_start).cost(problem).carry
            found = solve_window(
                problem.workspace, configs[i], robots[i], configs[j], after, max_expanded=10**6
            )
            assert found.status is SearchStatus.FOUND and found.cost <= old
            spliced = Plan(moves[:i] + found.moves + moves[j:], problem.robot_start)
            check = validate_plan(problem, spliced)
            assert check.valid and check.cost.total == total - old + found.cost
            # The improver's trace splices in the window and costs only what changed: the
            # same trace as one of the whole new plan.
            trace = _Trace(problem, moves)
            trace.splice(i, j, found.moves)
            fresh = _Trace(problem, spliced.moves)
            assert [c.bits for c in trace.configs] == [c.bits for c in fresh.configs]
            assert (trace.moves, trace.robots, trace.costs) == (
                fresh.moves, fresh.robots, fresh.costs
            )
            assert trace.total == check.cost.total


def test_same_seed_same_plan():
    problem = generated(seed=2, density=0.4)
    glc = glc_planner().solve(problem)
    runs = [
        Improver(ImproverSettings(seed=seed, window_expanded=500)).improve(
            problem, glc.plan, MaxIterations(40)
        )
        for seed in (7, 7, 8)
    ]
    assert runs[0].plan == runs[1].plan and runs[0].stats == {
        **runs[1].stats,
        "seconds": runs[0].stats["seconds"],
    }
    assert runs[0].cost.total < glc.cost.total and runs[2].cost.total <= glc.cost.total


def test_a_time_limit_and_a_cancel_are_honoured():
    problem = generated(seed=3, density=0.1)
    glc = glc_planner().solve(problem)
    slow = Improver(ImproverSettings(max_window=12, window_expanded=10**7, ring=3))
    began = time.perf_counter()
    result = slow.improve(problem, glc.plan, TimeLimit(0.3).started())
    # a window's search looks at the clock every 128 expansions: the margin is one such
    # stretch plus the final bookkeeping, generous here for a shared CPU
    assert time.perf_counter() - began < 0.3 + 1.5
    assert result.stop is StopReason.TIME and validate_plan(problem, result.plan).valid
    token = CancelToken()
    token.cancel()
    cancelled = slow.improve(problem, glc.plan, Cancel(token))
    assert cancelled.stop is StopReason.CANCELLED and cancelled.plan == glc.plan


def test_a_plan_at_the_bound_is_left_alone():
    problem = make_problem("ssbgg")
    plan = Plan((Move(0, 3), Move(1, 4)))
    result = Improver().improve(problem, plan, Never())
    assert result.status is PlannerStatus.OPTIMAL and result.stop is StopReason.BOUND_MET
    assert result.plan == plan and result.stats["windows"] == 0


def test_best_is_exact_on_small_maps_and_chains_on_large_ones():
    small = make_problem("bgb\nbsb")  # optimum 7, total bound 1: only the exact solver proves it
    result = make_planner("best").solve(small, TimeLimit(30.0))
    assert result.status is PlannerStatus.OPTIMAL and result.cost.total == 7
    assert result.stats["winner"] == "optimal"
    large = generated(seed=1, density=0.2)
    glc = glc_planner().solve(large)
    planner = BestPlanner(BestSettings(rrt_nodes=300, improver=SMALL))
    result = planner.solve(large, MaxIterations(30) | TimeLimit(60.0))
    stages = [stage["stage"] for stage in result.stats["stages"]]
    assert stages == ["glc", "mwpm", "rrt*", "improve"]
    assert result.status.solved and result.cost.total <= glc.cost.total
    assert validate_plan(large, result.plan).cost == result.cost


def test_best_gives_mwpm_its_share_and_rrt_only_small_instances():
    # mwpm_share 0: MWPMexpand's clock is out at once (timeout, no plan); rrt_max_n below n:
    # no RRT* stage; GLC's plan goes on to the improver.
    problem = generated(seed=1, density=0.2)
    glc = glc_planner().solve(problem)
    settings = BestSettings(mwpm_share=0.0, rrt_max_n=len(problem.start) - 1, improver=SMALL)
    result = BestPlanner(settings).solve(problem, MaxIterations(5) | TimeLimit(60.0))
    stages = {stage["stage"]: stage for stage in result.stats["stages"]}
    assert list(stages) == ["glc", "mwpm", "improve"]
    assert stages["mwpm"]["status"] == "timeout" and stages["mwpm"]["cost"] is None
    assert stages["glc"]["cost"] == glc.cost.total >= result.cost.total
    assert validate_plan(problem, result.plan).cost == result.cost
    with pytest.raises(ValueError, match="share"):
        BestSettings(mwpm_share=1.5)


def test_the_deadline_of_a_termination():
    clock = TimeLimit(5.0).started()
    assert deadline(clock | MaxIterations(3)) == clock.deadline
    assert deadline(MaxIterations(3)) == float("inf")


def test_improve_option_follows_any_planner():
    problem = generated(seed=4, density=0.5)
    glc = glc_planner().solve(problem)
    planner = make_planner("glc", PlannerOptions(improve=0.5))
    result = planner.solve(problem, Never())
    assert result.status.solved and result.cost.total <= glc.cost.total
    assert result.stats["improve"]["start_cost"] == glc.cost.total
    assert validate_plan(problem, result.plan).cost == result.cost
    with pytest.raises(ValueError, match="improvement time"):
        make_planner("glc", PlannerOptions(improve=-1.0))


def test_grow_adds_rings_of_free_cells():
    problem = make_problem("s#...\n.....\ng....")
    ws = problem.workspace
    one = grow(ws, 1 << ws.index((0, 0)), 1)
    assert one == 1 << ws.index((0, 0)) | 1 << ws.index((1, 0))


def test_rounds_widen_the_windows_until_the_plan_is_covered():
    # The detour (0,0)->(0,3), back, again, then (0,1)->(0,4) costs 14; one-move windows
    # cannot shorten it (each move is the cheapest way between its two ends), so the later
    # rounds widen them until a window spans the detour: 8, the total bound.
    problem = make_problem("ssbgg")
    detour = Plan((Move(0, 3), Move(3, 0), Move(0, 3), Move(1, 4)))
    assert detour.cost(problem).total == 14
    narrow = Improver(ImproverSettings(min_window=1, max_window=1))
    result = narrow.improve(problem, detour, Never())
    assert result.cost.total == 8 and result.stop is StopReason.BOUND_MET
    assert result.stats["widest"] > 1
