"""A run that goes on when a robot is lost (docs/executor.md, "A lost robot's work taken
over"): dispatch the schedule's graph; when the dispatcher reports a robot lost (its orders in
flight let finish, the exact set of steps done), take its work over (takeover.py) and
dispatch the survivors' schedule with the same fleet, until the run ends; or stop with the
takeover's one line.

The run is one run to the fleet and the observers: every robot's orders go on numbering
where they stopped (a bridge never sees an order's sequence twice), the dispatch events go
on with one counter, and the ticks and planned times of a later schedule come after the
moment it took over (its lag is against its own plan from then). The lost robot gets no
more orders.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace

from tilebots.executor.core.events import (
    ActionDone,
    ActionSent,
    DependencyWaited,
    Event,
    Finished,
    Observer,
    RunStatus,
)
from tilebots.executor.core.observers import Observers
from tilebots.executor.core.records import Assignment
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.dispatcher import (
    DispatchResult,
    DispatchSettings,
    DispatchStatus,
    dispatch,
)
from tilebots.executor.dispatch.graph import ActionGraph, DependencyCycle, build_graph
from tilebots.executor.joint.search import Situation, start_situation
from tilebots.executor.takeover import Takeover, TakeoverSettings, take_over
from tilebots.planner.configuration import Configuration
from tilebots.planner.move import Move
from tilebots.planner.problem import Problem
from tilebots.robots.model import RobotState
from tilebots.robots.port import ActionFleet, Completion, Order, RobotError


class RunOutcome(enum.Enum):
    """How a run with takeovers ended; the value is how the command line reports it."""

    FINISHED = "finished"
    """Every step done and the plan's goal reached (robots may have been lost on the way)."""
    GOAL_CHANGED = "goal changed"
    """Every step done, but a lost robot stood off the goal: the run ended on the goal with
    its tile kept and goal cells left empty (``TakenOver.dropped``); not the plan's goal."""
    STOPPED = "stopped"
    """A robot was lost and no way on was found: the message says why."""
    ROBOT_FAILED = "robot failed"
    INTERRUPTED = "interrupted"


@dataclass(frozen=True)
class TakenOver:
    """The end of a run with takeovers: ``outcome``, one ``message``, the last dispatch's
    result, the takeovers in order, the robots lost, the schedule dispatched last and the
    goal it ends on (the cells), the goal cells left empty, the seconds on the fleet clock."""

    outcome: RunOutcome
    message: str
    dispatched: DispatchResult
    takeovers: tuple[Takeover, ...] = ()
    lost: tuple[int, ...] = ()
    schedule: Schedule | None = None
    goal: frozenset = frozenset()
    dropped: tuple = ()
    seconds: float = 0.0
    actions: int = 0
    """Actions acknowledged done over the whole run."""

    @property
    def finished(self) -> bool:
        return self.outcome is RunOutcome.FINISHED


@dataclass
class _Offsets:
    """Where the run's numbering stands when a later schedule is dispatched."""

    sequences: list[int]
    """Every robot's orders sent in the earlier schedules."""
    number: int = 0
    """The last dispatch event's number."""
    ticks: int = 0
    """The planned ticks before the later schedule's first."""
    sent: dict[int, int] = field(default_factory=dict)
    """Every robot's last order sent in the schedule at hand (its index there)."""
    lost: set[int] = field(default_factory=set)
    """Every robot the fleet said lost."""


class _Renumbered:
    """The fleet with every robot's orders numbered on from the earlier schedules."""

    def __init__(self, fleet: ActionFleet, offsets: _Offsets) -> None:
        self.fleet, self.offsets = fleet, offsets

    def states(self) -> Sequence[RobotState]:
        return self.fleet.states()

    def now(self) -> float:
        return self.fleet.now()

    def send(self, orders: Sequence[Order]) -> None:
        base = self.offsets.sequences
        self.fleet.send([replace(o, sequence=o.sequence + base[o.robot]) for o in orders])

    def wait(self, timeout: float | None = None) -> Sequence[Completion]:
        base = self.offsets.sequences
        try:
            completions = self.fleet.wait(timeout)
        except RobotError as error:
            # The dispatcher tells one lost robot; another lost while the survivors' orders
            # were let finish is only seen here.
            if error.robot is not None:
                self.offsets.lost.add(error.robot)
            raise
        return [
            replace(c, sequence=c.sequence - base[c.robot]) if 0 <= c.robot < len(base) else c
            for c in completions
        ]


