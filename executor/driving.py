"""Driving the robots through a checked schedule, tick by tick, telling observers.

:func:`execute` is the whole job (:func:`~tilebots.executor.planning.plan_schedule`, then
:func:`drive`); :func:`drive` alone carries out a schedule already built and checked, from any
tick (a resumed run starts after the last tick an earlier process carried out);
:func:`run_started` is the static first event every observer gets.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import replace

from tilebots.executor.acceptance import goal_cells, world_of
from tilebots.executor.check.rules import RobotFailure, replay
from tilebots.executor.core.events import Observer, RunStarted
from tilebots.executor.core.observers import Observers
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.planning import (
    ExecutionResult,
    ExecutionSettings,
    ExecutionStatus,
    plan_schedule,
)
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.robots.model import UNIT_DURATIONS, Durations
from tilebots.robots.port import PortFleet, RobotFleet, RobotPort
from tilebots.robots.simulated import SimulatedRobot


def execute(
    problem: Problem,
    plan: Plan,
    settings: ExecutionSettings | None = None,
    observers: Iterable[Observer] = (),
    ports: Sequence[RobotPort] | None = None,
    *,
    fleet: RobotFleet | None = None,
    run_id: str = "",
) -> ExecutionResult:
    """Plan the schedule, then drive the robots through it tick by tick, telling observers.

    The robots are ``fleet``, or ``ports`` driven one after the other, by default simulated
    robots on the start cells. The first event is :class:`RunStarted` with ``run_id``.
    """
    settings = settings or ExecutionSettings()
    result = plan_schedule(problem, plan, settings)
    if not result.finished or result.schedule is None:
        return result
    return drive(problem, plan, result, settings.durations, observers, ports, fleet=fleet,
                 run_id=run_id)  # fmt: skip


def run_started(
    problem: Problem,
    plan: Plan,
    schedule: Schedule,
    durations: Durations,
    run_id: str,
    first_tick: int = 1,
) -> RunStarted:
    """The static first event of a run: everything an observer elsewhere needs to rebuild it."""
    workspace = problem.workspace
    obstacles = sorted(workspace.cell(i) for i in range(workspace.size) if not workspace.free[i])
    return RunStarted(
        run_id=run_id,
        map_name=problem.name,
        height=workspace.height,
        width=workspace.width,
        obstacles=tuple(obstacles),
        start_tiles=tuple(sorted(workspace.cell(i) for i in problem.start.cells)),
        goal_tiles=tuple(sorted(goal_cells(problem))),
        robot_starts=schedule.starts,
        moves=tuple((workspace.cell(m.pickup), workspace.cell(m.dropoff)) for m in plan.moves),
        durations=(durations.move, durations.pick, durations.place),
        ticks=schedule.ticks,
        first_tick=first_tick,
    )


def drive(
    problem: Problem,
    plan: Plan,
    result: ExecutionResult,
    durations: Durations = UNIT_DURATIONS,
    observers: Iterable[Observer] = (),
    ports: Sequence[RobotPort] | None = None,
    *,
    fleet: RobotFleet | None = None,
    run_id: str = "",
    first_tick: int = 1,
) -> ExecutionResult:
    """Drive the robots through ``result``'s checked schedule from ``first_tick`` on (a
    resumed run starts after the last tick an earlier process carried out)."""
    schedule = result.schedule
    if schedule is None:
        raise ValueError("drive: the result holds no schedule")
    if fleet is None:
        if ports is None:
            ports = [SimulatedRobot(robot, cell) for robot, cell in enumerate(schedule.starts)]
        fleet = PortFleet(ports)
    audience = Observers(observers)
    started = run_started(problem, plan, schedule, durations, run_id, first_tick)
    try:
        replay(
            world_of(problem, schedule.starts),
            schedule,
            goal_cells(problem),
            durations,
            None,
            audience,
            result.assignments,
            fleet=fleet,
            started=started,
            first_tick=first_tick,
        )
    except RobotFailure as failure:
        return replace(
            result,
            status=ExecutionStatus.ROBOT_FAILED,
            message=str(failure),
            dropped_observers=tuple(audience.dropped),
        )
    return replace(result, dropped_observers=tuple(audience.dropped))
