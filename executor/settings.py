"""The executor's settings: how many robots, where they start, how long actions take, the
scheduler's settings, and which of the front door's strategies are tried on which plans
(docs/executor.md, "Stages")."""

from __future__ import annotations

from dataclasses import dataclass, field

from tilebots.executor.scheduler.settings import SchedulerSettings
from tilebots.executor.strategies import STRATEGIES, check_strategies
from tilebots.maps.tilemap import Cell
from tilebots.robots.model import Durations


@dataclass(frozen=True)
class ExecutionSettings:
    """``robots`` robots on ``starts`` (``None``: chosen on start tiles and reported; a plan's
    ``robot_start`` is used for a single robot); ``durations`` of the actions;
    ``compare_single`` also schedules one robot to report the speed-up; ``portfolio`` goes on
    trying fewer robots acting at once while that shortens the schedule, instead of stopping
    at the first schedule that finishes; with it, a plan of at most ``eager_relay_moves``
    moves whose schedule needed relays or fallbacks is scheduled again with eager relays
    (docs/executor.md, "Relays") and the shorter schedule kept, and the best schedules for
    fewer robots are tried with the others parked (docs/executor.md, "Never slower")."""

    robots: int = 1
    starts: tuple[Cell, ...] | None = None
    durations: Durations = field(default_factory=Durations)
    scheduler: SchedulerSettings = field(default_factory=SchedulerSettings)
    compare_single: bool = False
    portfolio: bool = True
    eager_relay_moves: int = 500
    reorder_moves: int = 500
    """Plans of at most this many moves are also scheduled in other valid orders (reorder.py:
    by list scheduling, spread out) when several robots act, and the fastest order is kept."""
    retime_moves: int = 500
    """Several robots' schedules of plans of at most this many moves are retimed (retiming.py:
    each action as early as the actions it depends on allow) where that shortens them."""
    fewer_robots_moves: int = 500
    """Plans of at most this many moves are scheduled for every smaller robot count too, to
    park the surplus robots (never slower than fewer robots); longer ones for one robot only
    (never slower than one robot)."""
    descent_moves: int = 500
    """On plans of more than this many moves the descent to fewer acting robots stops at the
    first schedule that finishes without a stall (docs/executor.md, "Fallbacks"): there, on
    wide structures, fewer acting robots were never faster, and each attempt costs seconds."""
    segment_moves: int = 600
    """Several robots' plans of more than this many moves are scheduled in segments of about
    equal length, at most this many moves each, side by side on the machine's cores
    (segments.py; docs/executor.md, "Segments"; 0: never)."""
    workers: int | None = None
    """Processes that schedule the segments (``None``: one per core this process may use);
    the schedule is the same with any number."""
    joint_budget: int = 20_000
    """States a joint search may reach when every attempt ends BLOCKED (docs/executor.md,
    "Joint search"; 0: none)."""
    time_budget: float | None = None
    """Seconds the portfolio may spend (``None``: no limit; the default termination of
    :func:`~tilebots.executor.planning.plan_schedule`): once a schedule has finished, no
    further attempt is started past it, nor one that would likely end past it (the last
    attempt's time ahead). The descent's first attempt, its last resort after a BLOCKED one
    and the one-robot schedule always run; reorders, eager relays and the schedules for other
    fewer robots are skipped once it is spent. A budget makes the schedule depend on the
    machine's speed (docs/executor.md, "Invariants")."""
    without: frozenset[str] = frozenset()
    """Strategies not to try, by name (strategies.py; docs/executor.md, "Stages"): to
    measure what each buys. The schedule is checked by the rules whatever built it."""

    def __post_init__(self) -> None:
        if isinstance(self.without, str):  # one name would be read letter by letter
            raise TypeError("without: a collection of strategy names, not one string")
        object.__setattr__(self, "without", frozenset(self.without))  # any iterable of names
        check_strategies(self.without)

    def uses(self, strategy: str) -> bool:
        """Whether the strategy of that name (strategies.py) may be tried."""
        if strategy not in STRATEGIES:
            raise KeyError(f"unknown strategy {strategy!r}")  # a typo in the caller
        return strategy not in self.without
