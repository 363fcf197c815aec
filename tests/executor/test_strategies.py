"""The front door's stages and its named strategies (executor/strategies.py): the one list
of them names real code and real settings, each can be switched off and the schedule is still
checked and valid, and a termination handed in ends the search for shorter schedules."""

from __future__ import annotations

import importlib
from dataclasses import fields, replace

import pytest
from tilebots.executor import (
    ExecutionSettings,
    ExecutionStatus,
    SchedulerSettings,
    plan_schedule,
    plan_schedules,
)
from tilebots.executor.planning import STAGES
from tilebots.executor.strategies import STAGE_NAMES, STRATEGIES, strategy_names
from tilebots.planner.termination import Cancel, CancelToken, Never, TimeLimit
from tilebots.planner.validator import validate_plan

from tests.executor.checker import problems_of
from tests.executor.instances import FAMILIES, bay_instance, block_instance


def test_the_stages_run_in_the_listed_order():
    assert tuple(name for name, _ in STAGES) == STAGE_NAMES


@pytest.mark.parametrize("name", strategy_names())
def test_each_strategy_names_its_stage_code_and_parameters(name):
    strategy = STRATEGIES[name]
    assert strategy.stage in STAGE_NAMES and strategy.summary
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


# For each strategy an instance where it is tried and switching it off changes what the front
# door returns (found by trying the families; segments of 3 moves, so that long-plan
# strategies are tried on short plans too).
EFFECTS = {
    "segments": ("random", 1, 2),
    "descent": ("random", 1, 3),
    "reorder": ("random", 3, 2),
    "eager-relays": ("random", 1, 3),
    "second-choices": ("random", 0, 2),
    "stall-search": ("corridor", 0, 3),
    "retiming": ("random", 1, 4),
    "parking": ("random", 1, 3),
    "parking-timings": ("block", 2, 4),
    "joint": ("random", 0, 2),
}


def _checked_if_finished(problem, plan, settings):
    """A result that either blocks (nothing to check) or holds a checked, valid schedule."""
    result = plan_schedule(problem, plan, settings)
    if result.status is ExecutionStatus.BLOCKED:
        assert result.schedule is None and "cannot carry out move" in result.message
        return result
    return _checked(problem, plan, settings)


def _outcome(result):
    makespan = result.schedule.makespan if result.schedule else None
    return (result.status, makespan, result.attempts, result.segments, result.parked,
            result.relays, result.fallbacks, result.executed)  # fmt: skip


@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_each_strategy_takes_effect_and_without_it_the_schedule_is_still_checked(name):
    family, seed, robots = EFFECTS[name]
    problem, plan = FAMILIES[family](seed)
    settings = ExecutionSettings(robots=robots, segment_moves=3)
    full = _checked_if_finished(problem, plan, settings)
    less = _checked_if_finished(problem, plan, replace(settings, without={name}))
    assert _outcome(less) != _outcome(full)
    if name == "segments":
        assert full.segments > 1 and less.segments == 1


def test_every_strategy_has_an_instance_where_it_takes_effect():
    # parking-into-own: below; following (the same makespan, other ticks): test_handover.py
    assert set(EFFECTS) | {"parking-into-own", "following"} == set(strategy_names())


def test_without_every_strategy_the_schedule_is_still_checked_and_valid():
    for seed in (1, 2):
        problem, plan = block_instance(seed)
        full = _checked(problem, plan, ExecutionSettings(robots=3))
        less = _checked(problem, plan, ExecutionSettings(robots=3, without=strategy_names()))
        assert less.attempts < full.attempts, (seed, less.attempts, full.attempts)


def test_parking_into_the_own_schedule_takes_effect():
    # Where the parkings are tried only as they are (no robots put off), the own schedule is
    # what saves ticks (test_never_slower.py).
    problem, plan = bay_instance()
    counts = (1, 2, 3, 4)
    as_is = {"parking-timings"}
    full = plan_schedules(problem, plan, counts, ExecutionSettings(without=as_is))[4]
    less = ExecutionSettings(without=as_is | {"parking-into-own"})
    less = plan_schedules(problem, plan, counts, less)[4]
    assert problems_of(problem, less.schedule) == []
    assert less.schedule.makespan > full.schedule.makespan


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
