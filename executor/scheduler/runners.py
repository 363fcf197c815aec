"""The scheduler's robots: what each is doing about its task (its phase), its track, its action
under way, and stopping a robot together with the robots whose tracks then meet it.

Cells are the workspace's flat indices.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

from tilebots.executor.search.paths import Track
from tilebots.robots.model import ActionKind


class Phase(enum.Enum):
    """What a robot is doing about its task."""

    IDLE = "idle"
    FETCHING = "fetching"
    """Walking to, or waiting on, a tile next to its task's pickup."""
    PICKING = "picking"
    CARRYING = "carrying"
    PLACING = "placing"
    RELAYING = "relaying"
    """Placing the carried tile on a relay cell, for a robot ahead to take it on."""
    COLLECTING = "collecting"
    """Walking to, or waiting on, a tile next to a relay tile, to carry it on to the dropoff."""


# A relayed tile stays in flight from its first pick to its last place: its dropoff is kept
# reachable and its robot keeps the urgency of a carrier.
IN_FLIGHT = (Phase.PICKING, Phase.CARRYING, Phase.PLACING, Phase.RELAYING, Phase.COLLECTING)


@dataclass(frozen=True)
class Relay:
    """A planned hand-over: walk to ``spot``, place the tile on ``cell``, robot ``to`` takes it;
    meanwhile robot ``to`` comes to ``meet`` (a tile next to ``cell``, or next to ``spot``
    when it must stand on ``spot`` to pick) and waits there."""

    spot: int
    cell: int
    to: int
    meet: int


@dataclass(frozen=True)
class Meeting:
    """A robot's walk to meet a carrier: it waits on ``cell`` for the tile of task ``task``."""

    cell: int
    task: int


class Runner:
    """The scheduler's mutable view of one robot."""

    __slots__ = (
        "action",
        "blocked",
        "busy_until",
        "carrying",
        "cell",
        "meeting",
        "passed",
        "phase",
        "relay",
        "robot",
        "stuck_until",
        "task",
        "track",
    )

    def __init__(self, robot: int, cell: int) -> None:
        self.robot = robot
        self.cell = cell
        self.track = Track.hold(0, cell)
        self.carrying = False
        self.task: int | None = None
        self.phase = Phase.IDLE
        self.action: tuple[ActionKind, int] | None = None
        self.busy_until = 0
        # Consecutive ticks a carrier found its way to the dropoff barred by robots.
        self.blocked = 0
        self.relay: Relay | None = None
        self.meeting: Meeting | None = None  # a carrier's relay planned for this robot
        self.passed: int | None = None  # a task it handed to the robot barring its way
        # After a failed attempt to step aside, when to try again: a robot boxed in now is
        # rarely free a tick later, and each attempt is a full search.
        self.stuck_until = 0

    def free(self, tick: int) -> bool:
        """Whether the robot may be given something to do on ``tick``."""
        return self.action is None and self.track.end < tick

    @property
    def in_flight(self) -> bool:
        """Whether the robot's tile is in flight (picked, carried, placed or relayed)."""
        return self.phase in IN_FLIGHT

    @property
    def may_take(self) -> bool:
        """Whether the robot may take a relayed tile over: it has no tile and no action."""
        return self.action is None and self.phase in (Phase.IDLE, Phase.FETCHING)


def priority(runner: Runner, tasks: int) -> tuple[int, int, int]:
    """Most urgent first: carrying, then fetching by task index, then idle (``tasks``: how
    many tasks there are, the index an idle robot counts with)."""
    if runner.meeting is not None and runner.phase is Phase.IDLE:
        # Coming to take a tile in flight over: as urgent as fetching that tile.
        return (1, runner.meeting.task, runner.robot)
    rank = 0 if runner.phase in IN_FLIGHT else 1 if runner.phase is Phase.FETCHING else 2
    task = runner.task if runner.task is not None else tasks
    return (rank, task, runner.robot)


def stop(runners: Sequence[Runner], runner: Runner, tick: int) -> None:
    """Stop ``runner`` where it stands; robots whose tracks cross that cell stop too.

    A worklist, each robot stopped once: two robots held on one cell would otherwise stop
    each other without end."""
    stopped = {id(runner)}
    pending = [runner]
    while pending:
        current = pending.pop()
        current.track = Track.hold(tick - 1, current.cell)
        for other in runners:
            if id(other) not in stopped and other.track.uses(current.cell, tick):
                stopped.add(id(other))
                pending.append(other)
