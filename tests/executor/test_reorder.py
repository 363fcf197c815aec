"""Reordering: a list-scheduled and a spread-out order of the plan's moves are valid plans with
the same goal, and what the robots executed is recorded as a valid plan too."""

from __future__ import annotations

from collections import Counter
from dataclasses import replace

import pytest
from tilebots.executor.improve.reorder import scheduled_order, spread_order
from tilebots.executor.planning import plan_schedule
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan
from tilebots.planner.validator import validate_plan
from tilebots.robots.model import Durations

from tests.conftest import make_problem
from tests.executor.helpers import WIDE, plan_of, problem_of
from tests.executor.instances import block_instance


def test_moves_far_apart_are_interleaved():
    problem = make_problem(WIDE)
    at = problem.workspace.index
    moves = (
        Move(at((0, 1)), at((0, 0))),
        Move(at((0, 2)), at((0, 1))),
        Move(at((0, 10)), at((0, 11))),
    )
    assert spread_order(problem.start, moves, robots=2, window=4) == (0, 2, 1)


def test_each_robot_is_given_the_moves_near_it_first():
    # Robot 0 stands at the left end, robot 1 at the right: while robot 0 does the first left
    # move, robot 1 takes the right move rather than the second left one.
    problem = make_problem(WIDE)
    at = problem.workspace.index
    moves = (
        Move(at((0, 1)), at((0, 0))),
        Move(at((0, 3)), at((0, 1))),
        Move(at((0, 10)), at((0, 11))),
    )
    starts = (at((1, 0)), at((1, 11)))
    order = scheduled_order(problem.start, moves, starts, Durations(), window=4)
    assert order == (0, 2, 1)
    goal = problem.start
    for move in moves:
        goal = goal.moved(move.pickup, move.dropoff)
    reordered = Plan(tuple(moves[i] for i in order))
    assert validate_plan(replace(problem, goal=goal), reordered).valid
    # One robot: the next move is the nearest to where the last one ended.
    alone = scheduled_order(problem.start, moves, starts[:1], Durations(), window=4)
    assert alone == (0, 1, 2)


@pytest.mark.parametrize("seed", range(6))
def test_reordered_moves_are_a_valid_plan_with_the_same_goal(seed):
    problem, plan = block_instance(seed, moves=8)
    starts = sorted(problem.start.cells)
    for robots in (2, 3, 4):
        for order in (
            scheduled_order(problem.start, plan.moves, starts[:robots], Durations(), 4 * robots),
            spread_order(problem.start, plan.moves, robots, 2 * robots + 2),
        ):
            assert sorted(order) == list(range(len(plan.moves)))
            assert validate_plan(problem, Plan(tuple(plan.moves[i] for i in order))).valid


def test_the_executed_order_is_recorded_and_passes_the_validator():
    # gen1: the list-scheduled order is faster for two robots, so the executed order differs.
    problem = problem_of("gen1")
    plan = plan_of(problem, "gen1")
    result = plan_schedule(problem, plan, ExecutionSettings(robots=2))
    assert result.finished and result.executed is not None
    assert result.executed.moves != plan.moves
    assert Counter(result.executed.moves) == Counter(plan.moves)
    assert validate_plan(problem, result.executed).valid