def _shifted(event: Event, offsets: _Offsets, tick_seconds: float) -> Event:
    """``event`` of the schedule at hand in the run's numbering."""
    base, number, ticks = offsets.sequences, offsets.number, offsets.ticks
    if isinstance(event, ActionSent):
        offsets.sent[event.robot] = event.sequence
        event = replace(event, sequence=event.sequence + base[event.robot])
        return replace(event, number=event.number + number, tick=event.tick + ticks)
    if isinstance(event, ActionDone):
        return replace(
            event,
            tick=event.tick + ticks,
            sequence=event.sequence + base[event.robot],
            sent=event.sent + number,
            number=event.number + number,
            planned_at=event.planned_at + ticks * tick_seconds,
        )
    if isinstance(event, DependencyWaited):
        return replace(
            event,
            tick=event.tick + ticks,
            sequence=event.sequence + base[event.robot],
            on_sequence=event.on_sequence + base[event.on_robot],
        )
    if isinstance(event, Finished):
        return replace(event, makespan=event.makespan + ticks)
    tick = getattr(event, "tick", None)
    return replace(event, tick=tick + ticks) if isinstance(tick, int) else event


def dispatch_taking_over(
    problem: Problem,
    schedule: Schedule,
    moves: Sequence[Move],
    fleet: ActionFleet,
    observers: Iterable[Observer] | Observers = (),
    settings: DispatchSettings | None = None,
    takeover: TakeoverSettings | None = None,
    *,
    done: frozenset[int] = frozenset(),
    assignments: Iterable[Assignment] = (),
    stop: Callable[[], BaseException | None] | None = None,
    on_takeover: Callable[[Takeover], None] | None = None,
) -> TakenOver:
    """Carry ``schedule`` (of ``problem``'s plan, its moves in the order the robots pick
    them: ``moves``) out on ``fleet``, from the steps ``done``; a lost robot's work taken
    over by the others as long as a way on is found. ``on_takeover`` is told every takeover
    that goes on, before the survivors' schedule is dispatched (a journal records it)."""
    settings = settings or DispatchSettings()
    takeover = takeover or TakeoverSettings()
    audience = observers if isinstance(observers, Observers) else Observers(observers)
    durations = takeover.execution.durations
    workspace = problem.workspace
    graph: ActionGraph = build_graph(schedule, durations)
    start: Situation = start_situation(
        problem.start.bits, [workspace.index(c) for c in schedule.starts], moves
    )
    offsets = _Offsets([0] * schedule.robots)
    renumbered = _Renumbered(fleet, offsets)
    takeovers: list[Takeover] = []
    gone: list[int] = []
    goal = problem.goal
    last_number = [0]
    actions = [0]

    def tell(event: Event) -> None:
        shifted = _shifted(event, offsets, settings.tick_seconds)
        if isinstance(shifted, (ActionSent, ActionDone)):
            last_number[0] = shifted.number
            actions[0] += isinstance(shifted, ActionDone)
        elif isinstance(shifted, Finished) and shifted.status is RunStatus.FINISHED and takeovers:
            shifted = replace(shifted, message=_reached(takeovers))
        audience.emit(shifted)

    while True:
        offsets.sent = {}
        result = dispatch(
            graph,
            renumbered,
            Observers([tell]),
            settings,
            done,
            assignments=assignments if not takeovers else (),
            stop=stop,
            carrying=start.carrying,
        )
        gone += [r for r in (*result.idle_lost, *sorted(offsets.lost)) if r not in gone]
        if result.status is not DispatchStatus.ROBOT_LOST:
            return replace(_ended(result, takeovers, gone, schedule, goal), actions=actions[0])
        lost = result.lost
        assert lost is not None
        if lost not in gone:
            gone.append(lost)
        taken = take_over(
            Problem(problem.name, workspace, problem.start, goal),
            graph,
            start,
            result.done,
            lost,
            _in_flight(graph, result.done, lost, offsets.sent),
            takeover,
            also_lost={
                r: _in_flight(graph, result.done, r, offsets.sent) for r in gone if r != lost
            },
        )
        takeovers.append(taken)
        if not taken.status.goes_on:
            audience.emit(Finished(result.last_tick + offsets.ticks,
                                   RunStatus.ROBOT_FAILED, taken.message))  # fmt: skip
            return TakenOver(RunOutcome.STOPPED, taken.message, result, tuple(takeovers),
                             tuple(gone), schedule, _cells(goal), (), result.seconds,
                             actions[0])  # fmt: skip
        assert taken.schedule is not None and taken.start is not None
        try:
            later = build_graph(taken.schedule, durations)
        except DependencyCycle as cycle:
            message = f"{taken.message}, but its schedule cannot run off lockstep: {cycle}"
            audience.emit(Finished(result.last_tick + offsets.ticks,
                                   RunStatus.ROBOT_FAILED, message))  # fmt: skip
            return TakenOver(RunOutcome.STOPPED, message, result, tuple(takeovers), tuple(gone),
                             schedule, _cells(goal), (), result.seconds, actions[0])  # fmt: skip
        if on_takeover is not None:
            on_takeover(taken)
        # The survivors' orders were all let finish; the lost robots get no more.
        for robot, nodes in enumerate(graph.of_robot):
            offsets.sequences[robot] += sum(n in result.done for n in nodes)
        offsets.number = last_number[0]
        offsets.ticks = max(offsets.ticks, math.ceil(result.seconds / settings.tick_seconds))
        graph, start, schedule, done = later, taken.start, taken.schedule, frozenset()
        goal = Configuration.from_cells(workspace, map(workspace.index, taken.goal))


