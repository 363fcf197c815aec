"""Dispatching the steps of an action dependency graph to robots that each run at their own
pace (an :class:`~tilebots.robots.port.ActionFleet`), telling observers
(docs/executor.md, "Asynchronous execution").

Two modes, on the same fleet and so on the same durations:

- ``ADG`` (Hönig et al.): a robot's next step is sent as soon as its previous step is sent or
  done, the robot holds fewer than ``queue`` unfinished orders, and every step of another robot
  it waits for (``ActionGraph.waits``) is acknowledged done. Nothing else waits.
- ``LOCKSTEP``: tick by tick. At tick ``t`` every step that starts on ``t`` in the schedule
  (its first tick) is sent, together, but for a step that waits for another robot's step
  still under way (a following move: a robot enters the cell another leaves on the tick;
  with longer actions, one begun while what it waits for goes on), which goes when that is
  done, as physical robots need; the tick ends when every step that ends on ``t`` is
  acknowledged done. A tick in which no robot acts takes no time. So lockstep has every
  dependency of ADG and the ticks besides: on the same durations ADG is never slower, and
  with no delays lockstep takes the makespan but for the following moves (and ticks of
  waits alone).

Every order sent is told as :class:`ActionSent`, every acknowledgement as :class:`ActionDone`
and then as the usual :class:`RobotMoved` / :class:`TilePicked` / :class:`TilePlaced` (its tick
the planned tick), both numbered by one counter over the run's dispatch events; a robot ready
for a step that waits for another robot is told as :class:`DependencyWaited`. The run ends with
:class:`Finished`, except when a robot is lost: then the survivors' orders in flight are let
finish and the result (``ROBOT_LOST``, the exact set of steps done) goes back to the caller,
who takes the lost robot's work over or stops and tells the end.
"""

from __future__ import annotations

import enum
import math
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

from tilebots.executor.core.events import (
    ActionDone,
    ActionSent,
    DependencyWaited,
    Event,
    Finished,
    Observer,
    RobotMoved,
    RunStatus,
    TilePicked,
    TilePlaced,
)
from tilebots.executor.core.observers import Observers
from tilebots.executor.core.records import Assignment
from tilebots.executor.dispatch.graph import ActionGraph
from tilebots.executor.dispatch.switching import Switches
from tilebots.maps.tilemap import Cell
from tilebots.robots.model import ActionKind
from tilebots.robots.port import ActionFleet, Completion, Order, RobotError


class DispatchMode(enum.Enum):
    """How steps go out to the robots; the value is the command line's spelling."""

    ADG = "adg"
    LOCKSTEP = "lockstep"


@dataclass(frozen=True)
class DispatchSettings:
    """How to dispatch.

    ``queue``: the most unfinished orders a robot holds (ADG); ``tick_seconds``: the seconds
    of a planned tick (a step's planned time, for the lag); ``timeout``: the fleet-clock
    seconds to wait for an acknowledgement before the run fails (``None``: forever).
    """

    mode: DispatchMode = DispatchMode.ADG
    queue: int = 2
    tick_seconds: float = 1.0
    timeout: float | None = None
    reorder: bool = False
    """ADG: let a ready robot pass a cell before a late one where the graph stays acyclic
    (switching.py)."""

    def __post_init__(self) -> None:
        if not isinstance(self.queue, int) or isinstance(self.queue, bool) or self.queue < 1:
            raise ValueError(f"dispatch queue: expected an integer >= 1, found {self.queue!r}")
        if not math.isfinite(self.tick_seconds) or self.tick_seconds <= 0:
            raise ValueError(f"dispatch tick seconds: expected > 0, found {self.tick_seconds!r}")
        if self.timeout is not None and not self.timeout > 0:
            raise ValueError(f"dispatch timeout: expected > 0 seconds, found {self.timeout!r}")


class DispatchStatus(enum.Enum):
    FINISHED = "finished"
    """Every step is acknowledged done."""
    ROBOT_LOST = "robot lost"
    """A robot with steps left is lost; the survivors' orders in flight were let finish."""
    ROBOT_FAILED = "robot failed"
    """A robot failed an action, reported an unexpected state, or did not answer in time."""
    INTERRUPTED = "interrupted"
    """The run was stopped from outside; the orders in flight were let finish."""


