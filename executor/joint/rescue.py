"""The joint search put to use (joint/search.py): at a scheduler's stall, before any fallback, over
the robots involved in it, the rest frozen (:func:`involved`, :func:`rescue`), and where every
attempt ended BLOCKED, over the whole plan with every robot (:func:`jointly`); with the labels
that turn its ticks into the executor's assignments (docs/executor.md, "Joint search")."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from math import comb

from tilebots.executor.core.records import Assignment, Scheduling, SchedulingStatus
from tilebots.executor.joint.search import (
    JointResult,
    JointStatus,
    Situation,
    joint_search,
    situation_after,
    start_situation,
)
from tilebots.executor.scheduler.loop import ONE_ACTING, Scheduler, blocked_message
from tilebots.executor.scheduler.stalls import Stall
from tilebots.executor.search.walks import walk
from tilebots.planner.configuration import Configuration, cells_of
from tilebots.planner.move import Move
from tilebots.planner.problem import Problem
from tilebots.planner.workspace import Workspace
from tilebots.robots.model import Action, ActionKind, Durations

MOST_ROBOTS = 6
"""Joint searches take at most this many acting robots: every state branches into the product
of the acting robots' options (up to 5 each), so the budget of states no longer bounds the
time with more (14 robots on 15 tiles spent minutes on 20,000 states). A stall's search acts
with at most this many, the others frozen, whatever the robot count."""


ROOTS_SHARE = 4
"""Robots whose starts were chosen may start anywhere in the joint search when the sets of
start tiles are at most a quarter of its budget."""


class Labels:
    """Which task each carried or resting tile is for, along ticks of a schedule of ``moves``
    whose moves ``waiting`` have not started yet.

    The joint search carries tiles anonymously; here each gets the task it lands for: a robot
    takes a task when it picks (a relay tile's, or the first waiting move's with that pickup),
    and a carrier that places on the dropoff of another tile in flight swaps tasks with
    whoever holds that one (tiles are identical).
    """

    def __init__(self, workspace: Workspace, moves: Sequence[Move], waiting: Sequence[int]):
        self.workspace = workspace
        self.moves = moves
        self.waiting = list(waiting)
        self.held: dict[int, int] = {}  # robot -> task
        self.resting: dict[int, int] = {}  # relay cell -> task
        self.relays = 0

    def follow(self, ticks: Sequence[Sequence[Action]], first_tick: int) -> list[Assignment]:
        """The assignments the ``ticks`` (numbered from ``first_tick``) make."""
        index, moves, held, resting = self.workspace.index, self.moves, self.held, self.resting
        assignments: list[Assignment] = []

        def assign(tick: int, robot: int, task: int) -> None:
            held[robot] = task
            cell, move = self.workspace.cell, moves[task]
            assignments.append(Assignment(tick, robot, task, cell(move.pickup), cell(move.dropoff)))

        for number, tick_actions in enumerate(ticks, start=first_tick):
            for action in tick_actions:
                if action.cell is None or action.kind is ActionKind.MOVE:
                    continue
                at = index(action.cell)
                if action.kind is ActionKind.PICK:
                    if at in resting:
                        assign(number, action.robot, resting.pop(at))
                    else:
                        task = next(m for m in self.waiting if moves[m].pickup == at)
                        self.waiting.remove(task)
                        assign(number, action.robot, task)
                    continue
                task = held.pop(action.robot)
                others = (*held.values(), *resting.values())
                target = next((t for t in (*others, task) if moves[t].dropoff == at), None)
                if target is None:
                    resting[at] = task
                    self.relays += 1
                    continue
                if target != task:
                    owner = next((r for r, t in held.items() if t == target), None)
                    if owner is not None:
                        assign(number, owner, task)
                    else:
                        spot = next(c for c, t in resting.items() if t == target)
                        resting[spot] = task
                    assign(number, action.robot, target)
                    held.pop(action.robot)
        return assignments


def jointly(
    problem: Problem,
    moves: Sequence[Move],
    starts: Sequence[int],
    durations: Durations,
    budget: int,
    blocked: Scheduling,
    chosen: bool,
    shorter_than: int | None = None,
) -> tuple[Scheduling, JointResult]:
    """After every attempt of the scheduler ended ``blocked``: a joint search over the whole
    plan with every robot from ``starts``, or from any start tiles when the starts were
    ``chosen`` (and there are not too many ways to choose them). A FINISHED scheduling (its
    starts are the result's) when it finds a schedule, else ``blocked`` with a message saying
    what the search proved, or that its budget of states ran out. With ``shorter_than`` (the
    caller has a schedule that long) only shorter schedules are searched for (joint_search),
    and a search that finds none proves only that."""
    robots = len(starts)
    index = blocked.stalled if blocked.stalled is not None else 0
    if robots > MOST_ROBOTS:
        why = f"{blocked.why or ONE_ACTING} (no joint search for more than {MOST_ROBOTS} robots)"
        message = blocked_message(problem, robots, moves[index], index, why)
        return replace(blocked, message=message), JointResult(JointStatus.BUDGET, (), 0)
    situation = start_situation(problem.start.bits, starts, moves)
    anywhere = chosen and comb(len(problem.start), robots) <= budget // ROOTS_SHARE
    tiles = problem.start.cells if anywhere else None
    found = joint_search(
        problem.workspace, situation, durations, budget, starts=tiles, shorter_than=shorter_than
    )
    if found.status is JointStatus.FOUND:
        labels = Labels(problem.workspace, moves, range(len(moves)))
        assignments = labels.follow(found.ticks, 1)
        scheduling = Scheduling(
            SchedulingStatus.FINISHED,
            found.ticks,
            tuple(assignments),
            f"{len(moves)} moves in {len(found.ticks)} ticks (joint search)",
            blocked.fallbacks,
            labels.relays,
            tuple(range(len(moves))),
        )
        return scheduling, found
    if found.status is JointStatus.NONE:
        why = (
            f"no schedule exists for this plan with {robots} robots"
            + ("" if anywhere else " from these starts")
            + f": the joint search explored every state ({found.states})"
        )
    else:
        exhausted = f"the joint search budget of {budget} states was exhausted"
        why = f"{blocked.why or ONE_ACTING}, and {exhausted}"
    message = blocked_message(problem, robots, moves[index], index, why)
    return replace(blocked, message=message), found


def involved(
    workspace: Workspace, situation: Situation, until: int, most: int = MOST_ROBOTS
) -> tuple[frozenset[int], ...]:
    """The groups of robots a stall's search acts with from ``situation`` (the others frozen),
    smallest first, each of at most ``most`` robots: the robots with work (every carrier, and
    the robot nearest to each relay tile to take up and to the pickup of the next of the
    ``until`` moves to start), then the robots on their ways (shortest walks over the
    walkable tiles, robots ignored: a carrier's to a dropoff, a picker's to the pickup and on
    to the dropoff) or on those pickups, then, transitively, the robots on the way out of
    those (to the nearest tile off every way so far, where no robot stands); last, when that
    group is not everyone, the same widened by the robots nearest to it (all of them when
    there are at most ``most``)."""
    cells, neighbours = situation.cells, workspace.neighbours
    walkable_bits = situation.tiles & ~situation.resting
    walkable = bytearray(walkable_bits >> cell & 1 for cell in range(workspace.size))
    where = {cell: robot for robot, cell in enumerate(cells)}

    def stands(bits: int) -> set[int]:
        """The walkable tiles next to the cells of ``bits``."""
        return {nb for cell in cells_of(bits) for nb in neighbours[cell] if walkable[nb]}

    def way(start: int, targets: set[int], blocked: frozenset[int] = frozenset()) -> list[int]:
        return walk(neighbours, walkable, start, targets, blocked) or [start]

    group: list[int] = []
    routes: list[list[int]] = []  # the ways of the robots with work
    dropoffs = stands(situation.dropoffs)
    for robot, carries in enumerate(situation.carrying):
        if carries:
            group.append(robot)
            routes.append(way(cells[robot], dropoffs))
    work = [(cell, dropoffs) for cell in cells_of(situation.resting)]
    if until:
        move = situation.moves[0]
        work.append((move.pickup, stands(1 << move.dropoff)))
    for pickup, targets in work:
        beside = stands(1 << pickup)
        free = [r for r in range(len(cells)) if r not in group and not situation.carrying[r]]
        reached = [(len(way(cells[r], beside)), r) for r in free]
        reached = [(length, r) for length, r in reached if cells[r] in beside or length > 1]
        if not reached:
            continue
        robot = min(reached)[1]
        group.append(robot)
        fetch = way(cells[robot], beside)
        carry = way(fetch[-1], targets, frozenset((pickup,)))
        routes.append([*fetch, *carry, pickup])
    crossed = {cell for route in routes for cell in route}  # the cells of every way so far
    queue: list[int] = []

    def on(route: list[int]) -> None:
        queue.extend(where[c] for c in route if c in where and where[c] not in group + queue)

    for route in routes:
        on(route)
    while queue and len(group) < most:
        robot = queue.pop(0)
        group.append(robot)
        off = {c for c in range(workspace.size) if walkable[c] and c not in crossed | where.keys()}
        route = way(cells[robot], off)
        crossed.update(route)
        on(route)
    width = workspace.width
    near = crossed | {cells[r] for r in group}

    def nearness(robot: int) -> tuple[int, int]:
        row, column = divmod(cells[robot], width)
        return min(abs(row - c // width) + abs(column - c % width) for c in near), robot

    others = sorted((r for r in range(len(cells)) if r not in group), key=nearness)
    wider = frozenset(group + others[: most - len(group)])
    return tuple(dict.fromkeys(g for g in (frozenset(group), wider) if g))


def rescue(stall: Stall, *, search: Callable[..., JointResult] = joint_search) -> Scheduling | None:
    """The scheduler's stall hook (:data:`~tilebots.executor.scheduler.loop.StallHook`): at a
    stall, before any fallback, a joint search until the move stalled is carried out and
    every tile in flight is placed, from the last tick with progress (or, when that state is
    a dead end or too far from it, from the start), acting with the robots involved
    (:func:`involved`, the others frozen) and with more only when that finds nothing; then a
    new scheduler that carries the attempt on from there. The whole schedule, or
    ``None`` when the searches find nothing within ``settings.stall_search`` states each or
    the rest blocks. The searches count into the attempt's stall searches. ``search``: the
    joint search to run (a test passes one that records what it is asked and finds)."""
    problem, moves, starts = stall.problem, stall.moves, stall.starts
    workspace = problem.workspace
    stalled = stall.stalled
    robots = frozenset(range(len(starts)))
    searches = stall.attempt.searches
    found = None
    for cut in dict.fromkeys((stall.last_progress, 0)):
        prefix = stall.ticks[:cut]
        situation, started = situation_after(workspace, problem.start.bits, starts, moves, prefix)
        waiting = [m for m in range(len(moves)) if m not in started]
        # Every move up to the stalled one in the order they start, and the tiles in flight.
        until = waiting.index(stalled) + 1 if stalled in waiting else 0
        for group in involved(workspace, situation, until):
            attempted = (situation, until, group)
            if attempted in searches.failed:
                continue
            found = search(
                workspace,
                situation,
                stall.durations,
                stall.settings.stall_search,
                frozen=robots - group,
                until=until,
            )
            if found.status is JointStatus.FOUND:
                break
            searches.failed.add(attempted)
        if found is not None and found.status is JointStatus.FOUND:
            break
    else:
        return None
    labels = Labels(workspace, moves, range(len(moves)))
    labels.follow(prefix, 1)
    joint_assignments = labels.follow(found.ticks, cut + 1)
    rest = waiting[found.started :]
    middle = Configuration(workspace, found.tiles)
    sub_problem = Problem(problem.name, workspace, middle, problem.goal)
    # The follower goes on as this attempt: its stall searches and its acting count.
    sub = Scheduler.carrying_on(stall, sub_problem, [moves[m] for m in rest], found.cells).run()
    if sub.status is not SchedulingStatus.FINISHED:
        return None
    shift = cut + len(found.ticks)
    later = tuple(replace(a, tick=a.tick + shift, task=rest[a.task]) for a in sub.assignments)
    ticks = (*prefix, *found.ticks, *sub.ticks)
    places = sum(a.kind is ActionKind.PLACE for tick in ticks for a in tick)
    before = tuple(a for a in stall.assignments if a.tick <= cut)
    return Scheduling(
        SchedulingStatus.FINISHED,
        ticks,
        (*before, *joint_assignments, *later),
        f"{len(moves)} moves in {len(ticks)} ticks",
        stall.fallbacks + sub.fallbacks,
        places - len(moves),
        (*started, *waiting[: found.started], *(rest[i] for i in sub.order)),
        rescues=1 + sub.rescues,
    )
