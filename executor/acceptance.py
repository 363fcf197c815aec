"""The simulator's word on the schedules the front door builds (execution.py): the world and
goal tiles of a problem, whether the simulator accepts a scheduling rule by rule and tick by
tick, and a retimed scheduling (retiming.py) kept only where it is shorter and accepted.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from tilebots.executor.check.rules import ScheduleViolation, World, replay, start_world
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.improve.retiming import retimed
from tilebots.executor.scheduler.loop import Scheduling, SchedulingStatus
from tilebots.maps.tilemap import Cell
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem

if TYPE_CHECKING:
    from tilebots.executor.planning import ExecutionSettings


def world_of(problem: Problem, starts: Sequence[Cell]) -> World:
    workspace = problem.workspace
    obstacles = frozenset(workspace.cell(i) for i in range(workspace.size) if not workspace.free[i])
    tiles = frozenset(workspace.cell(i) for i in problem.start.cells)
    return start_world(workspace.height, workspace.width, obstacles, tiles, starts)


def goal_cells(problem: Problem) -> frozenset[Cell]:
    return frozenset(problem.workspace.cell(i) for i in problem.goal.cells)


def accepted(
    problem: Problem, starts: tuple[int, ...], settings: ExecutionSettings, scheduling: Scheduling
) -> bool:
    """Whether the simulator accepts a finished scheduling, rule by rule, tick by tick."""
    cells = tuple(problem.workspace.cell(c) for c in starts)
    schedule = Schedule(problem.name, cells, scheduling.ticks)
    try:
        replay(world_of(problem, cells), schedule, goal_cells(problem), settings.durations)
    except ScheduleViolation:
        return False
    return True


def compacted(
    problem: Problem,
    plan: Plan,
    starts: tuple[int, ...],
    settings: ExecutionSettings,
    scheduling: Scheduling,
    check: bool = True,
) -> Scheduling:
    """``scheduling`` retimed (retiming.py: every action as early as the actions it depends
    on allow) where that shortens it and the simulator accepts it (unless ``check`` is
    false: the caller checks), for several robots and a plan of at most
    ``settings.retime_moves`` moves; else as it is."""
    if (
        settings.robots == 1
        or scheduling.status is not SchedulingStatus.FINISHED
        or len(plan.moves) > settings.retime_moves
    ):
        return scheduling
    again = retimed(problem, scheduling, starts, settings.durations)
    if len(again.ticks) < len(scheduling.ticks) and (
        not check or accepted(problem, starts, settings, again)
    ):
        return again
    return scheduling
