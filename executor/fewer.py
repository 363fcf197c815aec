"""Never slower than fewer robots: the best schedules for fewer robots, in several timings,
with the other robots parked out of their way (improve/parking.py), the fastest kept where it
beats the robots' own (the front door's park stage, planning.py; docs/executor.md, "Never
slower")."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import replace

from tilebots.executor.compaction import compacted
from tilebots.executor.core.records import Scheduling, SchedulingStatus
from tilebots.executor.improve.parking import Parked, parking_candidates, with_parked
from tilebots.executor.improve.retiming import retimed
from tilebots.executor.portfolio import Search
from tilebots.executor.results import ExecutionResult
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem

PARKING_TRIES = 6
"""How many start tiles a parked robot is tried on, best first, when the starts are chosen."""

PAUSES = 1_000
"""The most ticks inserted into a schedule for fewer robots to park the others (parking.py)."""

REGAINED = 8
"""Ticks inserted for parked robots beyond those that keep the schedule shorter than the best
so far, in the hope that retiming wins them back (it delays only the robots that meet them)."""


def with_fewer_acting(
    problem: Problem,
    plan: Plan,
    settings: ExecutionSettings,
    starts: tuple[int, ...],
    search: Search,
    shorter_than: int | None,
    schedule_for: Callable[[ExecutionSettings], ExecutionResult],
) -> tuple[int, tuple[Parked, Plan] | None, int | None]:
    """How many schedules were built for fewer robots, and the fastest of the best schedules
    for fewer robots (each the best with at most that many acting) in which the other robots
    can be parked out of the way (parking.py; the ticks it inserts counted), so that more
    robots are never slower than fewer where the surplus can be parked without ticks
    inserted, with the order of the moves it used: ``None`` when there is none shorter than
    ``shorter_than`` ticks (``None``: any length); and the makespan of the fastest schedule
    for fewer robots (``None``: none was built). ``schedule_for`` is the front door's own
    result for other settings (fewer robots), shared across the call."""
    robots = settings.robots
    if robots == 1 or not settings.portfolio or not settings.uses("parking"):
        return 0, None, None
    if shorter_than is not None and shorter_than <= search.floor(problem, plan, settings):
        return 0, None, None  # nothing beats a schedule at the lower bound
    workspace = problem.workspace
    fewer: list[ExecutionResult] = []
    for count in range(robots - 1, 0, -1):
        # Long plans and a spent budget: only the one-robot schedule, by far the cheapest.
        if count > 1 and (search.late() or len(plan.moves) > settings.fewer_robots_moves):
            continue
        if shorter_than is not None and shorter_than <= search.least(
            problem, plan, count, settings.durations
        ):
            continue  # no schedule for that many robots beats the one found (bounds.py)
        given = None if settings.starts is None else settings.starts[:count]
        alone = replace(settings, robots=count, starts=given, compare_single=False)
        result = schedule_for(alone)
        if result.schedule is not None:
            fewer.append(result)
    attempts = sum(r.attempts for r in fewer)
    # What to park the other robots into: the best schedule for each smaller count, and
    # where that one has robots parked itself, also those robots' own best schedule.
    bases: list[tuple[Scheduling, tuple[int, ...], Plan]] = []
    for result in fewer:
        assert result.schedule is not None and result.executed is not None
        sub = Scheduling(
            SchedulingStatus.FINISHED,
            result.schedule.ticks,
            result.assignments,
            result.message,
            result.fallbacks,
            result.relays,
        )
        bases.append((sub, tuple(workspace.index(c) for c in result.starts), result.executed))
        own = own_of(search, settings, len(result.starts))
        if own is not None:
            bases.append(own)
    best: tuple[Parked, Plan] | None = None
    for sub, sub_starts, executed in sorted(bases, key=lambda b: (len(b[0].ticks), -len(b[1]))):
        # Pauses inserted for the parked robots lengthen the schedule: worth it only while it
        # stays shorter than the best so far.
        bar = shorter_than if best is None else len(best[0].scheduling.ticks)
        slack = PAUSES if bar is None else min(PAUSES, bar - 1 - len(sub.ticks))
        if slack < 0:
            break
        count = len(sub_starts)
        if settings.starts is None:
            tries = parking_candidates(problem, sub, sub_starts)[:PARKING_TRIES]
            candidates = [tries] * (robots - count)
        else:
            candidates = [[s] for s in starts[count:]]
        durations, relays = settings.durations, settings.scheduler.relays
        for timed in timings(problem, plan, settings, sub, sub_starts):
            bar = shorter_than if best is None else len(best[0].scheduling.ticks)
            if bar is not None and len(timed.ticks) >= bar:
                continue
            # Retiming wins back some of the ticks inserted: a few more may still pay.
            slack = PAUSES if bar is None else min(PAUSES, bar - 1 - len(timed.ticks) + REGAINED)
            embedded = with_parked(
                problem,
                timed,
                range(count),
                robots,
                sub_starts,
                candidates,
                slack,
                durations,
                relays,
            )
            if embedded is None:
                continue
            # The ticks inserted for the parked robots delay only the robots that meet them.
            shorter = compacted(
                problem, plan, embedded.starts, settings, embedded.scheduling, False
            )
            if bar is None or len(shorter.ticks) < bar:
                best = (replace(embedded, scheduling=shorter), executed)
    quickest = min((r.schedule.makespan for r in fewer if r.schedule is not None), default=None)
    return attempts, best, quickest


def timings(
    problem: Problem,
    plan: Plan,
    settings: ExecutionSettings,
    scheduling: Scheduling,
    starts: tuple[int, ...],
) -> Iterator[Scheduling]:
    """``scheduling`` and, where schedules are retimed, the same with some of its robots'
    actions put off as late as the others allow (retiming.py): all of them, each alone, all
    but each one. Where a robot waits, early or late, decides where an extra robot finds
    room to pass: on the paper and 30x30 maps each of these won somewhere."""
    yield scheduling
    if len(plan.moves) > settings.retime_moves or not settings.uses("parking-timings"):
        return
    robots = range(len(starts))
    subsets = [tuple(robots)]
    subsets += [(r,) for r in robots] + [tuple(o for o in robots if o != r) for r in robots]
    for late in dict.fromkeys(s for s in subsets if s):
        yield retimed(problem, scheduling, starts, settings.durations, late)


def own_of(
    search: Search, settings: ExecutionSettings, count: int
) -> tuple[Scheduling, tuple[int, ...], Plan] | None:
    """Where the result for ``count`` robots has robots parked, those robots' own best
    schedule, its starts and the order of its moves (``None`` otherwise)."""
    if not settings.uses("parking-into-own"):
        return None
    return search.own.get((count, None if settings.starts is None else settings.starts[:count]))
