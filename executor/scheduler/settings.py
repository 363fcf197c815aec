"""How the scheduler works: :class:`SchedulerSettings`, which the front door's settings hold
and the descent varies (how many robots act at once, relays, the stall searches)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SchedulerSettings:
    """How the scheduler works.

    ``max_active`` caps the robots acting on tasks at once (``None``: all of them; the others
    only step out of the way); ``swap_targets`` lets a closer free robot take over a task not
    yet picked; ``stall_ticks`` is how long without a pick or a place counts as a stall
    (``None``: ``(4 (n + k) + 40)`` times the longest action); ``search_budget`` caps the
    states one space-time search may expand; ``relays`` lets a carrier blocked by a robot
    that cannot make way hand its tile over to that robot (docs/executor.md, "Relays") after
    ``relay_patience`` ticks blocked (``None``: ``(k + 4)`` times the longest action).
    """

    max_active: int | None = None
    swap_targets: bool = True
    stall_ticks: int | None = None
    search_budget: int = 50_000
    relays: bool = True
    relay_patience: int | None = None
    stall_search: int = 500
    """States a joint search may reach at a stall, before any fallback (joint/rescue.py; 0:
    none)."""
    stall_search_misses: int = 2
    """Stalls of one attempt are searched (also after fallbacks) until this many searches
    found nothing or led to a block: each such miss costs a stall's simulation, and a
    rescued attempt goes on with the same count."""
    stall_search_moves: int = 100
    """Plans of at most this many moves get the joint search at a stall."""
    shortcuts: bool = True
    """Robots whose decision changed nothing sleep (sleepers.py), and a search that found for
    certain that there is no track is not run again while nothing it reads changed
    (traffic.py). They only save work: ``False`` (every robot decides every tick, every
    search runs) gives the same schedules, slower; a test compares the two."""
