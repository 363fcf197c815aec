"""Driving the robots through a checked schedule, tick by tick, telling observers.

:func:`execute` is the whole job (:func:`~tilebots.executor.planning.plan_schedule`, then
:func:`drive`); :func:`drive` alone carries out a schedule already built and checked, from any
tick (a resumed run starts after the last tick an earlier process carried out);
:func:`run_started` is the static first event every observer gets.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace

from tilebots.executor.check.replay import check_goal, goal_cells, world_of
from tilebots.executor.check.rules import World, step
from tilebots.executor.core.events import (
    Event,
    Finished,
    Observer,
    RobotMoved,
    RobotWaited,
    RunStarted,
    RunStatus,
    TaskAssigned,
    TickEnded,
    TickStarted,
    TilePicked,
    TilePlaced,
)
from tilebots.executor.core.observers import Observers
from tilebots.executor.core.records import Assignment, busy_ticks
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.planning import plan_schedule
from tilebots.executor.results import ExecutionResult, ExecutionStatus
from tilebots.executor.settings import ExecutionSettings
from tilebots.maps.tilemap import Cell
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.robots.model import UNIT_DURATIONS, Action, ActionKind, Durations
from tilebots.robots.port import PortFleet, RobotError, RobotFleet, RobotPort
from tilebots.robots.simulated import SimulatedRobot


class RobotFailure(RuntimeError):
    """A robot port refused an action, failed, or reports a state the schedule does not
    expect; the ticks before ``tick`` were carried out."""

    def __init__(self, tick: int, robot: int, reason: str) -> None:
        super().__init__(f"robot {robot} at tick {tick}: {reason}")
        self.tick = tick
        self.robot = robot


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
    epoch: int = 1,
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
        epoch=epoch,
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
    stop: Callable[[], BaseException | None] | None = None,
    epoch: int = 1,
) -> ExecutionResult:
    """Drive the robots through ``result``'s checked schedule from ``first_tick`` on (a
    resumed run starts after the last tick an earlier process carried out); ``stop`` as for
    :func:`carry_out`."""
    schedule = result.schedule
    if schedule is None:
        raise ValueError("drive: the result holds no schedule")
    if fleet is None:
        if ports is None:
            ports = [SimulatedRobot(robot, cell) for robot, cell in enumerate(schedule.starts)]
        fleet = PortFleet(ports)
    audience = Observers(observers)
    started = run_started(problem, plan, schedule, durations, run_id, first_tick, epoch)
    try:
        carry_out(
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
            stop=stop,
        )
    except RobotFailure as failure:
        return replace(
            result,
            status=ExecutionStatus.ROBOT_FAILED,
            message=str(failure),
            dropped_observers=tuple(audience.dropped),
        )
    return replace(result, dropped_observers=tuple(audience.dropped))


def carry_out(
    world: World,
    schedule: Schedule,
    goal: frozenset[Cell],
    durations: Durations = UNIT_DURATIONS,
    ports: Sequence[RobotPort] | None = None,
    observers: Iterable[Observer] | Observers = (),
    assignments: Iterable[Assignment] = (),
    *,
    fleet: RobotFleet | None = None,
    started: RunStarted | None = None,
    first_tick: int = 1,
    stop: Callable[[], BaseException | None] | None = None,
) -> World:
    """Carry ``schedule`` out tick by tick: check every rule, drive the robots, emit events.

    The robots are ``fleet`` (or ``ports``, driven one after the other), all of a tick's
    actions at once; ``started`` is sent to the observers first. Ticks before ``first_tick``
    (a resumed run: an earlier process carried them out) are applied and checked without
    driving anything or telling anyone. Raises :class:`ScheduleViolation` at the first broken
    rule, or when the last tick does not leave exactly ``goal`` with no robot carrying; an
    interrupt (Ctrl-C) is passed on after a :class:`Finished` ``INTERRUPTED`` event. ``stop``
    is asked after every tick has ended (its :class:`TickEnded` told): an interruption it
    returns (a signal that came mid-tick) is raised there, so the tick at hand is told
    complete before the run stops.
    """
    audience = observers if isinstance(observers, Observers) else Observers(observers)
    emit = audience.emit
    if fleet is None and ports is not None:
        fleet = PortFleet(ports)
    last_done = first_tick - 1

    def fail(tick: int, robot: int, reason: str) -> RobotFailure:
        failure = RobotFailure(tick, robot, reason)
        emit(Finished(last_done, RunStatus.ROBOT_FAILED, str(failure)))
        return failure

    for index in range(first_tick - 1):
        world = step(world, index + 1, schedule.ticks[index])
    if started is not None:
        emit(started)
    if fleet is not None:
        # A resumed run's robots may already have carried out the first tick it sends (the
        # earlier process died before every acknowledgement was in): they acknowledge it
        # again without doing it twice, so either state is where they may be.
        ahead = (
            step(world, first_tick, schedule.ticks[first_tick - 1]).robots
            if 1 < first_tick <= schedule.makespan
            else world.robots
        )
        for state, expected, later in zip(fleet.states(), world.robots, ahead, strict=True):
            if (state.cell, state.carrying) not in (
                (expected.cell, expected.carrying),
                (later.cell, later.carrying),
            ):
                raise fail(
                    first_tick - 1,
                    expected.robot,
                    f"reports {state}, the schedule has it on {list(expected.cell)} "
                    + ("carrying a tile" if expected.carrying else "carrying nothing"),
                )

    by_tick: dict[int, list[Assignment]] = {}
    for assignment in assignments:
        by_tick.setdefault(assignment.tick, []).append(assignment)
    columns = [[tick[r] for tick in schedule.ticks] for r in range(schedule.robots)]
    busy = [busy_ticks(column, durations) for column in columns]
    tasks = _Tasks()
    try:
        for index in range(first_tick - 1, schedule.makespan):
            actions = schedule.ticks[index]
            tick = index + 1
            emit(TickStarted(tick))
            for a in by_tick.get(tick, ()):
                tasks.assigned[a.robot] = a
                emit(TaskAssigned(tick, a.robot, a.task, a.pickup, a.dropoff))
            following = step(world, tick, actions)
            if fleet is not None:
                try:
                    states = fleet.perform(actions, tick)
                except RobotError as error:
                    if error.robot is None or not 0 <= error.robot < len(actions):
                        raise fail(tick, -1, f"the fleet failed: {error}") from None
                    kind = actions[error.robot].kind.value
                    raise fail(tick, error.robot, f"{kind} failed: {error}") from None
                for state, expected in zip(states, following.robots, strict=True):
                    if (state.cell, state.carrying) != (expected.cell, expected.carrying):
                        raise fail(
                            tick,
                            expected.robot,
                            f"reports {state} after {actions[expected.robot].kind.value}, "
                            f"expected {expected}",
                        )
            for action in actions:
                emit(_event(world, following, tick, action, busy, index, tasks))
            world = following
            last_done = tick
            emit(TickEnded(tick))
            interruption = None if stop is None else stop()
            if interruption is not None and tick < schedule.makespan:
                raise interruption
    except BaseException as halted:
        # Ctrl-C, a signal turned into an exception by the caller, a SystemExit: the ticks so
        # far were carried out; say so before passing it on. (Errors are not interruptions.)
        if not isinstance(halted, Exception):
            message = f"interrupted after tick {last_done}"
            emit(Finished(last_done, RunStatus.INTERRUPTED, message))
        raise
    check_goal(world, schedule, goal)
    emit(Finished(schedule.makespan, RunStatus.FINISHED, "the goal configuration is reached"))
    return world


class _Tasks:
    """Which task each robot holds, and where relayed tiles rest (to mark relay events)."""

    def __init__(self) -> None:
        self.assigned: dict[int, Assignment] = {}
        self.relay_cells: set[Cell] = set()

    def task(self, robot: int) -> int | None:
        held = self.assigned.get(robot)
        return None if held is None else held.task


def _event(
    before: World,
    after: World,
    tick: int,
    action: Action,
    busy: Sequence[Sequence[bool]],
    index: int,
    tasks: _Tasks,
) -> Event:
    robot = action.robot
    if action.kind is ActionKind.MOVE:
        assert action.cell is not None
        state = after.robots[robot]
        return RobotMoved(tick, robot, before.robots[robot].cell, action.cell, state.carrying)
    if action.kind is ActionKind.PICK:
        assert action.cell is not None
        relayed = action.cell in tasks.relay_cells
        tasks.relay_cells.discard(action.cell)
        return TilePicked(tick, robot, action.cell, tasks.task(robot), relayed)
    if action.kind is ActionKind.PLACE:
        assert action.cell is not None
        held = tasks.assigned.get(robot)
        relay = held is not None and action.cell != held.dropoff
        if relay:
            tasks.relay_cells.add(action.cell)
        return TilePlaced(tick, robot, action.cell, tasks.task(robot), relay)
    return RobotWaited(tick, robot, busy[robot][index])
