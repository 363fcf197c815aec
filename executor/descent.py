"""The robots' own best schedule, every robot free to act, as the front door (planning.py)
builds it: attempts with ``m`` robots acting at once, ``m`` from all of them down to one (the
descent, docs/executor.md "Fallbacks"); with several robots, the plan's moves in other valid
orders too (reorder.py); eager relays where the robots got in each other's way, and second
choices of starts and settings after a BLOCKED descent (portfolio.py).
"""

from __future__ import annotations

from dataclasses import replace

from tilebots.executor.check.replay import accepted
from tilebots.executor.core.records import Scheduling, SchedulingStatus
from tilebots.executor.joint.rescue import rescue
from tilebots.executor.portfolio import Search, reorders, second_choices, with_eager_relays
from tilebots.executor.scheduler.loop import Scheduler
from tilebots.executor.scheduler.settings import SchedulerSettings
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem


def own_scheduling(
    problem: Problem,
    plan: Plan,
    starts: tuple[int, ...],
    settings: ExecutionSettings,
    search: Search,
) -> tuple[Scheduling, tuple[int, ...], int, Plan]:
    """The best schedule with every robot free to act (fewer acting at once included), the
    starts it uses, how many schedules were built, and the order of the moves it used: the
    plan's, or with several robots another valid order (reorder.py) when that is faster."""
    scheduling, used, attempts = _in_order(problem, plan, starts, settings, search)
    if (
        settings.robots > 1
        and settings.portfolio
        and settings.uses("reorder")
        and len(plan.moves) <= settings.reorder_moves
    ):
        best: tuple[Scheduling, tuple[int, ...], Plan] = (scheduling, used, plan)
        tried = {tuple(range(len(plan.moves)))}
        for order in reorders(problem, plan, starts, settings):
            if not search.goes_on(problem, plan, settings, best[0]):
                break
            if order in tried:
                continue
            tried.add(order)
            moved = Plan(tuple(plan.moves[i] for i in order))
            other, other_starts, more = _in_order(problem, moved, starts, settings, search)
            attempts += more
            if other.status is SchedulingStatus.FINISHED and (
                best[0].status is SchedulingStatus.BLOCKED or len(other.ticks) < len(best[0].ticks)
            ):
                best = (other, other_starts, moved)
        scheduling, used, plan = best
    return scheduling, used, attempts, plan


def _in_order(
    problem: Problem,
    plan: Plan,
    starts: tuple[int, ...],
    settings: ExecutionSettings,
    search: Search,
) -> tuple[Scheduling, tuple[int, ...], int]:
    """The best schedule of the moves in the plan's order, and its starts."""
    scheduling, attempts = _best_scheduling(problem, plan, starts, settings, search)
    if (
        scheduling.status is SchedulingStatus.FINISHED
        and (scheduling.relays or scheduling.fallbacks)
        and settings.portfolio
        and settings.uses("eager-relays")
        and len(plan.moves) <= settings.eager_relay_moves
        and search.goes_on(problem, plan, settings, scheduling)
    ):
        # The robots got in each other's way: on a narrow structure eager relays often beat
        # waiting for the way to clear; a short plan can afford to try both.
        eager, more = _best_scheduling(problem, plan, starts, with_eager_relays(settings), search)
        attempts += more
        if eager.status is SchedulingStatus.FINISHED and len(eager.ticks) < len(scheduling.ticks):
            scheduling = eager
    retries = second_choices(problem, plan, starts, settings)
    for retry_starts, retry_settings in retries if settings.uses("second-choices") else ():
        if scheduling.status is not SchedulingStatus.BLOCKED or search.spent():
            break
        retry, more = _best_scheduling(problem, plan, retry_starts, retry_settings, search)
        attempts += more
        if retry.status is SchedulingStatus.FINISHED:
            scheduling, starts = retry, retry_starts
    return scheduling, starts, attempts


def _best_scheduling(
    problem: Problem,
    plan: Plan,
    starts: tuple[int, ...],
    settings: ExecutionSettings,
    search: Search,
) -> tuple[Scheduling, int]:
    """Schedules with ``m`` robots acting at once, ``m`` from all of them down to one.

    Concurrency can lead robots into corners (a BLOCKED attempt) that fewer acting robots
    avoid, and one acting robot is the last resort. With ``settings.portfolio`` the descent
    goes on while it shortens the schedule (and the time budget lasts); without, it stops at
    the first schedule that finishes. The shortest schedule the rules accept wins
    (should one ever break a rule, the descent goes on). Also returns how many schedules
    were built.
    """
    most = min(settings.robots, settings.scheduler.max_active or settings.robots)
    hook = rescue if settings.uses("stall-search") else None
    finished: list[Scheduling] = []
    blocked: Scheduling | None = None
    attempts = 0
    searching = True
    active = most + 1
    cut: SchedulerSettings | None = None  # the last resort's, when it stopped as long
    while active > 1:
        # Past the budget, after a BLOCKED attempt, only the last resort is left: one acting
        # robot (stalled attempts are the dear ones: each stall costs every robot a search
        # per tick).
        active = 1 if blocked is not None and search.spent() else active - 1
        attempts += 1
        scheduler = replace(settings.scheduler, max_active=active)
        # The descent ends after the last resort whatever it gives, so it only matters if it
        # is shorter than every schedule found: it stops once it is as long.
        longest = min((len(f.ticks) for f in finished), default=None) if active == 1 else None
        with search.timed():
            attempt = Scheduler(
                problem,
                plan.moves,
                starts,
                settings.durations,
                scheduler,
                search.out_of_time,
                longest,
                on_stall=hook,
            ).run()
        if attempt.status is SchedulingStatus.LONGER:
            cut = scheduler
            continue
        if attempt.status is not SchedulingStatus.FINISHED:
            blocked = blocked or attempt
            continue
        shortest = min((len(f.ticks) for f in finished), default=None)
        finished.append(attempt)
        helps = shortest is None or len(attempt.ticks) < shortest
        goes_on = search.goes_on(problem, plan, settings, attempt)
        # Fewer acting robots help where the robots got in each other's way; on a long plan
        # an attempt without a stall is not worth the seconds of another.
        worth = attempt.fallbacks > 0 or len(plan.moves) <= settings.descent_moves
        descends = settings.portfolio and settings.uses("descent")
        if searching and descends and helps and goes_on and worth:
            continue  # fewer acting robots may help further
        # Checking is as dear as scheduling: check only the best, when it is time to stop.
        for candidate in sorted(finished, key=lambda f: len(f.ticks)):
            if accepted(problem, starts, candidate):
                return candidate, attempts
        finished.clear()
        searching = False  # every schedule so far broke a rule: take the next that does not
    for candidate in sorted(finished, key=lambda f: len(f.ticks)):
        if accepted(problem, starts, candidate):
            return candidate, attempts
    if cut is not None:
        # Every shorter schedule broke a rule after all: the last resort to its end.
        again = Scheduler(
            problem,
            plan.moves,
            starts,
            settings.durations,
            cut,
            search.out_of_time,
            on_stall=hook,
        ).run()
        if again.status is not SchedulingStatus.FINISHED:
            blocked = blocked or again
        elif accepted(problem, starts, again):
            return again, attempts
    if blocked is None:
        raise RuntimeError("every schedule broke a rule: this is a scheduler bug")
    return blocked, attempts
