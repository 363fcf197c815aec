"""A schedule compacted: retimed (improve/retiming.py) where that shortens it and the rules
accept it, as the compact stage and the parkings keep it."""

from __future__ import annotations

from tilebots.executor.check.replay import accepted
from tilebots.executor.core.records import Scheduling, SchedulingStatus
from tilebots.executor.improve.retiming import retimed
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem


def compacted(
    problem: Problem,
    plan: Plan,
    starts: tuple[int, ...],
    settings: ExecutionSettings,
    scheduling: Scheduling,
    check: bool = True,
) -> Scheduling:
    """``scheduling`` retimed (retiming.py: every action as early as the actions it depends
    on allow) where that shortens it and the rules accept it (unless ``check`` is
    false: the caller checks), for several robots and a plan of at most
    ``settings.retime_moves`` moves; else as it is."""
    if (
        settings.robots == 1
        or not settings.uses("retiming")
        or scheduling.status is not SchedulingStatus.FINISHED
        or len(plan.moves) > settings.retime_moves
    ):
        return scheduling
    again = retimed(problem, scheduling, starts, settings.durations)
    if len(again.ticks) < len(scheduling.ticks) and (
        not check or accepted(problem, starts, again)
    ):
        return again
    return scheduling
