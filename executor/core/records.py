"""The records the stages of the executor share: who took which task when
(:class:`Assignment`), what a scheduling produced (:class:`Scheduling`, with its
:class:`SchedulingStatus`), and which waits of a robot are the first ticks of a longer
action (:func:`busy_ticks`)."""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

from tilebots.maps.tilemap import Cell
from tilebots.robots.model import Action, ActionKind, Durations


@dataclass(frozen=True)
class Assignment:
    """``robot`` took ``task`` (pickup, dropoff) at the start of ``tick``."""

    tick: int
    robot: int
    task: int
    pickup: Cell
    dropoff: Cell


class SchedulingStatus(enum.Enum):
    FINISHED = "finished"
    BLOCKED = "blocked"
    """The robots kept each other from moving even with one robot acting on tasks."""
    LONGER = "longer"
    """Stopped at the caller's ``longest`` ticks: it could not be shorter than a schedule the
    caller already has."""


@dataclass(frozen=True)
class Scheduling:
    """What the scheduler produced; ``ticks`` is empty unless the status is FINISHED."""

    status: SchedulingStatus
    ticks: tuple[tuple[Action, ...], ...]
    assignments: tuple[Assignment, ...]
    message: str
    fallbacks: int
    """How many times a stall made one robot fewer act on tasks."""
    relays: int = 0
    """How many times a carrier put its tile down for another robot to carry on."""
    order: tuple[int, ...] = ()
    """The plan's moves in the order their tiles were first picked: a valid plan with the
    same goal (docs/executor.md, "The concurrency rule")."""
    stalled: int | None = None
    """BLOCKED: the move that could not be carried out."""
    rescues: int = 0
    """How many stalls a joint search resolved (joint/rescue.py, ``rescue``)."""
    why: str = ""
    """BLOCKED: why, in words (the end of the message)."""


def busy_ticks(actions: Sequence[Action], durations: Durations) -> list[bool]:
    """For one robot's actions tick by tick: which waits are the first ticks of a longer
    action (an action of ``d`` ticks is written as ``d - 1`` waits and then itself)."""
    busy = [False] * len(actions)
    for t, action in enumerate(actions):
        if action.kind is ActionKind.WAIT:
            continue
        for k in range(max(t - durations.of(action.kind) + 1, 0), t):
            if actions[k].kind is ActionKind.WAIT:
                busy[k] = True
    return busy
