"""The executor's front door: from a plan, a map and k robots to a checked schedule and its
metrics (driving.py then carries it out through robot ports).

Order of work: the plan is validated, the robots' count and starts are checked (or starts are
chosen), and the stages (:data:`STAGES`) build the whole schedule, each checking what it adds
by the tick rules (check/replay.py, ``accepted``). A refusal therefore always comes before
any tick is driven.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace

from tilebots.executor.check.replay import accepted, world_of
from tilebots.executor.compaction import compacted
from tilebots.executor.core.bounds import makespan_bound
from tilebots.executor.core.metrics import measure
from tilebots.executor.core.records import Scheduling, SchedulingStatus
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.core.tasks import tasks_of
from tilebots.executor.descent import own_scheduling
from tilebots.executor.fewer import with_fewer_acting
from tilebots.executor.handover import LONGEST as HANDOVER_LONGEST
from tilebots.executor.handover import without_following
from tilebots.executor.joint.rescue import jointly
from tilebots.executor.portfolio import Search
from tilebots.executor.results import ExecutionResult, ExecutionStatus
from tilebots.executor.segments import in_segments
from tilebots.executor.settings import ExecutionSettings
from tilebots.executor.starts import (
    StartError,
    check_count,
    check_starts,
    choose_starts,
)
from tilebots.maps.tilemap import Cell
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.planner.termination import Termination

DEFAULT_SETTINGS = ExecutionSettings()
"""The settings of a call that gives none."""


def plan_schedule(
    problem: Problem,
    plan: Plan,
    settings: ExecutionSettings = DEFAULT_SETTINGS,
    termination: Termination | None = None,
) -> ExecutionResult:
    """Validate, check the robots, build and check the schedule; no robot is driven.

    ``termination`` (planner/termination.py: a time limit, a cancel, any combination) ends
    the search for shorter schedules: once one schedule has finished, no further attempt is
    started past it, nor one its clock says would end past it; by default
    ``settings.time_budget`` seconds. The schedule always finishes or blocks."""
    return _plan_schedule(problem, plan, settings, Search.of(settings, termination))


def plan_schedules(
    problem: Problem,
    plan: Plan,
    counts: Iterable[int],
    settings: ExecutionSettings,
    termination: Termination | None = None,
) -> dict[int, ExecutionResult]:
    """:func:`plan_schedule` for each robot count of ``counts`` (``settings.starts`` must be
    ``None``), sharing the work and ``termination``: the result for ``k`` robots builds on
    those for fewer."""
    search = Search.of(settings, termination)
    return {k: _plan_schedule(problem, plan, replace(settings, robots=k), search) for k in counts}


@dataclass(frozen=True)
class Call:
    """One robot count's call of the front door: what every stage reads."""

    problem: Problem
    plan: Plan
    settings: ExecutionSettings
    search: Search
    starts: tuple[int, ...]
    """The robots' starts (flat cells): given and checked, or chosen."""
    chosen: bool
    """The starts were chosen here (not given)."""

    @property
    def key(self) -> tuple[int, tuple[Cell, ...] | None]:
        return (self.settings.robots, self.settings.starts)


@dataclass(frozen=True)
class Candidate:
    """The schedule in hand, as each stage passes it on to the next."""

    scheduling: Scheduling
    starts: tuple[int, ...]
    """The robots' starts (flat cells)."""
    executed: Plan
    """The plan's moves in the order the robots pick them."""
    used: Plan
    """The moves as the robots' own schedule indexes them in its order of picks: the plan's,
    or another valid order of them (reorder.py)."""
    attempts: int
    """Schedules built so far."""
    own: Scheduling
    """The robots' own best schedule, every robot free to act (the schedule stage's, as the
    compact stage retimed it)."""
    own_starts: tuple[int, ...]
    parked: tuple[int, ...] = ()
    fewer_acting: bool = False
    """A schedule for fewer robots with the others parked or taking over on the way."""
    quickest: int | None = None
    """The makespan of the fastest schedule for fewer robots (``None``: none was built)."""
    segments: int = 1


Stage = Callable[[Call, "Candidate | None"], Candidate]
"""A stage of the front door: the candidate of the stages before (``None`` for the first)
to the candidate it passes on."""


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
    if key not in known:
        known[key], search.built[key] = _planned(problem, plan, settings, search)
    return known[key]


def _built_schedule(
    problem: Problem, plan: Plan, settings: ExecutionSettings, search: Search
) -> ExecutionResult:
    """:func:`_plan_schedule` as the stages before the hand-over left it."""
    _plan_schedule(problem, plan, settings, search)
    return search.built[(settings.robots, settings.starts)]


