"""The portfolio of the executor's front door (planning.py): the state of one call across
its attempts (the results by robot count and starts, for the result for ``k`` robots builds
on those for fewer; the termination (a time budget, planner/termination.py) and how long the
last attempt took; the plan validations
and lower bounds on the makespan, each computed once; whether another attempt may still beat
the best schedule found), and what else is tried: the other orders of the moves
(reorder.py), eager relays, and the second choices after a BLOCKED descent.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

from tilebots.executor.core.bounds import makespan_bound, single_robot_bound
from tilebots.executor.core.records import Scheduling, SchedulingStatus
from tilebots.executor.core.tasks import tasks_of
from tilebots.executor.improve.reorder import scheduled_order, spread_order
from tilebots.executor.results import ExecutionResult
from tilebots.executor.settings import ExecutionSettings
from tilebots.executor.starts import spread_starts
from tilebots.maps.tilemap import Cell
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.planner.termination import Never, Progress, Termination, TimeLimit
from tilebots.planner.validator import Validation, validate_plan
from tilebots.robots.model import Durations

NO_PROGRESS = Progress()
"""What the executor tells a termination: it counts no nodes, only its clock and a cancel
matter."""


def budget_termination(seconds: float | None) -> Termination:
    """A time budget as a termination (not started): ``None`` is no limit."""
    return Never() if seconds is None else TimeLimit(seconds)


@dataclass
class Search:
    """What one call of the front door has found so far: the results by robot count and
    given starts (results for fewer robots are reused), and the termination that ends the
    search for shorter schedules (``settings.time_budget`` as a clock, or the caller's)."""

    termination: Termination
    """Started: its clock runs from the call's start."""
    budget: float | None = None
    """The time budget in seconds (for messages; ``None``: the caller's termination)."""
    results: dict[tuple[int, tuple[Cell, ...] | None], ExecutionResult] = field(
        default_factory=dict
    )
    built: dict[tuple[int, tuple[Cell, ...] | None], ExecutionResult] = field(
        default_factory=dict
    )
    """The results as the stages before the hand-over built them (planning.py): what the
    schedules for more robots build on, so the hand-over changes no other robot count's."""
    last_attempt: float = 0.0
    """Seconds (on the termination's clock) the last schedule took to build: the next one
    takes about as long (the attempts differ in how many robots act at once, not in the
    ticks to simulate)."""
    validated: dict[int, tuple[Plan, Validation]] = field(default_factory=dict)
    """The validation of each plan by its identity (the plan kept, so the id stays its own)."""
    floors: dict[tuple[int, int, Durations], tuple[Plan, int]] = field(default_factory=dict)
    """The lower bound on the makespan by plan (its identity), robot count (0: one robot
    with its walks, :func:`single_robot_bound`) and durations."""
    own: dict[tuple[int, tuple[Cell, ...] | None], tuple[Scheduling, tuple[int, ...], Plan]] = (
        field(default_factory=dict)
    )
    """Where a result is a schedule for fewer robots with the others parked (planning.py),
    the robots' own best schedule, its starts and the order of its moves, by the result's key:
    robots parked into it may come out faster than into the result."""

    @classmethod
    def of(cls, settings: ExecutionSettings, termination: Termination | None = None) -> Search:
        """The search of one call: ``termination`` (started here), or by default
        ``settings.time_budget`` seconds from now (none: no limit)."""
        if termination is not None:
            return cls(termination.started())
        budget = settings.time_budget
        return cls(budget_termination(budget).started(), budget)

    def validation(self, problem: Problem, plan: Plan) -> Validation:
        """:func:`validate_plan` (whether the plan is valid, no costs), once per plan of the
        search (every robot count asks)."""
        key = id(plan)
        known = self.validated.get(key)
        if known is None or known[0] is not plan:
            known = self.validated[key] = (plan, validate_plan(problem, plan, costs=False))
        return known[1]

    @contextmanager
    def timed(self) -> Iterator[None]:
        """Times one schedule built (:attr:`last_attempt`) on the termination's clock."""
        before = self.termination.remaining()
        try:
            yield
        finally:
            after = self.termination.remaining()
            if math.isfinite(before):
                self.last_attempt = before - after

    def late(self) -> bool:
        """Whether the termination has fired, or its clock would run out before another
        schedule is built (one takes about as long as the last one)."""
        return self.spent() or self.termination.remaining() < self.last_attempt

    def spent(self) -> bool:
        """Whether the termination has fired (no look ahead)."""
        return self.termination.done(NO_PROGRESS)

    def out_of_time(self) -> str | None:
        """For a stalled attempt: why it ends at once when the budget is spent, else
        ``None`` (the scheduler's ``out_of_time``)."""
        if not self.spent():
            return None
        if self.budget is None:
            return "they stalled when the scheduling was stopped"
        return f"they stalled past the scheduling budget of {self.budget:g} s"

    def floor(self, problem: Problem, plan: Plan, settings: ExecutionSettings) -> int:
        """The lower bound on the makespan (bounds.py) of ``plan`` for ``settings.robots``."""
        return self._bound(problem, plan, settings.robots, settings.durations)

    def least(self, problem: Problem, plan: Plan, robots: int, durations: Durations) -> int:
        """A lower bound on any makespan of ``plan`` for ``robots`` robots: :meth:`floor`,
        and for one robot, which does the moves in order, its walks between them too."""
        floor = self._bound(problem, plan, robots, durations)
        return floor if robots > 1 else max(floor, self._bound(problem, plan, 0, durations))

    def _bound(self, problem: Problem, plan: Plan, robots: int, durations: Durations) -> int:
        """:func:`makespan_bound` for ``robots`` robots; ``0``: :func:`single_robot_bound`."""
        key = (id(plan), robots, durations)
        known = self.floors.get(key)
        if known is None or known[0] is not plan:
            if robots:
                bound = makespan_bound(problem.workspace, plan.moves, robots, durations).value
            else:
                bound = single_robot_bound(problem.workspace, plan.moves, durations)
            known = self.floors[key] = (plan, bound)
        return known[1]

    def goes_on(
        self, problem: Problem, plan: Plan, settings: ExecutionSettings, best: Scheduling
    ) -> bool:
        """Whether another attempt may beat ``best``: the time budget lasts and ``best`` (if
        it finished) is longer than the lower bound on the makespan, which none beats."""
        if self.late():
            return False
        if best.status is not SchedulingStatus.FINISHED:
            return True
        return len(best.ticks) > self.floor(problem, plan, settings)


def reorders(
    problem: Problem, plan: Plan, starts: tuple[int, ...], settings: ExecutionSettings
) -> Iterator[tuple[int, ...]]:
    """The valid orders of the plan's moves tried for several robots (reorder.py): by list
    scheduling on estimated times, then spread out. Neither is better on every map, and
    robots that get in each other's way make the outcome hard to foresee: the faster wins."""
    robots = settings.robots
    yield scheduled_order(problem.start, plan.moves, starts, settings.durations, 4 * robots + 4)
    yield spread_order(problem.start, plan.moves, robots, 2 * robots + 2)


def with_eager_relays(settings: ExecutionSettings) -> ExecutionSettings:
    """``settings`` with eager relays: a carrier barred for one (longest) action relays."""
    scheduler = replace(settings.scheduler, relay_patience=settings.durations.longest)
    return replace(settings, scheduler=scheduler)


def second_choices(
    problem: Problem, plan: Plan, starts: tuple[int, ...], settings: ExecutionSettings
) -> list[tuple[tuple[int, ...], ExecutionSettings]]:
    """What to try, in order, when every attempt is BLOCKED (several robots only).

    First eager relays: a carrier hands its tile over after one blocked tick (the longest
    action) instead of first waiting for the others to make way; it costs place and pick
    ticks where waiting would have done, so it is not the first choice. Then, when the
    starts were chosen, robots started next to the first pickups may have got in each
    other's way: start them spread out on wide parts of the structure, with eager relays.
    """
    if settings.robots == 1:
        return []
    choices = []
    eager = with_eager_relays(settings)
    if settings.scheduler.relays:
        choices.append((starts, eager))
    if settings.starts is None:
        choices.append((spread_starts(problem, settings.robots, tasks_of(plan.moves)), eager))
    return choices
