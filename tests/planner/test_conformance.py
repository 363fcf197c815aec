"""One conformance test for every planner in the registry: on the same small maps, a solved
plan passes the validator and its cost figures equal the validator's; an unsolved result has
an explicit status, no plan, and a reason."""

from __future__ import annotations

import pytest
from tilebots.planner.interface import PlannerStatus
from tilebots.planner.registry import PlannerOptions, make_planner, planner_names
from tilebots.planner.termination import TimeLimit
from tilebots.planner.validator import validate_plan

from tests.conftest import make_problem

SMALL_MAPS = {
    "row": "ssbgg",
    "corner": """
        bs
        bg
        """,
    "u-to-n": """
        bgb
        bsb
        """,
    "wall": """
        ss#..
        ...#g
        ....g
        """,
    "disjoint": """
        ss....
        ss..gg
        ....gg
        """,
    "ring": """
        .sss.
        .s.s.
        .bbb.
        .ggg.
        ..gg.
        """,
    "solved": "bb",
}

# Planners that must solve every instance above (MWPMexpand may be stuck).
COMPLETE = {"glc", "rrt*", "optimal"}

OPTIONS = PlannerOptions(nodes=300, seed=1, max_expanded=200_000)


@pytest.mark.parametrize("name", planner_names())
@pytest.mark.parametrize("map_name", sorted(SMALL_MAPS))
def test_planner_conformance(name, map_name):
    problem = make_problem(SMALL_MAPS[map_name], name=map_name)
    result = make_planner(name, OPTIONS).solve(problem, TimeLimit(60.0))
    assert isinstance(result.status, PlannerStatus)
    if result.status.solved:
        assert result.plan is not None
        check = validate_plan(problem, result.plan)
        assert check.valid, check.message
        assert result.cost == check.cost
        assert check.cost.carry >= check.lower_bound
    else:
        assert name not in COMPLETE, f"{name} failed on {map_name}: {result.message}"
        assert result.plan is None and result.message


def test_the_complete_planners_are_registered():
    # The tests below run for every registered planner: the complete ones among them.
    assert set(planner_names()) >= COMPLETE


@pytest.mark.parametrize("name", planner_names())
def test_robot_start_is_respected(name):
    problem = make_problem(SMALL_MAPS["disjoint"], robot_start=(1, 1))
    result = make_planner(name, OPTIONS).solve(problem, TimeLimit(60.0))
    if name not in COMPLETE and result.status is PlannerStatus.STUCK:
        # MWPMexpand may be stuck here: it says so, with a reason, and hands out no plan.
        assert result.plan is None and result.message
        return
    assert result.status.solved, f"{name}: {result.message}"
    assert result.plan.robot_start == problem.workspace.index((1, 1))
    assert validate_plan(problem, result.plan).cost == result.cost


@pytest.mark.parametrize("name", planner_names())
def test_single_tile_is_infeasible(name):
    problem = make_problem("s.g\n...", name="single")
    result = make_planner(name, OPTIONS).solve(problem, TimeLimit(60.0))
    assert result.status is PlannerStatus.INFEASIBLE
    assert result.plan is None and "single tile" in result.message
