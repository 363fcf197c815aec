"""What a scheduler tells its stall hook (the joint search's rescue, joint/rescue.py) when no
tile has been picked or placed for long, before any fallback: :class:`Stall`, the attempt it
belongs to (:class:`Attempt`) and the searches that attempt has spent
(:class:`StallSearches`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from tilebots.executor.core.records import Assignment, Scheduling
from tilebots.executor.scheduler.settings import SchedulerSettings
from tilebots.planner.move import Move
from tilebots.planner.problem import Problem
from tilebots.robots.model import Action, Durations


@dataclass
class StallSearches:
    """What the joint searches at the stalls of one attempt have spent and found nothing
    for (joint/rescue.py), shared by the schedulers that carry on after a rescue: a
    deterministic search that found nothing once is not run again."""

    misses: int = 0
    """Stalls where the searches found nothing, or the schedule after what they found
    blocked."""
    failed: set[tuple] = field(default_factory=set)
    """The searches (situation, moves to start, acting robots) that found nothing."""


@dataclass(frozen=True)
class Attempt:
    """Where an attempt stands: how many robots act on tasks, the moves completed since the
    last fallback, and its stall searches (shared by the schedulers that carry it on)."""

    active: int
    completed_since_fallback: int
    searches: StallSearches


@dataclass(frozen=True)
class Stall:
    """What a stall hook is told of a scheduler that stalled, before any fallback: its
    problem, moves, starts, durations, settings and time budget, the move that could not be
    carried out, the last tick with progress, the ticks and assignments so far, the fallbacks
    taken, the attempt to carry on (``Scheduler.carrying_on``) and the hook itself."""

    problem: Problem
    moves: tuple[Move, ...]
    starts: tuple[int, ...]
    durations: Durations
    settings: SchedulerSettings
    out_of_time: Callable[[], str | None] | None
    stalled: int
    last_progress: int
    ticks: tuple[tuple[Action, ...], ...]
    assignments: tuple[Assignment, ...]
    fallbacks: int
    attempt: Attempt
    hook: StallHook



StallHook = Callable[[Stall], "Scheduling | None"]
"""Called at a stall before any fallback (the joint search's rescue, joint/rescue.py): the
whole schedule, or ``None`` to fall back as usual."""
