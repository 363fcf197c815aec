"""What the executor's front door returns: the status of a call and its result (the checked
schedule, its metrics, the starts, the order the moves were executed in, and what the
scheduling took)."""

from __future__ import annotations

import enum
from dataclasses import dataclass

from tilebots.executor.core.metrics import Metrics
from tilebots.executor.core.records import Assignment
from tilebots.executor.core.schedule import Schedule
from tilebots.maps.tilemap import Cell
from tilebots.planner.plan import Plan


class ExecutionStatus(enum.Enum):
    FINISHED = "finished"
    INVALID_PLAN = "invalid plan"
    REFUSED = "refused"
    """Bad robot count or starts; nothing was scheduled."""
    BLOCKED = "blocked"
    """The robots block each other on this structure; nothing was executed."""
    ROBOT_FAILED = "robot failed"
    """A robot port failed mid-run (or disagreed with the schedule); the schedule is kept and
    the ticks before the failure were carried out (the message names the tick)."""


@dataclass(frozen=True)
class ExecutionResult:
    status: ExecutionStatus
    message: str
    schedule: Schedule | None = None
    metrics: Metrics | None = None
    starts: tuple[Cell, ...] = ()
    starts_chosen: bool = False
    fallbacks: int = 0
    seconds: float = 0.0
    """Time spent building the schedule (without the single-robot comparison)."""
    assignments: tuple[Assignment, ...] = ()
    attempts: int = 0
    """Schedules built (with fewer robots acting at once each time) to find this one."""
    relays: int = 0
    """Tiles put down by one robot for another to carry on (docs/executor.md, "Relays")."""
    dropped_observers: tuple[str, ...] = ()
    """Observers detached because they raised (name and error), while the run went on."""
    parked: tuple[int, ...] = ()
    """Robots that never pick or place, only walk out of the way and wait: the schedule of
    fewer acting robots was the fastest (docs/executor.md, "Never slower")."""
    segments: int = 1
    """How many segments the plan was scheduled in, side by side (segments.py)."""
    executed: Plan | None = None
    """The plan's moves in the order the robots picked them: a valid plan with the same goal
    (the plan itself unless moves were reordered)."""

    @property
    def finished(self) -> bool:
        return self.status is ExecutionStatus.FINISHED
