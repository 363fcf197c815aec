"""Plans chosen for k robots: the shorter schedule wins over the cheaper total, the total
objective keeps the planner's plan, and the same inputs give the same choice."""

from __future__ import annotations

import pytest
from tilebots.executor.objective import (
    ChoiceStatus,
    Objective,
    Offer,
    choose_plan,
    default_objective,
)
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.registry import make_planner
from tilebots.planner.termination import Never
from tilebots.planner.validator import validate_plan

from tests.conftest import make_problem
from tests.executor.checker import problems_of

# GLC's plan costs 11 in total and 2 robots carry it out in 7 ticks; the optimal plan costs
# 10 and takes them 9 (measured once, asserted below).
MAP = """
...#...#.
....gg...
....gbs..
....sb...
....s....
....#....
"""


def offers(problem):
    found = []
    for name in ("optimal", "glc"):
        plan = make_planner(name).solve(problem, Never()).plan
        found.append(Offer(name, plan, validate_plan(problem, plan).cost.total))
    return found


def test_the_shorter_schedule_wins_and_the_cheaper_plan_is_named():
    problem = make_problem(MAP)
    choice = choose_plan(problem, offers(problem), ExecutionSettings(robots=2), Objective.MAKESPAN)
    assert choice.status is ChoiceStatus.CHOSEN
    assert [(s.offer.name, s.offer.total, s.makespan) for s in choice.scored] == [
        ("optimal", 10, 9),
        ("glc", 11, 7),
    ]
    assert choice.best.offer.name == "glc" and choice.cheaper.offer.name == "optimal"
    for scored in choice.scored:
        assert validate_plan(problem, scored.offer.plan).valid
        assert problems_of(problem, scored.result.schedule) == []


def test_the_total_objective_keeps_the_planners_plan():
    problem = make_problem(MAP)
    choice = choose_plan(problem, offers(problem), ExecutionSettings(robots=2), Objective.TOTAL)
    assert [s.offer.name for s in choice.scored] == ["optimal"]
    assert choice.best.offer.name == "optimal" and choice.cheaper is None
    assert default_objective(1) is Objective.TOTAL and default_objective(2) is Objective.MAKESPAN


def test_the_same_inputs_give_the_same_choice():
    problem = make_problem(MAP)
    first, second = (
        choose_plan(problem, offers(problem), ExecutionSettings(robots=3), Objective.MAKESPAN)
        for _ in range(2)
    )
    assert first.chosen == second.chosen
    assert first.best.result.schedule == second.best.result.schedule


def test_repeats_count_once_and_none_is_refused():
    problem = make_problem(MAP)
    glc = offers(problem)[1]
    choice = choose_plan(problem, [glc, glc], ExecutionSettings(robots=2), Objective.MAKESPAN)
    assert len(choice.scored) == 1
    with pytest.raises(ValueError, match="no candidate plans"):
        choose_plan(problem, [], ExecutionSettings(robots=2), Objective.MAKESPAN)
