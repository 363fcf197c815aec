"""The robot port: the one interface through which the executor drives a robot, and the fleet
that drives all of a run's robots one tick at a time.

The simulated robot (robots/simulated.py) is one port; a hardware bridge (Zenoh) is another.
A port checks what the robot alone can know (adjacency, carrying); the world's rules (tiles,
other robots, connectivity) are the executor's business. The executor drives a
:class:`RobotFleet`: every robot's action of a tick at once, so a fleet over a network sends
them together and waits for their acknowledgements together (a tick costs one round trip, not
one per robot). :class:`PortFleet` makes a fleet of individual ports.

Robots that each run at their own pace are an :class:`ActionFleet` instead: the executor sends
each robot its next actions (:class:`Order`) as soon as what they depend on is done, and the
robots report every action done (:class:`Completion`) when it is.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from tilebots.robots.model import Action, RobotState


class RobotError(RuntimeError):
    """A robot refused or failed an action; the message names the robot and the action.

    ``robot`` is the failing robot's id when the raiser knows it (a fleet always does).
    """

    def __init__(self, message: str, robot: int | None = None) -> None:
        super().__init__(message)
        self.robot = robot


class RobotPort(Protocol):
    """A robot the executor can command, one action per tick."""

    @property
    def robot(self) -> int:
        """The robot's id."""
        ...

    def state(self) -> RobotState:
        """The robot's cell and whether it carries a tile."""
        ...

    def perform(self, action: Action, tick: int) -> RobotState:
        """Carry out ``action`` on ``tick`` and return the state after it (raises RobotError)."""
        ...


class RobotFleet(Protocol):
    """All the robots of a run, driven in lockstep: one call per tick."""

    def states(self) -> Sequence[RobotState]:
        """Every robot's state, by robot id."""
        ...

    def perform(self, actions: Sequence[Action], tick: int) -> Sequence[RobotState]:
        """Carry out every robot's action of ``tick`` (one per robot, by robot id) and return
        the states after them; raises :class:`RobotError` naming the robot that failed."""
        ...


class PortFleet:
    """A fleet of individual ports, driven one after the other within a tick."""

    def __init__(self, ports: Sequence[RobotPort]) -> None:
        self.ports = tuple(ports)

    def states(self) -> Sequence[RobotState]:
        return [port.state() for port in self.ports]

    def perform(self, actions: Sequence[Action], tick: int) -> Sequence[RobotState]:
        states = []
        for action in actions:
            try:
                states.append(self.ports[action.robot].perform(action, tick))
            except RobotError as error:
                if error.robot is None:
                    error.robot = action.robot
                raise
        return states


@dataclass(frozen=True, slots=True)
class Order:
    """One action sent to a robot that runs at its own pace: the robot's ``sequence``-th action
    of the run (0-based, waits not counted), ``ticks`` its planned duration. A robot carries
    its orders out one after the other in sequence order, each once."""

    robot: int
    sequence: int
    action: Action
    ticks: int = 1


@dataclass(frozen=True, slots=True)
class Completion:
    """A robot's report that its order ``sequence`` is done (``error`` empty) or failed, its
    state after it, and ``at``: the fleet clock's seconds since the run started."""

    robot: int
    sequence: int
    state: RobotState
    at: float
    error: str = ""

    @property
    def ok(self) -> bool:
        return not self.error


class ActionFleet(Protocol):
    """All the robots of a run, each running at its own pace: orders go out to a robot as soon
    as the dispatcher allows them (a robot may hold a short queue), completions come back as
    they happen. The fleet owns the clock: virtual in simulation (:meth:`wait` advances it to
    the next completion, no sleeping), the wall clock for real robots."""

    def states(self) -> Sequence[RobotState]:
        """Every robot's state, by robot id."""
        ...

    def now(self) -> float:
        """Seconds since the run started, on the fleet's clock."""
        ...

    def send(self, orders: Sequence[Order]) -> None:
        """Queue ``orders`` at their robots (never blocks for their completion)."""
        ...

    def wait(self, timeout: float | None = None) -> Sequence[Completion]:
        """The completions that came in since the last call, waiting for at least one (at most
        ``timeout`` seconds of the fleet's clock; ``[]`` when it passed with none). Raises
        :class:`RobotError` naming a robot that is lost (its bridge gone, retries used up)."""
        ...
