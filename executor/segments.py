"""Long plans for several robots in segments, scheduled side by side on the machine's cores.

A plan of more than ``segment_moves`` moves is cut into segments of about equal length. The
configuration between two segments is known before any is scheduled (the plan's moves lead
to it), so each segment is scheduled on its own (descent.py, the whole plan's settings
for a long plan): the first from the run's starts, the others from starts chosen on their
first configuration, and side by side in forked worker processes (workers.py). Between two segments
the robots walk from where the one left them to where the next starts (robot by robot in
space-time, paths.py; the next segment's robots renamed to match). The result does not
depend on how many workers ran: the same segments, the same schedules (under a time budget
each segment has its share of it from its own start).

Each segment's schedule was checked by the tick rules from its first configuration as it
was built; each walk between them is checked here from where the robots stand (no robot
carries a tile or is busy between two segments, so these checks add up to a check of the
whole). Where a walk cannot be found, or a segment did not finish, the caller schedules the
plan as one piece.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import replace
from itertools import islice, pairwise, permutations

from scipy.optimize import linear_sum_assignment
from tilebots.executor.check.replay import accepted
from tilebots.executor.core.records import Scheduling, SchedulingStatus
from tilebots.executor.core.tasks import tasks_of
from tilebots.executor.descent import own_scheduling
from tilebots.executor.portfolio import Search, budget_termination
from tilebots.executor.search.paths import Reservations, Track, plan_path
from tilebots.executor.settings import ExecutionSettings
from tilebots.executor.starts import choose_starts
from tilebots.executor.workers import run_side_by_side, worker_count
from tilebots.planner.configuration import Configuration, tile_distances
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.planner.workspace import Workspace
from tilebots.robots.model import Action, ActionKind, Durations

WALK_ORDERS = 24
"""How many orders of the robots a walk between two segments is planned in, one robot after
the other, for each way of sending the robots to the next starts."""

WALK_TRIES = 240
"""How many plannings (an order of the robots, for one way of sending them to the next
starts) a walk between two segments may take before the plan is scheduled as one piece."""

ALL_ASSIGNMENTS = 5
"""Up to this many robots every way of sending them to the next starts is tried (by walking
in all); more robots go the least-walking way only."""

LONG_PLAN_FIELDS = (
    "eager_relay_moves",
    "reorder_moves",
    "retime_moves",
    "fewer_robots_moves",
    "descent_moves",
)
"""The settings that treat a plan by its length: a segment is treated as the whole plan."""

Segment = tuple[Scheduling, tuple[int, ...], int, Plan]
"""A segment's schedule, its starts, the schedules built for it and the order of its moves
(own_scheduling's result)."""


def in_segments(
    problem: Problem,
    plan: Plan,
    starts: tuple[int, ...],
    settings: ExecutionSettings,
    search: Search | None = None,
) -> tuple[Segment, int] | None:
    """The robots' own schedule of ``plan`` built in segments, as own_scheduling's result,
    and how many segments; ``None`` where the plan is not cut (one robot, a plan of at most
    ``segment_moves`` moves) or the segments do not join up (the caller schedules it as one
    piece). ``search`` is the call's (its termination; ``None``: ``settings.time_budget``)."""
    moves = plan.moves
    size = settings.segment_moves
    if settings.robots == 1 or size <= 0 or len(moves) <= size:
        return None
    count = -(-len(moves) // size)
    cuts = [len(moves) * i // count for i in range(count + 1)]
    configurations = [problem.start]
    for low, high in pairwise(cuts[:-1]):
        config = configurations[-1]
        for move in moves[low:high]:
            config = config.moved(move.pickup, move.dropoff)
        configurations.append(config)
    configurations.append(problem.goal)
    # A segment is scheduled as a plan as long as the whole (the settings by length).
    whole = replace(
        settings,
        segment_moves=0,
        **{name: -1 for name in LONG_PLAN_FIELDS if len(moves) > getattr(settings, name)},
    )
    share = _share(settings, search, count)
    jobs = []
    for index in range(count):
        part = Problem(problem.name, problem.workspace, *configurations[index : index + 2])
        steps = Plan(moves[cuts[index] : cuts[index + 1]])
        if index == 0:
            jobs.append(_job(part, steps, starts, whole, share))
        else:
            # Starts chosen here, as if none were given (second choices included).
            chosen = choose_starts(part, settings.robots, tasks_of(steps.moves))
            jobs.append(_job(part, steps, chosen, replace(whole, starts=None), share))
    segments = run_side_by_side(jobs, worker_count(settings.workers, count))
    if any(s is None or s[0].status is not SchedulingStatus.FINISHED for s in segments):
        return None
    whole_plan = joined(problem, configurations, segments, settings)  # type: ignore[arg-type]
    return None if whole_plan is None else (whole_plan, count)


def _share(settings: ExecutionSettings, search: Search | None, count: int) -> float | None:
    """Each segment's seconds, from its own start, so that the later segments do not get less
    where fewer workers start them later: its share of the time budget, or of what is left
    on the caller's termination (``None``: no limit). The segments run in other processes,
    where a cancel set later does not reach them: one set already gives them no time."""
    if search is None or search.budget is not None:
        return None if settings.time_budget is None else settings.time_budget / count
    if search.spent():
        return 0.0
    left = search.termination.remaining()
    return left / count if math.isfinite(left) else None


def _job(
    problem: Problem,
    plan: Plan,
    starts: tuple[int, ...],
    settings: ExecutionSettings,
    budget: float | None,
) -> Callable[[], Segment]:
    """The scheduling of one segment, to run in any worker, with ``budget`` seconds from
    its start (``None``: no limit)."""

    def schedule() -> Segment:
        # Its own search (bounds by plan, results by robot count) and deadline.
        termination = budget_termination(budget).started()
        return own_scheduling(problem, plan, starts, settings, Search(termination, budget))

    return schedule


def joined(
    problem: Problem,
    configurations: Sequence[Configuration],
    segments: Sequence[Segment],
    settings: ExecutionSettings,
) -> Segment | None:
    """The segments one after the other, with the walks between them: own_scheduling's
    result for the whole plan (``None`` where a walk is not found)."""
    first, starts, attempts, used = segments[0]
    ticks = list(first.ticks)
    assignments = list(first.assignments)
    order = list(first.order)
    moves = list(used.moves)
    fallbacks, relays, rescues = first.fallbacks, first.relays, first.rescues
    ends = _ends(starts, first.ticks, problem)
    for config, (scheduling, next_starts, more, part) in zip(
        configurations[1:-1], segments[1:], strict=True
    ):
        walk = walk_between(problem, config, ends, next_starts, settings)
        if walk is None:
            return None
        steps, robot_of = walk  # robot_of[j]: the robot that starts the segment as robot j
        offset, first_task = len(ticks) + len(steps), len(moves)
        ticks += steps
        ticks += _renamed(scheduling.ticks, robot_of)
        assignments += [
            replace(a, tick=a.tick + offset, robot=robot_of[a.robot], task=a.task + first_task)
            for a in scheduling.assignments
        ]
        order += [first_task + i for i in scheduling.order]
        moves += part.moves
        attempts += more
        fallbacks += scheduling.fallbacks
        relays += scheduling.relays
        rescues += scheduling.rescues
        renamed_starts = [0] * len(robot_of)
        for j, robot in enumerate(robot_of):
            renamed_starts[robot] = next_starts[j]
        ends = _ends(tuple(renamed_starts), ticks[offset:], problem)
    assignments.sort(key=lambda a: (a.tick, a.robot))
    whole = Scheduling(
        SchedulingStatus.FINISHED,
        tuple(ticks),
        tuple(assignments),
        f"{len(moves)} moves in {len(ticks)} ticks ({len(segments)} segments)",
        fallbacks,
        relays,
        tuple(order),
        rescues=rescues,
    )
    return whole, starts, attempts, Plan(tuple(moves))


def _ends(
    starts: Sequence[int], ticks: Sequence[tuple[Action, ...]], problem: Problem
) -> tuple[int, ...]:
    """Where the robots stand after ``ticks`` from ``starts`` (flat cells): each robot's
    last move, looked for from the end."""
    index = problem.workspace.index
    cells = list(starts)
    left = set(range(len(cells)))
    for tick in reversed(ticks):
        for action in tick:
            if action.robot in left and action.kind is ActionKind.MOVE:
                cells[action.robot] = index(action.cell)  # type: ignore[arg-type]
                left.discard(action.robot)
        if not left:
            break
    return tuple(cells)


def _renamed(
    ticks: Sequence[tuple[Action, ...]], robot_of: Sequence[int]
) -> list[tuple[Action, ...]]:
    """``ticks`` with robot ``j`` renamed ``robot_of[j]`` (actions in robot order)."""
    if list(robot_of) == list(range(len(robot_of))):
        return list(ticks)
    source = [0] * len(robot_of)  # source[robot]: whose actions it does
    for j, robot in enumerate(robot_of):
        source[robot] = j
    # A schedule shares its action values (one wait per robot, one move per robot and
    # cell), and so does its copy from a worker: each is renamed once, by identity.
    renamed_by_id: dict[int, Action] = {}
    renamed = []
    for tick in ticks:
        row = []
        for j in source:
            action = tick[j]
            new = renamed_by_id.get(id(action))
            if new is None:
                new = renamed_by_id[id(action)] = Action(
                    robot_of[action.robot], action.kind, action.cell
                )
            row.append(new)
        renamed.append(tuple(row))
    return renamed


def walk_between(
    problem: Problem,
    config: Configuration,
    ends: tuple[int, ...],
    starts: tuple[int, ...],
    settings: ExecutionSettings,
) -> tuple[list[tuple[Action, ...]], list[int]] | None:
    """The ticks in which the robots walk over ``config`` from ``ends`` to ``starts``
    without meeting, and which robot goes to each start (``robot_of``); ``None`` when no
    way is found for each robot in turn in the tries allowed, or the rules refuse it."""
    workspace = problem.workspace
    robots = range(len(ends))
    distance = [tile_distances(workspace, config.bits, end) for end in ends]
    far = 4 * workspace.size
    costs = [[distance[r].get(s, far) for s in starts] for r in robots]
    walkable = bytearray(workspace.size)
    for cell in config.cells:
        walkable[cell] = 1
    adjacent = [tuple(nb for nb in around if walkable[nb]) for around in workspace.neighbours]
    tries = WALK_TRIES
    for goes_to in _assignments(costs):  # goes_to[robot]: the index of its start
        if any(costs[r][goes_to[r]] >= far for r in robots):
            continue
        target = {r: starts[goes_to[r]] for r in robots}
        # The farthest first: they have the most to gain from a free way.
        first = sorted(robots, key=lambda r: (-costs[r][goes_to[r]], r))
        for order in islice(permutations(first), WALK_ORDERS):
            tries -= 1
            if tries < 0:
                return None
            tracks = _tracks(adjacent, walkable, order, ends, target, settings.durations)
            if tracks is None:
                continue
            steps = _steps(tracks, workspace)
            walk = Scheduling(SchedulingStatus.FINISHED, tuple(steps), (), "", 0)
            if not accepted(Problem(problem.name, workspace, config, config), ends, walk):
                continue  # should never be: the next order, should it ever
            robot_of = [0] * len(starts)
            for r in robots:
                robot_of[goes_to[r]] = r
            return steps, robot_of
    return None


def _assignments(costs: list[list[int]]) -> Iterator[tuple[int, ...]]:
    """Who goes to which start: the least walking in all first (``linear_sum_assignment``),
    then, for a few robots, every other way by walking in all and the longest walk (where
    a robot already on a start holds the way, another may have to take that start)."""
    rows, columns = linear_sum_assignment(costs)
    best = tuple(int(c) for _, c in sorted(zip(rows, columns, strict=True)))
    yield best
    if len(costs) > ALL_ASSIGNMENTS:
        return
    others = [p for p in permutations(range(len(costs))) if p != best]
    others.sort(
        key=lambda p: (
            sum(costs[r][c] for r, c in enumerate(p)),
            max(costs[r][c] for r, c in enumerate(p)),
            p,
        )
    )
    yield from others


def _tracks(
    adjacent: list[tuple[int, ...]],
    walkable: bytearray,
    order: Sequence[int],
    ends: tuple[int, ...],
    target: dict[int, int],
    durations: Durations,
) -> list[Track] | None:
    """Each robot's track to its target, planned in ``order`` around the tracks planned
    before it and the robots not planned yet, which stand where they are."""
    tracks: dict[int, Track] = {}
    for robot in order:
        others = [
            tracks.get(other, Track.hold(0, ends[other]))
            for other in range(len(ends))
            if other != robot
        ]
        track = plan_path(
            adjacent,
            walkable,
            ends[robot],
            0,
            {target[robot]: 0},
            Reservations(others, 0),
            durations.move,
        )
        if track is None:
            return None
        tracks[robot] = track
    return [tracks[r] for r in range(len(ends))]


def _steps(tracks: Sequence[Track], workspace: Workspace) -> list[tuple[Action, ...]]:
    """The ticks of the tracks: a move where a robot's cell changes, else a wait."""
    cell = workspace.cell
    last = max(track.end for track in tracks)
    steps = []
    for tick in range(1, last + 1):
        steps.append(
            tuple(
                Action(robot, ActionKind.MOVE, cell(track.at(tick)))
                if track.at(tick) != track.at(tick - 1)
                else Action.wait(robot)
                for robot, track in enumerate(tracks)
            )
        )
    return steps