def _in_flight(
    graph: ActionGraph, done: frozenset[int], robot: int, sent: dict[int, int]
) -> int | None:
    """The lost robot's step that was sent and never acknowledged, if any."""
    last = sent.get(robot)
    for node in graph.of_robot[robot]:
        if node not in done:
            return node if last is not None and graph.steps[node].index <= last else None
    return None


def _cells(goal: Configuration) -> frozenset:
    return frozenset(goal.workspace.cell(c) for c in goal.cells)


def _ended(
    result: DispatchResult,
    takeovers: Sequence[Takeover],
    gone: Sequence[int],
    schedule: Schedule,
    goal: Configuration,
) -> TakenOver:
    """The end of a run whose last dispatch ended other than with a robot lost."""
    outcome = {
        DispatchStatus.FINISHED: RunOutcome.FINISHED,
        DispatchStatus.ROBOT_FAILED: RunOutcome.ROBOT_FAILED,
        DispatchStatus.INTERRUPTED: RunOutcome.INTERRUPTED,
    }[result.status]
    dropped = tuple(c for t in takeovers for c in t.dropped)
    message = result.message
    if takeovers and outcome is RunOutcome.FINISHED:
        outcome = RunOutcome.GOAL_CHANGED if dropped else outcome
        message = _reached(takeovers)
    return TakenOver(outcome, message, result, tuple(takeovers), tuple(gone), schedule,
                     _cells(goal), dropped, result.seconds)  # fmt: skip


def _reached(takeovers: Sequence[Takeover]) -> str:
    """What a run with takeovers that did every step reached, and how."""
    told = "; ".join(t.message for t in takeovers)
    if any(t.dropped for t in takeovers):
        return f"the goal with the lost robot's tile kept is reached, not the plan's ({told})"
    return f"the goal configuration is reached ({told})"
