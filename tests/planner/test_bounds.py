"""Lower bounds: hand-computed values of each part, the validator's check of the total bound,
and soundness from every state along optimal plans of random instances."""

from __future__ import annotations

import random

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from tilebots.maps.generator import GenerationError, GeneratorSettings, generate
from tilebots.planner.bounds import (
    RemainingCostBound,
    StartBound,
    carry_lower_bound,
    lower_bounds,
    total_lower_bound,
)
from tilebots.planner.cost import step_cost
from tilebots.planner.exact import ExactSettings, OptimalPlanner
from tilebots.planner.interface import PlannerStatus
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan, PlanDocument
from tilebots.planner.problem import Problem
from tilebots.planner.termination import Never
from tilebots.planner.validator import ValidationStatus, validate_document, validate_plan

from tests.conftest import make_problem
from tests.planner.helpers import random_problem


def parts(problem: Problem, robot: int | None) -> tuple[int, int, int]:
    bound = RemainingCostBound(problem.workspace, problem.start, problem.goal)
    bits = problem.start.bits
    return bound.carry(bits), bound.pickup(bits, robot), bound.walk(bits, robot)


def test_row_shift_needs_two_pickup_steps():
    p = make_problem("ssbgg")
    # MWPM 3 + 3; columns: two tiles must cross the borders 1|2 and 2|3, so the robot walks
    # back over each once; the walk bound is MST {0, 1, 3, 4} = 1 + 2 + 1.
    assert parts(p, None) == (6, 2, 4)
    assert lower_bounds(p) == {"lower_bound": 6, "total_lower_bound": 8}


def test_robot_start_adds_the_walk_in():
    p = make_problem("ssbgg", robot_start=(0, 2))
    # Columns: tiles must leave {col <= j} 1, 2, 2, 1 times for j = 0..3; the robot starts
    # outside for j = 0, 1 and walks in first: 0 + 2 + 1 + 0 + 1. Walk: 1 to X, then MST 4.
    assert parts(p, p.robot_start) == (6, 4, 5)
    assert total_lower_bound(p, p.robot_start) == 10


def test_walk_bound_dominates_when_the_robot_starts_far_away():
    p = make_problem("gbbbbbb\n.s.....", robot_start=(0, 6))
    carry, pickup, walk = parts(p, p.robot_start)
    # Carry (1,1) -> (0,0) is 2; the robot first walks 6 cells to (1,1): walk bound 6 + 2.
    assert (carry, pickup, walk) == (2, 2, 8)
    assert total_lower_bound(p, p.robot_start) == 8
    result = OptimalPlanner(ExactSettings()).solve(p, Never())
    assert result.cost.total == 8


def test_start_equal_to_goal_bounds_are_zero():
    p = make_problem("bb", robot_start=(0, 1))
    assert parts(p, p.robot_start) == (0, 0, 0)


def test_validator_checks_the_claimed_total_bound():
    p = make_problem("ssbgg", name="row")
    plan = Plan((Move(0, 3), Move(1, 4)))
    document = PlanDocument.from_plan(p, plan, bounds=lower_bounds(p))
    assert document.cost["total_lower_bound"] == 8
    check = validate_document(p, document)
    assert check.valid and (check.lower_bound, check.total_lower_bound) == (6, 8)
    wrong = PlanDocument.from_plan(p, plan, bounds={"total_lower_bound": 7})
    check = validate_document(p, wrong)
    assert check.status is ValidationStatus.COST_MISMATCH
    assert check.message == "cost.total_lower_bound: the plan claims 7, the model gives 8"


instances = st.tuples(
    st.integers(4, 7),
    st.integers(2, 6),
    st.sampled_from([0.0, 0.2, 0.35]),
    st.integers(0, 10_000),
    st.integers(-1, 5),
)


@settings(max_examples=100, deadline=None)
@given(instances)
def test_bounds_hold_from_every_state_of_an_optimal_plan(instance):
    problem = random_problem(*instance)
    result = OptimalPlanner(ExactSettings(max_expanded=20_000)).solve(problem, Never())
    assume(result.status is PlannerStatus.OPTIMAL)
    assert validate_plan(problem, result.plan).valid
    bound = RemainingCostBound(problem.workspace, problem.start, problem.goal)
    # Replay backwards: the suffix of an optimal plan is an optimal plan from its state, so
    # no bound may exceed it, at any state, whatever the robot cell.
    states = []
    config, at = problem.start, problem.robot_start
    for move in result.plan.moves:
        states.append((config, at, sum(step_cost(config, at, move))))
        config, at = config.moved(move.pickup, move.dropoff), move.dropoff
    remaining = 0
    for config, at, step in reversed(states):
        remaining += step
        assert bound.total(config.bits, at) <= remaining
        assert bound.carry(config.bits) <= remaining
    assert remaining == result.cost.total
    assert lower_bounds(problem, problem.robot_start)["total_lower_bound"] <= remaining


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([5, 8, 13, 60]), st.sampled_from([0.0, 0.2, 0.35]))
def test_start_bound_equals_the_remaining_cost_bound_at_the_start(seed, side, density):
    # StartBound (vectorised, for large maps) gives the figure RemainingCostBound defines.
    n = 2 + seed % max(1, min(20, side * side // 6))
    try:
        tile_map = generate(GeneratorSettings(side, side + seed % 5, n, density), seed)
    except GenerationError:
        return
    problem = Problem.from_map(tile_map)
    reference = RemainingCostBound(problem.workspace, problem.start, problem.goal)
    fast = StartBound(problem)
    assert fast.carry == carry_lower_bound(problem.start, problem.goal)
    for robot in (None, *problem.start.cells[:3]):
        assert fast.total(robot) == reference.total(problem.start.bits, robot)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([4, 9, 30, 70]))
def test_bit_parallel_geodesics_equal_the_per_source_bfs(seed, side):
    tile_map = generate(GeneratorSettings(side, side, 2, 0.3), seed)
    workspace = Problem.from_map(tile_map).workspace
    rng = random.Random(seed)
    points = tuple(sorted(rng.sample(range(workspace.size), min(workspace.size, 70))))
    found = workspace.geodesic_among_by_bits(points, words=1)
    assert np.array_equal(found, workspace.geodesic_block(points, points))