def _planned(
    problem: Problem, plan: Plan, settings: ExecutionSettings, search: Search
) -> tuple[ExecutionResult, ExecutionResult]:
    """The inputs checked, then the stages in order, then the result; also the result as
    the stages before the hand-over left it."""
    validation = search.validation(problem, plan)
    if not validation.valid:
        invalid = ExecutionResult(
            status=ExecutionStatus.INVALID_PLAN, message=f"invalid plan: {validation.message}"
        )
        return invalid, invalid
    try:
        starts = _starts(problem, plan, settings)
    except StartError as error:
        refused = ExecutionResult(status=ExecutionStatus.REFUSED, message=str(error))
        return refused, refused
    call = Call(problem, plan, settings, search, starts, settings.starts is None)
    began = time.perf_counter()
    candidate: Candidate | None = None
    built: Candidate | None = None
    for name, stage in STAGES:
        if name == "handover":
            built = candidate
        candidate = stage(call, candidate)
    assert candidate is not None and built is not None
    seconds = time.perf_counter() - began
    result = _result(call, candidate, seconds)
    return result, (result if built is candidate else _result(call, built, seconds))


def _starts(problem: Problem, plan: Plan, settings: ExecutionSettings) -> tuple[int, ...]:
    """The robots' starts: checked where given, else the plan's for one robot, else chosen;
    :class:`StartError` for a bad robot count or bad starts."""
    check_count(problem, settings.robots, len(plan.moves))
    if settings.starts is not None:
        return check_starts(problem, settings.starts, settings.robots)
    if settings.robots == 1 and plan.robot_start is not None:
        return (plan.robot_start,)
    return choose_starts(problem, settings.robots, tasks_of(plan.moves))


def _schedule_stage(call: Call, _: Candidate | None) -> Candidate:
    """The robots' own best schedule: in segments side by side where the plan is long
    (segments.py), else the descent and its portfolio (descent.py)."""
    problem, plan, settings, starts = call.problem, call.plan, call.settings, call.starts
    segmented = (
        in_segments(problem, plan, starts, settings, call.search)
        if settings.uses("segments")
        else None
    )
    if segmented is not None:
        (scheduling, starts, attempts, used), segments = segmented
    else:
        scheduling, starts, attempts, used = own_scheduling(
            problem, plan, starts, settings, call.search
        )
        segments = 1
    executed = _in_picking_order(used, scheduling)
    return Candidate(
        scheduling, starts, executed, used, attempts, scheduling, starts, segments=segments
    )


def _compact_stage(call: Call, candidate: Candidate | None) -> Candidate:
    """The schedule retimed where that shortens it (:func:`compacted`)."""
    assert candidate is not None
    problem, plan, settings = call.problem, call.plan, call.settings
    scheduling = compacted(problem, plan, candidate.starts, settings, candidate.scheduling)
    executed = _in_picking_order(candidate.used, scheduling)
    return replace(candidate, scheduling=scheduling, own=scheduling, executed=executed)


def _in_picking_order(used: Plan, scheduling: Scheduling) -> Plan:
    """The moves of ``used`` in the order ``scheduling`` first picks their tiles."""
    return Plan(tuple(used.moves[i] for i in scheduling.order))


def _park_stage(call: Call, candidate: Candidate | None) -> Candidate:
    """The fastest schedule for fewer robots with the others parked, where it beats the
    robots' own (fewer.py; docs/executor.md, "Never slower")."""
    assert candidate is not None
    problem, plan, settings, search = call.problem, call.plan, call.settings, call.search
    scheduling = candidate.scheduling
    # A schedule with robots parked is at least as long as the one for fewer robots it is
    # built on, so only a shorter one is worth the parking.
    bar = None if scheduling.status is SchedulingStatus.BLOCKED else len(scheduling.ticks)
    more, fewer, quickest = with_fewer_acting(
        problem,
        plan,
        settings,
        candidate.starts,
        search,
        bar,
        lambda alone: _built_schedule(problem, plan, alone, search),
    )
    candidate = replace(candidate, attempts=candidate.attempts + more, quickest=quickest)
    if fewer is None:
        return candidate
    embedded, fewer_executed = fewer
    # The parked robots' waits are new ticks of the schedule: checked like any other.
    if not accepted(problem, embedded.starts, embedded.scheduling):
        return candidate
    if candidate.own.status is SchedulingStatus.FINISHED:
        search.own[call.key] = (candidate.own, candidate.own_starts, candidate.executed)
    return replace(
        candidate,
        scheduling=embedded.scheduling,
        starts=embedded.starts,
        parked=embedded.parked,
        executed=fewer_executed,
        fewer_acting=True,
        segments=1,
    )


