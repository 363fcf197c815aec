"""The executor's front door: from a plan, a map and k robots to a checked schedule, its
metrics, and its execution through robot ports with events to observers.

Order of work: the plan is validated, the robots' count and starts are checked (or starts are
chosen), the whole schedule is built and checked rule by rule by the simulator, and only then
is the first tick sent to the robots. A refusal therefore always comes before any tick.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace

from tilebots.executor.bounds import makespan_bound
from tilebots.executor.joint_rescue import jointly
from tilebots.executor.metrics import Metrics, measure
from tilebots.executor.parking import Parked, parking_candidates, with_parked
from tilebots.executor.portfolio import Search, reorders, second_choices, with_eager_relays
from tilebots.executor.retiming import retimed
from tilebots.executor.schedule import Schedule
from tilebots.executor.scheduler import Scheduler, SchedulerSettings, Scheduling, SchedulingStatus
from tilebots.executor.simulator import (
    Assignment,
    ScheduleViolation,
    World,
    replay,
    start_world,
)
from tilebots.executor.starts import (
    StartError,
    check_count,
    check_starts,
    choose_starts,
)
from tilebots.executor.tasks import tasks_of
from tilebots.maps.tilemap import Cell
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.robots.model import Durations

PARKING_TRIES = 6
"""How many start tiles a parked robot is tried on, best first, when the starts are chosen."""

PAUSES = 1_000
"""The most ticks inserted into a schedule for fewer robots to park the others (parking.py)."""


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
    joint_budget: int = 20_000
    """States a joint search may reach when every attempt ends BLOCKED (docs/executor.md,
    "Joint search"; 0: none)."""
    time_budget: float | None = None
    """Seconds the portfolio may spend (``None``: no limit): once a schedule has finished, no
    further attempt is started past it, nor one that would likely end past it (the last
    attempt's time ahead); the first attempt of each kind always runs."""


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
    executed: Plan | None = None
    """The plan's moves in the order the robots picked them: a valid plan with the same goal
    (the plan itself unless moves were reordered)."""

    @property
    def finished(self) -> bool:
        return self.status is ExecutionStatus.FINISHED


def world_of(problem: Problem, starts: Sequence[Cell]) -> World:
    workspace = problem.workspace
    obstacles = frozenset(workspace.cell(i) for i in range(workspace.size) if not workspace.free[i])
    tiles = frozenset(workspace.cell(i) for i in problem.start.cells)
    return start_world(workspace.height, workspace.width, obstacles, tiles, starts)


def goal_cells(problem: Problem) -> frozenset[Cell]:
    return frozenset(problem.workspace.cell(i) for i in problem.goal.cells)


def plan_schedule(
    problem: Problem, plan: Plan, settings: ExecutionSettings = ExecutionSettings()
) -> ExecutionResult:
    """Validate, check the robots, build and check the schedule; no robot is driven."""
    return _plan_schedule(problem, plan, settings, Search.of(settings))


def plan_schedules(
    problem: Problem, plan: Plan, counts: Iterable[int], settings: ExecutionSettings
) -> dict[int, ExecutionResult]:
    """:func:`plan_schedule` for each robot count of ``counts`` (``settings.starts`` must be
    ``None``), sharing the work: the result for ``k`` robots builds on those for fewer."""
    search = Search.of(settings)
    return {k: _plan_schedule(problem, plan, replace(settings, robots=k), search) for k in counts}


def _plan_schedule(
    problem: Problem,
    plan: Plan,
    settings: ExecutionSettings,
    search: Search,
) -> ExecutionResult:
    """:func:`plan_schedule`; ``search`` holds the results for fewer robots found on the way
    (by robot count and given starts), so the one-robot baseline is scheduled once."""
    key = (settings.robots, settings.starts)
    known = search.results
    if key in known:
        return known[key]
    validation = search.validation(problem, plan)
    if not validation.valid:
        return ExecutionResult(
            status=ExecutionStatus.INVALID_PLAN, message=f"invalid plan: {validation.message}"
        )
    workspace = problem.workspace
    tasks = tasks_of(plan.moves)
    try:
        check_count(problem, settings.robots, len(plan.moves))
        if settings.starts is not None:
            starts = check_starts(problem, settings.starts, settings.robots)
        elif settings.robots == 1 and plan.robot_start is not None:
            starts = (plan.robot_start,)
        else:
            starts = choose_starts(problem, settings.robots, tasks)
    except StartError as error:
        return ExecutionResult(status=ExecutionStatus.REFUSED, message=str(error))
    chosen = settings.starts is None
    began = time.perf_counter()
    scheduling, starts, attempts, used = _own_scheduling(problem, plan, starts, settings, search)
    scheduling = _compacted(problem, plan, starts, settings, scheduling)
    executed = Plan(tuple(used.moves[i] for i in scheduling.order))
    parked: tuple[int, ...] = ()
    fewer_acting = False  # the schedule is one for fewer robots with the others parked
    # A schedule with robots parked is at least as long as the one for fewer robots it is
    # built on, so only a shorter one is worth the parking.
    bar = None if scheduling.status is SchedulingStatus.BLOCKED else len(scheduling.ticks)
    more, fewer, quickest = _with_fewer_acting(problem, plan, settings, starts, search, bar)
    attempts += more
    own, own_starts = scheduling, starts  # the robots' own best schedule
    if fewer is not None:
        embedded, fewer_executed = fewer
        # The parked robots' waits are new ticks of the schedule: checked like any other.
        if _accepted(problem, embedded.starts, settings, embedded.scheduling):
            if own.status is SchedulingStatus.FINISHED:
                search.own[key] = (own, own_starts, executed)
            scheduling, starts, parked = embedded.scheduling, embedded.starts, embedded.parked
            executed, fewer_acting = fewer_executed, True
    # A parking as fast as the fastest schedule for fewer robots leaves nothing to gain.
    slower = quickest is None or not fewer_acting or len(scheduling.ticks) > quickest
    stuck = own.status is SchedulingStatus.BLOCKED or own.rescues
    if settings.joint_budget and stuck and slower:
        # The scheduler's verdict is no proof, and where it needed the joint search at a
        # stall a search over the whole plan may do better (joint.py); where robots were
        # parked at a cost, it may beat them too.
        budget, durations = settings.joint_budget, settings.durations
        joint, found = jointly(problem, plan.moves, own_starts, durations, budget, own, chosen)
        attempts += 1
        found_starts = found.starts or own_starts
        better = joint.status is SchedulingStatus.FINISHED and (
            scheduling.status is SchedulingStatus.BLOCKED
            or len(joint.ticks) < len(scheduling.ticks)
        )
        if (better and _accepted(problem, found_starts, settings, joint)) or (
            joint.status is SchedulingStatus.BLOCKED and scheduling.status is joint.status
        ):
            scheduling, starts, parked, executed = joint, found_starts, (), plan
            fewer_acting = False
    cells = tuple(workspace.cell(c) for c in starts)
    # What the result says of the scheduling, whichever way it ended.
    work = {
        "starts": cells,
        "starts_chosen": chosen,
        "fallbacks": scheduling.fallbacks,
        "seconds": time.perf_counter() - began,
        "assignments": scheduling.assignments,
        "attempts": attempts,
        "relays": scheduling.relays,
        "parked": parked,
    }
    if scheduling.status is SchedulingStatus.BLOCKED:
        known[key] = ExecutionResult(
            status=ExecutionStatus.BLOCKED, message=scheduling.message, **work
        )
        return known[key]
    schedule = Schedule(problem.name, cells, scheduling.ticks)
    metrics = measure(schedule, settings.durations, len(plan.moves))
    bound = makespan_bound(workspace, executed.moves, settings.robots, settings.durations)
    metrics = metrics.with_bound(bound)
    if settings.compare_single and settings.robots > 1:
        # The baseline is what `--robots 1` itself gives (its own start choice, its schedule
        # checked like any other), with robot 0's start when the starts were given.
        alone = replace(
            settings,
            robots=1,
            starts=None if chosen else (cells[0],),
            compare_single=False,
        )
        single = _plan_schedule(problem, plan, alone, search)
        if single.schedule is not None:
            metrics = metrics.with_single_robot(single.schedule.makespan)
    elif settings.compare_single:
        metrics = metrics.with_single_robot(schedule.makespan)
    message = f"{len(plan.moves)} moves by {settings.robots} robots in {schedule.makespan} ticks"
    if parked:
        message += f" ({_robots(parked)} parked: fewer acting robots were faster)"
    elif fewer_acting:
        # Every robot picked somewhere: the extra ones took over from acting ones on the way.
        message += " (fewer acting robots were faster, the others taking over on the way)"
    known[key] = ExecutionResult(
        status=ExecutionStatus.FINISHED,
        message=message,
        schedule=schedule,
        metrics=metrics,
        executed=executed,
        **work,
    )
    return known[key]


def _robots(ids: Sequence[int]) -> str:
    return ("robot " if len(ids) == 1 else "robots ") + ", ".join(map(str, ids))


def _own_scheduling(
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
    if settings.robots > 1 and settings.portfolio and len(plan.moves) <= settings.reorder_moves:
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
        and len(plan.moves) <= settings.eager_relay_moves
        and search.goes_on(problem, plan, settings, scheduling)
    ):
        # The robots got in each other's way: on a narrow structure eager relays often beat
        # waiting for the way to clear; a short plan can afford to try both.
        eager, more = _best_scheduling(problem, plan, starts, with_eager_relays(settings), search)
        attempts += more
        if eager.status is SchedulingStatus.FINISHED and len(eager.ticks) < len(scheduling.ticks):
            scheduling = eager
    for retry_starts, retry_settings in second_choices(problem, plan, starts, settings):
        if scheduling.status is not SchedulingStatus.BLOCKED or search.spent():
            break
        retry, more = _best_scheduling(problem, plan, retry_starts, retry_settings, search)
        attempts += more
        if retry.status is SchedulingStatus.FINISHED:
            scheduling, starts = retry, retry_starts
    return scheduling, starts, attempts


def _with_fewer_acting(
    problem: Problem,
    plan: Plan,
    settings: ExecutionSettings,
    starts: tuple[int, ...],
    search: Search,
    shorter_than: int | None,
) -> tuple[int, tuple[Parked, Plan] | None, int | None]:
    """How many schedules were built for fewer robots, and the fastest of the best schedules
    for fewer robots (each the best with at most that many acting) in which the other robots
    can be parked out of the way (parking.py; the ticks it inserts counted), so that more
    robots are never slower than fewer where the surplus can be parked without ticks
    inserted, with the order of the moves it used: ``None`` when there is none shorter than
    ``shorter_than`` ticks (``None``: any length); and the makespan of the fastest schedule
    for fewer robots (``None``: none was built)."""
    robots = settings.robots
    if robots == 1 or not settings.portfolio:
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
        result = _plan_schedule(problem, plan, alone, search)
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
        own = _own_of(search, settings, len(result.starts))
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
        embedded = with_parked(
            problem, sub, range(count), robots, sub_starts, candidates, slack, durations, relays
        )
        if embedded is None:
            continue
        # The ticks inserted for the parked robots delay only the robots that meet them.
        shorter = _compacted(problem, plan, embedded.starts, settings, embedded.scheduling, False)
        if bar is None or len(shorter.ticks) < bar:
            best = (replace(embedded, scheduling=shorter), executed)
    quickest = min((r.schedule.makespan for r in fewer if r.schedule is not None), default=None)
    return attempts, best, quickest


def _own_of(
    search: Search, settings: ExecutionSettings, count: int
) -> tuple[Scheduling, tuple[int, ...], Plan] | None:
    """Where the result for ``count`` robots has robots parked, those robots' own best
    schedule, its starts and the order of its moves (``None`` otherwise)."""
    return search.own.get((count, None if settings.starts is None else settings.starts[:count]))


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
    the first schedule that finishes. The shortest schedule the simulator accepts wins
    (should one ever break a rule, the descent goes on). Also returns how many schedules
    were built.
    """
    most = min(settings.robots, settings.scheduler.max_active or settings.robots)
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
        began = time.perf_counter()
        attempt = Scheduler(
            problem, plan.moves, starts, settings.durations, scheduler, search.out_of_time, longest
        ).run()
        search.last_attempt = time.perf_counter() - began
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
        if searching and settings.portfolio and helps and goes_on and worth:
            continue  # fewer acting robots may help further
        # Checking is as dear as scheduling: check only the best, when it is time to stop.
        for candidate in sorted(finished, key=lambda f: len(f.ticks)):
            if _accepted(problem, starts, settings, candidate):
                return candidate, attempts
        finished.clear()
        searching = False  # every schedule so far broke a rule: take the next that does not
    for candidate in sorted(finished, key=lambda f: len(f.ticks)):
        if _accepted(problem, starts, settings, candidate):
            return candidate, attempts
    if cut is not None:
        # Every shorter schedule broke a rule after all: the last resort to its end.
        again = Scheduler(
            problem, plan.moves, starts, settings.durations, cut, search.out_of_time
        ).run()
        if again.status is not SchedulingStatus.FINISHED:
            blocked = blocked or again
        elif _accepted(problem, starts, settings, again):
            return again, attempts
    if blocked is None:
        raise RuntimeError("every schedule broke a rule: this is a scheduler bug")
    return blocked, attempts


def _compacted(
    problem: Problem,
    plan: Plan,
    starts: tuple[int, ...],
    settings: ExecutionSettings,
    scheduling: Scheduling,
    check: bool = True,
) -> Scheduling:
    """``scheduling`` retimed (retiming.py: every action as early as the actions it depends
    on allow) where that shortens it and the simulator accepts it (unless ``check`` is
    false: the caller checks), for several robots and a plan of at most
    ``settings.retime_moves`` moves; else as it is."""
    if (
        settings.robots == 1
        or scheduling.status is not SchedulingStatus.FINISHED
        or len(plan.moves) > settings.retime_moves
    ):
        return scheduling
    again = retimed(problem, scheduling, starts, settings.durations)
    if len(again.ticks) < len(scheduling.ticks) and (
        not check or _accepted(problem, starts, settings, again)
    ):
        return again
    return scheduling


def _accepted(
    problem: Problem, starts: tuple[int, ...], settings: ExecutionSettings, scheduling: Scheduling
) -> bool:
    """Whether the simulator accepts a finished scheduling, rule by rule, tick by tick."""
    cells = tuple(problem.workspace.cell(c) for c in starts)
    schedule = Schedule(problem.name, cells, scheduling.ticks)
    try:
        replay(world_of(problem, cells), schedule, goal_cells(problem), settings.durations)
    except ScheduleViolation:
        return False
    return True
