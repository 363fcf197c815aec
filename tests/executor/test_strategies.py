"""The front door's stages and its named strategies (executor/strategies.py): the one list
of them names real code and real settings, each can be switched off and the schedule is still
checked and valid, and a termination handed in ends the search for shorter schedules."""

from __future__ import annotations

import importlib
from dataclasses import fields

import pytest
from tilebots.executor import ExecutionSettings, ExecutionStatus, SchedulerSettings, plan_schedule
from tilebots.executor.planning import STAGES as STAGE_FUNCTIONS
from tilebots.executor.strategies import STAGES, STRATEGIES, strategy_names
from tilebots.planner.termination import Cancel, CancelToken, Never, TimeLimit
from tilebots.planner.validator import validate_plan

from tests.executor.checker import problems_of
from tests.executor.instances import bay_instance, block_instance


def test_the_stages_run_in_the_listed_order():
    assert tuple(name for name, _ in STAGE_FUNCTIONS) == STAGES


@pytest.mark.parametrize("name", strategy_names())
def test_each_strategy_names_its_stage_code_and_parameters(name):
    strategy = STRATEGIES[name]
    assert strategy.stage in STAGES and strategy.summary
    module, attribute = strategy.code.split(":")
    assert callable(getattr(importlib.import_module(module), attribute))
    settings = {f.name for f in fields(ExecutionSettings)}
    scheduler = {f.name for f in fields(SchedulerSettings)}
    for parameter in strategy.parameters:
        head, _, rest = parameter.partition(".")
        if head == "scheduler":
            assert rest in scheduler, parameter
        elif rest:
            # A module constant of the front door: it exists and is a number.
            value = getattr(importlib.import_module(f"tilebots.executor.{head}"), rest)
            assert isinstance(value, int), parameter
        else:
            assert parameter in settings, parameter


def test_an_unknown_strategy_is_refused_by_name():
    with pytest.raises(ValueError, match="unknown strategy 'nope' \\(known: segments"):
        ExecutionSettings(without={"nope"})
    with pytest.raises(KeyError, match="unknown strategy"):
        ExecutionSettings().uses("nope")
    assert ExecutionSettings(without=["joint"]).without == frozenset({"joint"})


def _checked(problem, plan, settings):
    result = plan_schedule(problem, plan, settings)
    assert result.status is ExecutionStatus.FINISHED, result.message
    assert problems_of(problem, result.schedule) == []
    executed = validate_plan(problem, result.executed)
    assert executed.valid and executed.cost is not None
    return result


@pytest.mark.parametrize("name", [*strategy_names(), "all"])
def test_without_any_strategy_the_schedule_is_still_checked_and_valid(name):
    without = frozenset(strategy_names()) if name == "all" else frozenset({name})
    for seed in (1, 2):
        problem, plan = block_instance(seed)
        full = _checked(problem, plan, ExecutionSettings(robots=3))
        less = _checked(problem, plan, ExecutionSettings(robots=3, without=without))
        if name in ("all", "descent", "parking"):
            # Each of these is tried on every such plan: without it, fewer schedules.
            assert less.attempts < full.attempts, (seed, less.attempts, full.attempts)



def test_without_parking_no_robot_is_parked_where_it_was():
    # A corridor with a bay: the best three-robot schedule parks one (test_never_slower.py).
    problem, plan = bay_instance()
    assert _checked(problem, plan, ExecutionSettings(robots=3)).parked
    assert not _checked(problem, plan, ExecutionSettings(robots=3, without={"parking"})).parked


def test_a_termination_handed_in_ends_the_search_for_shorter_schedules():
    problem, plan = block_instance(2)
    settings = ExecutionSettings(robots=4)
    full = plan_schedule(problem, plan, settings, Never())
    token = CancelToken()
    token.cancel()
    cancelled = plan_schedule(problem, plan, settings, Cancel(token))
    spent = plan_schedule(problem, plan, settings, TimeLimit(0.0))
    for result in (full, cancelled, spent):
        assert result.status is ExecutionStatus.FINISHED
        assert problems_of(problem, result.schedule) == []
    assert cancelled.attempts < full.attempts and spent.attempts < full.attempts
    assert cancelled.schedule.makespan >= full.schedule.makespan
    # The settings' budget is the default termination: the same search as a time limit.
    assert plan_schedule(problem, plan, settings).schedule == full.schedule
