"""Retiming: the same actions of a checked schedule, each as early as what it depends on allows.

Every robot keeps its own actions in their order; only its waits change. An action waits for
what came before it where it matters, as in the schedule it comes from: the robot's action
before it (at least the new action's duration later, or as much as before where that was
less), the action before it on each cell it touches (a move touches the cell it leaves and the
one it enters, a pick or place its tile's cell), and, for picks and places, the pick or place
before it anywhere (the tiles go through the same configurations, so they stay one piece).
Actions that came in the same tick and depend on each other stay in one tick; one that came
later stays later. So every cell sees the same events in the same order as before (no robot
meets another, swaps with it, walks off the tiles or picks under a robot), the tiles the same
configurations, and no action comes later than it did: the schedule gets no longer, and shorter
wherever some robot waited for nothing (docs/executor.md, "Retiming"). Parking inserts ticks in
which every acting robot waits; here only the robots that meet the parked one keep waiting.

Cells are the workspace's flat indices; the schedule's actions use ``(row, col)``.
"""

from __future__ import annotations

from bisect import bisect_left
from collections.abc import Callable, Collection, Sequence
from dataclasses import replace

from tilebots.executor.core.records import Assignment, Scheduling
from tilebots.planner.problem import Problem
from tilebots.robots.model import Action, ActionKind, Durations


def retimed(
    problem: Problem,
    scheduling: Scheduling,
    starts: Sequence[int],
    durations: Durations,
    late: Collection[int] = (),
) -> Scheduling:
    """``scheduling`` (robots on ``starts``) with every action as early as the actions it
    depends on allow (module docstring); its assignments move with the robots' actions.
    Then the actions of the robots in ``late`` are put off as late as the actions that
    depend on them allow within that makespan (they wait first and act just in time; each
    dependency still holds, so the schedule stays as valid and as long): an extra robot may
    find room to pass where they would have stood waiting (planning.py)."""
    index = problem.workspace.index
    robots = len(starts)
    # The actions, in tick order: (tick, action).
    events = [(t, a) for t, tick in enumerate(scheduling.ticks, 1) for a in tick if a.cell]
    # Actions of one tick that depend on each other share one new tick: one group each.
    group = list(range(len(events)))

    def root(e: int) -> int:
        while group[e] != e:
            group[e] = group[group[e]]
            e = group[e]
        return e

    after: list[list[tuple[int, int]]] = [[] for _ in events]  # e -> (earlier event, gap)
    earliest = [1] * len(events)  # the least new tick of each event, from its robot's start
    last_on: dict[int, int] = {}  # cell -> the last event that touched it
    last_tiles = -1  # the last pick or place
    last_of = [-1] * robots  # robot -> its last event
    position = list(starts)

    def depends(before: int, e: int) -> None:
        if events[before][0] == events[e][0]:
            group[root(before)] = root(e)
        else:
            after[e].append((before, 1))

    for e, (t, action) in enumerate(events):
        cell = index(action.cell)  # type: ignore[arg-type]
        robot = action.robot
        touched = [cell]
        if action.kind is ActionKind.MOVE:
            touched.append(position[robot])
            position[robot] = cell
        else:
            if last_tiles >= 0:
                depends(last_tiles, e)
            last_tiles = e
        for c in touched:
            if c in last_on:
                depends(last_on[c], e)
            last_on[c] = e
        # Its own action before it: at least its duration earlier (or as much as it was).
        duration = durations.of(action.kind)
        before = last_of[robot]
        if before < 0:
            earliest[e] = min(t, duration)
        else:
            after[e].append((before, min(t - events[before][0], duration)))
        last_of[robot] = e
    # Every dependency points back in ticks: the events in tick order are in order.
    new_tick: dict[int, int] = {}
    members: dict[int, list[int]] = {}
    for e in range(len(events)):
        members.setdefault(root(e), []).append(e)
    for e in range(len(events)):
        g = root(e)
        if g in new_tick:
            continue
        new_tick[g] = max(
            [earliest[m] for m in members[g]]
            + [new_tick[root(b)] + gap for m in members[g] for b, gap in after[m]]
        )
    makespan = max(new_tick.values(), default=0)
    if late:
        # A group of actions of several robots stays where it is unless all of them may move.
        movable = {g for g, ms in members.items() if all(events[m][1].robot in late for m in ms)}
        _put_off(new_tick, members, after, root, makespan, movable)
    waits = [Action.wait(r) for r in range(robots)]  # values: one per robot serves every tick
    ticks = [list(waits) for _ in range(makespan)]
    moved: list[list[tuple[int, int]]] = [[] for _ in range(robots)]  # robot -> (old, new)
    for e, (t, action) in enumerate(events):
        tick = new_tick[root(e)]
        ticks[tick - 1][action.robot] = action
        moved[action.robot].append((t, tick))
    assignments = tuple(
        sorted(
            (_moved(a, moved[a.robot]) for a in scheduling.assignments),
            key=lambda a: (a.tick, a.robot),
        )
    )
    return replace(scheduling, ticks=tuple(map(tuple, ticks)), assignments=assignments)


def _put_off(
    new_tick: dict[int, int],
    members: dict[int, list[int]],
    after: Sequence[Sequence[tuple[int, int]]],
    root: Callable[[int], int],
    makespan: int,
    movable: Collection[int],
) -> None:
    """``new_tick`` (each group's earliest tick) with every group of ``movable`` as late as
    the groups that depend on it allow, none past ``makespan``. In reverse order of the
    earliest ticks (each dependency points to a strictly earlier one), a group's tick is
    final once every group depending on it has its own."""
    latest = dict.fromkeys(new_tick, makespan)
    for g in sorted(new_tick, key=new_tick.__getitem__, reverse=True):
        tick = latest[g] if g in movable else new_tick[g]
        new_tick[g] = tick
        for m in members[g]:
            for before, gap in after[m]:
                b = root(before)
                latest[b] = min(latest[b], tick - gap)


def _moved(assignment: Assignment, ticks: Sequence[tuple[int, int]]) -> Assignment:
    """``assignment`` at the new tick of its robot: as far before the robot's next action as
    it was (right after its last one when none follows), after its action before; ``ticks``
    are the robot's actions' (old, new) ticks in order."""
    tick = assignment.tick
    # The robot's first action at or after the assignment's tick (a long schedule has
    # thousands per robot: a bisection, not a look along them).
    later = bisect_left(ticks, tick, key=lambda pair: pair[0])
    least = ticks[later - 1][1] + 1 if later else 1
    if later == len(ticks):
        return replace(assignment, tick=least)
    old, new = ticks[later]
    return replace(assignment, tick=max(least, min(tick, new - (old - tick))))
