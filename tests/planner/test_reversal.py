"""Plans made backwards: GLC's plan of G -> S0, reversed, validates from S0 to G, with its cost
on a tiny map checked by hand."""

from __future__ import annotations

from tilebots.planner.move import Move
from tilebots.planner.plan import Plan
from tilebots.planner.registry import make_planner
from tilebots.planner.reversal import backwards, reversed_plan
from tilebots.planner.termination import Never
from tilebots.planner.validator import validate_plan

from tests.conftest import make_problem
from tests.executor.instances import random_instance


def test_a_reversed_move_goes_back():
    problem = make_problem("sbbg")
    at = problem.workspace.index
    back = Plan((Move(at((0, 3)), at((0, 0))),))  # G -> S0: the tile at (0, 3) back to (0, 0)
    forward = reversed_plan(back)
    assert forward.moves == (Move(at((0, 0)), at((0, 3))),)
    check = validate_plan(problem, forward)
    assert (
        check.valid and check.cost.total == 3
    )  # carried from (0, 0) over (0, 1), (0, 2) to (0, 3)


def test_reversed_glc_plans_validate():
    checked = 0
    for seed in range(12):
        problem, _ = random_instance(seed)
        result = make_planner("glc").solve(backwards(problem), Never())
        if result.plan is None:
            continue
        check = validate_plan(problem, reversed_plan(result.plan))
        assert check.valid, (seed, check.message)
        checked += 1
    assert checked >= 8