@dataclass(frozen=True)
class DispatchResult:
    """How a dispatch ended: ``done`` the steps acknowledged done (graph nodes, with those
    done before), ``lost`` the lost robot (``ROBOT_LOST``), ``seconds`` the fleet clock at
    the end."""

    status: DispatchStatus
    done: frozenset[int]
    lost: int | None
    message: str
    seconds: float
    sent: int = 0
    """Orders sent."""
    waits: int = 0
    """:class:`DependencyWaited` events told."""
    switches: int = 0
    """Cells a ready robot passed before a late one (``reorder``)."""
    idle_lost: tuple[int, ...] = ()
    """Robots lost with no step left: the run went on without them."""
    last_tick: int = 0
    """The last tick whose steps (and all earlier ones) are all done."""

    @property
    def finished(self) -> bool:
        return self.status is DispatchStatus.FINISHED


class _Stop(Exception):
    """Ends the dispatch with a status (raised inside, never out of this module)."""

    def __init__(self, status: DispatchStatus, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


def dispatch(
    graph: ActionGraph,
    fleet: ActionFleet,
    observers: Iterable[Observer] | Observers = (),
    settings: DispatchSettings | None = None,
    done: frozenset[int] = frozenset(),
    *,
    assignments: Iterable[Assignment] = (),
    stop: Callable[[], BaseException | None] | None = None,
    carrying: Sequence[bool] = (),
) -> DispatchResult:
    """Carry ``graph`` out on ``fleet`` (its robots where the steps of ``done`` left them:
    every robot's done steps are a first part of its steps). ``assignments`` name the tasks
    in the tile events; ``stop`` is asked after every acknowledgement: an interruption it
    returns stops the sending (``INTERRUPTED``, after the orders in flight are done). An
    interrupt (Ctrl-C) raised inside is passed on after a :class:`Finished` event.
    ``carrying``: the robots that carry a tile at the start (a lost robot's work taken over).
    """
    run = _Dispatch(graph, fleet, observers, settings or DispatchSettings(), done, assignments)
    if carrying:
        run.expected, run.after = _outcomes(graph, assignments, carrying)
    return run.go(stop)


class _Dispatch:
    """The state of one dispatch."""

    def __init__(
        self,
        graph: ActionGraph,
        fleet: ActionFleet,
        observers: Iterable[Observer] | Observers,
        settings: DispatchSettings,
        done: frozenset[int],
        assignments: Iterable[Assignment],
    ) -> None:
        self.graph, self.fleet, self.settings = graph, fleet, settings
        self.audience = observers if isinstance(observers, Observers) else Observers(observers)
        self.done = set(done)
        for robot, nodes in enumerate(graph.of_robot):
            flags = [n in self.done for n in nodes]
            if flags != sorted(flags, reverse=True):
                raise ValueError(f"dispatch: robot {robot}'s done steps are not its first steps")
        self.next = [sum(n in self.done for n in nodes) for nodes in graph.of_robot]
        """Every robot's index of its first step not sent."""
        self.flying: list[deque[int]] = [deque() for _ in graph.of_robot]
        self.missing = [sum(d.node not in self.done for d in w) for w in graph.waits]
        self.dependents: list[list[int]] = [[] for _ in graph.steps]
        for node, waits in enumerate(graph.waits):
            for need in waits:
                self.dependents[need.node].append(node)
        self.told_waiting: set[int] = set()
        self.sent_number: dict[int, tuple[int, float]] = {}
        self.number = 0
        self.sent = 0
        self.waits = 0
        self.sending = True
        self.lost: int | None = None
        self.idle_lost: list[int] = []
        self.expected, self.after = _outcomes(graph, assignments)
        self.switches = Switches(graph) if settings.reorder else None
        self.sent_nodes: set[int] = set()

    def emit(self, event: Event) -> None:
        self.audience.emit(event)

    def go(self, stop: Callable[[], BaseException | None] | None) -> DispatchResult:
        try:
            if self.settings.mode is DispatchMode.ADG:
                self.adg(stop)
            else:
                self.lockstep(stop)
        except _Stop as ended:
            return self.result(ended.status, ended.message)
        except BaseException as halted:
            if not isinstance(halted, Exception):
                message = f"interrupted with {len(self.done)} of {len(self.graph)} steps done"
                self.emit(Finished(self.last_tick(), RunStatus.INTERRUPTED, message))
            raise
        return self.result(DispatchStatus.FINISHED, "the goal configuration is reached")

    def result(self, status: DispatchStatus, message: str) -> DispatchResult:
        run_status = {
            DispatchStatus.FINISHED: RunStatus.FINISHED,
            DispatchStatus.ROBOT_FAILED: RunStatus.ROBOT_FAILED,
            DispatchStatus.INTERRUPTED: RunStatus.INTERRUPTED,
        }.get(status)
        tick = self.graph.makespan if status is DispatchStatus.FINISHED else self.last_tick()
        if run_status is not None:
            self.emit(Finished(tick, run_status, message))
        return DispatchResult(
            status=status,
            done=frozenset(self.done),
            lost=self.lost,
            message=message,
            seconds=self.fleet.now(),
            sent=self.sent,
            waits=self.waits,
            idle_lost=tuple(self.idle_lost),
            last_tick=tick,
            switches=0 if self.switches is None else self.switches.made,
        )

    def last_tick(self) -> int:
        """The last tick whose steps, and all earlier ones, are done."""
        for step in self.graph.steps:
            if step.node not in self.done:
                return step.tick - 1
        return self.graph.makespan

    # -- the two modes ------------------------------------------------------------------

    def adg(self, stop: Callable[[], BaseException | None] | None) -> None:
        self.release(range(self.graph.robots))
        while len(self.done) < len(self.graph):
            robots = self.collect()
            self.check_stop(stop)
            self.release(robots)

    def release(self, robots: Iterable[int]) -> None:
        """Send every robot of ``robots`` the next steps it may have (Hönig's rule)."""
        orders: list[int] = []
        for robot in sorted(set(robots)):
            nodes = self.graph.of_robot[robot]
            while self.next[robot] < len(nodes) and len(self.flying[robot]) < self.settings.queue:
                node = nodes[self.next[robot]]
                if self.missing[node] and not self.switched(node):
                    self.tell_waiting(node)
                    break
                orders.append(node)
                self.sent_nodes.add(node)  # in this batch: a switch must see it as sent
                self.next[robot] += 1
                self.flying[robot].append(node)
        self.send(orders)

    def switched(self, node: int) -> bool:
        """Whether ``node`` may go now after all, passing a late robot (``reorder``)."""
        switches = self.switches
        return switches is not None and switches.switch(
            node, self.done, self.sent_nodes, self.missing, self.dependents
        )

    def lockstep(self, stop: Callable[[], BaseException | None] | None) -> None:
        starting: dict[int, list[int]] = {}
        ending: dict[int, list[int]] = {}
        for step in self.graph.steps:
            if step.node not in self.done:
                starting.setdefault(step.planned_start, []).append(step.node)
                ending.setdefault(step.tick, []).append(step.node)
        # Steps whose tick has come but which wait for another robot's step still under way:
        # a following move (its exit on the same tick), or a step of a longer action begun
        # while one it waits for goes on. Perfect lockstep would send them with the tick, and
        # physical robots would share a cell for part of a step: they go when that is done.
        held: list[int] = []
        for tick in range(1, self.graph.makespan + 1):
            held += starting.get(tick, [])
            self.send_ready(held)
            while any(node not in self.done for node in ending.get(tick, ())):
                self.collect()
                self.check_stop(stop)
                self.send_ready(held)

    def send_ready(self, held: list[int]) -> None:
        """Send the steps of ``held`` whose dependencies are done (``held`` keeps the rest)."""
        ready = [node for node in held if not self.missing[node]]
        for node in held:
            if self.missing[node]:
                self.tell_waiting(node)
        if not ready or not self.sending:
            return
        held[:] = [node for node in held if self.missing[node]]
        for node in ready:
            step = self.graph.steps[node]
            self.next[step.robot] += 1
            self.flying[step.robot].append(node)
        self.send(ready)

    # -- sending and acknowledgements ---------------------------------------------------

    def send(self, nodes: list[int]) -> None:
        if not nodes:
            return
        at = self.fleet.now()
        steps = self.graph.steps
        orders = [Order(steps[n].robot, steps[n].index, steps[n].action, steps[n].ticks)
                  for n in nodes]  # fmt: skip
        self.fleet.send(orders)
        for node in nodes:
            step = steps[node]
            self.number += 1
            self.sent += 1
            self.sent_number[node] = (self.number, at)
            self.sent_nodes.add(node)
            self.emit(ActionSent(step.tick, step.robot, step.index, step.action.kind.value,
                                 step.cell, self.number, at))  # fmt: skip

    def tell_waiting(self, node: int) -> None:
        if node in self.told_waiting:
            return
        self.told_waiting.add(node)
        step = self.graph.steps[node]
        at = self.fleet.now()
        for need in self.graph.waits[node]:
            if need.node not in self.done:
                other = self.graph.steps[need.node]
                self.waits += 1
                self.emit(DependencyWaited(step.tick, step.robot, step.index, other.robot,
                                           other.index, need.kind.value, at))  # fmt: skip

    def in_flight(self) -> bool:
        return any(self.flying)

    def collect(self) -> set[int]:
        """Wait for the next acknowledgements and take them in; the robots they free."""
        if not self.in_flight():
            raise _Stop(DispatchStatus.ROBOT_FAILED, "dispatch: nothing in flight and steps "
                        "left (a dependency no step can meet)")  # fmt: skip
        try:
            completions = self.fleet.wait(self.settings.timeout)
        except RobotError as error:
            self.on_lost(error)
            return set()
        if not completions:
            waiting = sorted(r for r, flying in enumerate(self.flying) if flying)
            timeout = self.settings.timeout
            # A fleet that gives up with no timeout asked of it (it has nothing more to tell).
            within = "" if timeout is None else f" within {timeout:g} s"
            raise _Stop(DispatchStatus.ROBOT_FAILED,
                        f"robot {waiting[0]}: no acknowledgement{within}")  # fmt: skip
        freed: set[int] = set()
        for completion in completions:
            freed |= self.take(completion)
        return freed

    def take(self, completion: Completion) -> set[int]:
        robot = completion.robot
        if not 0 <= robot < self.graph.robots:
            raise _Stop(DispatchStatus.ROBOT_FAILED,
                        f"the fleet acknowledged an order of robot {robot!r}, which the run "
                        "does not have")  # fmt: skip
        flying = self.flying[robot]
        steps = self.graph.steps
        if not flying or steps[flying[0]].index != completion.sequence:
            expected = "none" if not flying else str(steps[flying[0]].index)
            raise _Stop(DispatchStatus.ROBOT_FAILED,
                        f"robot {robot}: acknowledged step {completion.sequence!r}, the step "
                        f"awaited is {expected}")  # fmt: skip
        node = flying[0]
        step = steps[node]
        if not completion.ok:
            raise _Stop(DispatchStatus.ROBOT_FAILED,
                        f"robot {robot}: step {step.index} ({step.action.kind.value} to "
                        f"{list(step.cell)}) failed: {completion.error}")  # fmt: skip
        cell, carrying = self.expected[node]
        state = completion.state
        if (state.cell, state.carrying) != (cell, carrying):
            raise _Stop(DispatchStatus.ROBOT_FAILED,
                        f"robot {robot}: reports {list(state.cell)} "
                        f"{'carrying' if state.carrying else 'empty'} after step {step.index} "
                        f"({step.action.kind.value}), expected {list(cell)} "
                        f"{'carrying' if carrying else 'empty'}")  # fmt: skip
        flying.popleft()
        self.done.add(node)
        self.number += 1
        sent, sent_at = self.sent_number.pop(node)
        done_at = max(completion.at, sent_at)
        self.emit(ActionDone(step.tick, robot, step.index, step.action.kind.value, step.cell,
                             sent, self.number, sent_at, done_at,
                             step.tick * self.settings.tick_seconds))  # fmt: skip
        self.emit(self.after[node])
        freed = {robot}
        for later in self.dependents[node]:
            self.missing[later] -= 1
            if not self.missing[later]:
                freed.add(steps[later].robot)
        return freed if self.sending else set()

    def on_lost(self, error: RobotError) -> None:
        robot = error.robot
        if robot is None or not 0 <= robot < self.graph.robots:
            raise _Stop(DispatchStatus.ROBOT_FAILED, f"the fleet failed: {error}")
        left = len(self.graph.of_robot[robot]) - sum(
            n in self.done for n in self.graph.of_robot[robot]
        )
        if not left:
            self.idle_lost.append(robot)
            return
        if self.lost is None:
            self.lost = robot
        self.flying[robot].clear()
        self.sending = False
        self.drain()
        step = self.graph.steps[next(n for n in self.graph.of_robot[robot] if n not in self.done)]
        raise _Stop(DispatchStatus.ROBOT_LOST,
                    f"robot {robot}: lost ({error}) with {left} step"
                    f"{'s' if left != 1 else ''} left, next {step.action.kind.value} to "
                    f"{list(step.cell)}")  # fmt: skip

    def drain(self) -> None:
        """Take in the acknowledgements of every order in flight (no more are sent)."""
        while self.in_flight():
            try:
                completions = self.fleet.wait(self.settings.timeout)
            except RobotError as error:
                if error.robot is None or not 0 <= error.robot < self.graph.robots:
                    raise _Stop(DispatchStatus.ROBOT_FAILED, f"the fleet failed: {error}") from None
                self.flying[error.robot].clear()
                continue
            if not completions:
                return
            for completion in completions:
                self.take(completion)

    def check_stop(self, stop: Callable[[], BaseException | None] | None) -> None:
        interruption = None if stop is None else stop()
        if interruption is not None and len(self.done) < len(self.graph):
            self.sending = False
            self.drain()
            raise _Stop(DispatchStatus.INTERRUPTED,
                        f"interrupted ({interruption}) with {len(self.done)} of "
                        f"{len(self.graph)} steps done")  # fmt: skip


def _outcomes(
    graph: ActionGraph, assignments: Iterable[Assignment], carrying_at_start: Sequence[bool] = ()
) -> tuple[list[tuple[Cell, bool]], list[Event]]:
    """For every step: the robot's cell and carrying after it, and the world event that
    tells it (tasks named by ``assignments``; relays marked as the lockstep driver does)."""
    cells = list(graph.starts)
    carrying = list(carrying_at_start) or [False] * graph.robots
    held: dict[int, Assignment] = {}
    pending = sorted(assignments, key=lambda a: a.tick)
    relay_cells: set[Cell] = set()
    expected: list[tuple[Cell, bool]] = []
    after: list[Event] = []
    position = 0
    for step in graph.steps:
        while position < len(pending) and pending[position].tick <= step.tick:
            held[pending[position].robot] = pending[position]
            position += 1
        robot, kind, cell = step.robot, step.action.kind, step.cell
        task = held[robot].task if robot in held else None
        event: Event
        if kind is ActionKind.MOVE:
            event = RobotMoved(step.tick, robot, cells[robot], cell, carrying[robot])
            cells[robot] = cell
        elif kind is ActionKind.PICK:
            event = TilePicked(step.tick, robot, cell, task, cell in relay_cells)
            relay_cells.discard(cell)
            carrying[robot] = True
        else:
            relay = robot in held and cell != held[robot].dropoff
            if relay:
                relay_cells.add(cell)
            event = TilePlaced(step.tick, robot, cell, task, relay)
            carrying[robot] = False
        expected.append((cells[robot], carrying[robot]))
        after.append(event)
    return expected, after