def _joint_stage(call: Call, candidate: Candidate | None) -> Candidate:
    """A joint search over the whole plan where the scheduler blocked or needed the joint
    search at a stall, unless a parking already matches the fastest schedule for fewer."""
    assert candidate is not None
    problem, plan, settings = call.problem, call.plan, call.settings
    scheduling, own, own_starts = candidate.scheduling, candidate.own, candidate.own_starts
    # A parking as fast as the fastest schedule for fewer robots leaves nothing to gain.
    quickest = candidate.quickest
    slower = quickest is None or not candidate.fewer_acting or len(scheduling.ticks) > quickest
    stuck = own.status is SchedulingStatus.BLOCKED or own.rescues
    if not (settings.joint_budget and settings.uses("joint") and stuck and slower):
        return candidate
    # The scheduler's verdict is no proof, and where it needed the joint search at a stall
    # a search over the whole plan may do better (joint/search.py); where robots were parked
    # at a cost, it may beat them too.
    budget, durations = settings.joint_budget, settings.durations
    # Only a schedule shorter than the one in hand is of use: the search cuts the rest.
    in_hand = len(scheduling.ticks) if scheduling.status is SchedulingStatus.FINISHED else None
    joint, found = jointly(
        problem, plan.moves, own_starts, durations, budget, own, call.chosen, in_hand
    )
    candidate = replace(candidate, attempts=candidate.attempts + 1)
    found_starts = found.starts or own_starts
    better = joint.status is SchedulingStatus.FINISHED and (
        scheduling.status is SchedulingStatus.BLOCKED or len(joint.ticks) < len(scheduling.ticks)
    )
    if (better and accepted(problem, found_starts, joint)) or (
        joint.status is SchedulingStatus.BLOCKED and scheduling.status is joint.status
    ):
        return replace(
            candidate,
            scheduling=joint,
            starts=found_starts,
            parked=(),
            executed=plan,
            fewer_acting=False,
            segments=1,
        )
    return candidate


def _handover_stage(call: Call, candidate: Candidate | None) -> Candidate:
    """Following moves put off where that costs no tick (handover.py): the schedule
    then runs at the robots' own pace with fewer actions serialised."""
    assert candidate is not None
    problem, settings, scheduling = call.problem, call.settings, candidate.scheduling
    if scheduling.status is not SchedulingStatus.FINISHED or not settings.uses("following"):
        return candidate
    if len(scheduling.ticks) > HANDOVER_LONGEST:
        return candidate
    cells = tuple(problem.workspace.cell(c) for c in candidate.starts)
    handed, before, after = without_following(
        world_of(problem, cells), scheduling, settings.durations
    )
    if after == before or not accepted(problem, candidate.starts, handed):
        return candidate
    return replace(candidate, scheduling=handed)


STAGES: tuple[tuple[str, Stage], ...] = (
    ("schedule", _schedule_stage),
    ("compact", _compact_stage),
    ("park", _park_stage),
    ("joint", _joint_stage),
    ("handover", _handover_stage),
)
"""The stages in order, each passing the candidate on (strategies.py lists the strategies
each may try and what gates them; docs/executor.md, "Stages")."""


def _result(call: Call, candidate: Candidate, seconds: float) -> ExecutionResult:
    """The result of the last stage's candidate: its metrics, its lower bound and (with
    ``compare_single``) the one-robot baseline."""
    problem, plan, settings = call.problem, call.plan, call.settings
    workspace = problem.workspace
    scheduling, parked = candidate.scheduling, candidate.parked
    cells = tuple(workspace.cell(c) for c in candidate.starts)
    # What the result says of the scheduling, whichever way it ended.
    work = {
        "starts": cells,
        "starts_chosen": call.chosen,
        "fallbacks": scheduling.fallbacks,
        "seconds": seconds,
        "assignments": scheduling.assignments,
        "attempts": candidate.attempts,
        "relays": scheduling.relays,
        "parked": parked,
        "segments": candidate.segments,
    }
    if scheduling.status is SchedulingStatus.BLOCKED:
        return ExecutionResult(status=ExecutionStatus.BLOCKED, message=scheduling.message, **work)
    schedule = Schedule(problem.name, cells, scheduling.ticks)
    metrics = measure(schedule, settings.durations, len(plan.moves))
    bound = makespan_bound(workspace, candidate.executed.moves, settings.robots, settings.durations)
    metrics = metrics.with_bound(bound)
    if settings.compare_single and settings.robots > 1:
        # The baseline is what `--robots 1` itself gives (its own start choice, its schedule
        # checked like any other), with robot 0's start when the starts were given.
        alone = replace(
            settings,
            robots=1,
            starts=None if call.chosen else (cells[0],),
            compare_single=False,
        )
        single = _plan_schedule(problem, plan, alone, call.search)
        if single.schedule is not None:
            metrics = metrics.with_single_robot(single.schedule.makespan)
    elif settings.compare_single:
        metrics = metrics.with_single_robot(schedule.makespan)
    message = f"{len(plan.moves)} moves by {settings.robots} robots in {schedule.makespan} ticks"
    if parked:
        message += f" ({_robots(parked)} parked: fewer acting robots were faster)"
    elif candidate.fewer_acting:
        # Every robot picked somewhere: the extra ones took over from acting ones on the way.
        message += " (fewer acting robots were faster, the others taking over on the way)"
    return ExecutionResult(
        status=ExecutionStatus.FINISHED,
        message=message,
        schedule=schedule,
        metrics=metrics,
        executed=candidate.executed,
        **work,
    )


def _robots(ids: Sequence[int]) -> str:
    return ("robot " if len(ids) == 1 else "robots ") + ", ".join(map(str, ids))
