"""An extra robot's way through a fixed schedule, step by step, and the schedule it makes.

Parking (parking.py) searches how a robot added to a schedule for fewer robots gets through
it: along the schedule's own ticks, or through ticks inserted for it (pauses, exchanges), or
by taking over an acting robot's actions (hand-overs, stand-ins; the robots are alike, so
their ids swap from there on). Here are those steps and :func:`embed`, which writes the
schedule with the extra robot in it: the inserted ticks, the actions of each part done by
whichever robot holds it, and the tasks assigned again where a part changes hands.

Cells are the workspace's flat indices; the schedule's actions use ``(row, col)``.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import replace

from tilebots.executor.core.records import Assignment, Scheduling
from tilebots.planner.problem import Problem
from tilebots.robots.model import Action, ActionKind, Durations


class Step(enum.Enum):
    """How an extra robot gets through one tick of the schedule being built."""

    ALONG = "along"
    """A tick of the fixed schedule: the robot waits or moves beside the others."""
    PAUSE = "pause"
    """An inserted tick: every other robot waits, the extra robot moves (or waits)."""
    HAND_OVER = "hand over"
    """A tick of the fixed schedule in which an acting robot carrying nothing would step
    onto the extra robot's cell: neither moves, the extra robot takes over its actions."""
    STAND_IN = "stand in"
    """A tick of the fixed schedule in which an acting robot beside the extra robot, carrying
    nothing, waits: it steps aside onto a free tile instead while the extra robot steps onto
    its cell and takes over its actions (with actions of one tick only: a wait may be the
    first tick of a longer action)."""
    EXCHANGE = "exchange"
    """Inserted ticks in which an acting robot beside the extra robot steps aside onto a
    free tile while the extra robot steps onto its cell and takes over its actions (one
    carrying a tile puts it down beside it first, and the extra robot picks it up)."""


Steps = list[tuple[Step, int, int, int]]
"""An extra robot's way: per step its cell at the end, the robot taken over and where that
robot's tile is put down (each -1 when there is none)."""


def exchange_ticks(durations: Durations, carrying: bool) -> int:
    """The ticks an exchange inserts: the tile put down (when carrying), the two steps, the
    tile picked up, and the waits of the longest action the extra robot may do next (an
    action of ``d`` ticks is ``d - 1`` waits and then the action)."""
    handling = durations.place + durations.pick if carrying else 0
    return handling + durations.move + durations.longest - 1


def embed(
    problem: Problem,
    scheduling: Scheduling,
    starts: Sequence[int],
    start: int,
    steps: Steps,
    durations: Durations,
) -> tuple[Scheduling, tuple[int, ...]]:
    """``scheduling`` (robots on ``starts``) with one robot more, starting on ``start`` and
    going through ``steps``, then waiting: the new schedule and its starts."""
    index, cell = problem.workspace.index, problem.workspace.cell
    extra = len(starts)
    robots = range(extra + 1)
    # Who does each part from here on: the acting robots' parts, then the extra robot's.
    robot_of = list(robots)
    position = [*starts, start]
    by_tick: dict[int, list[Assignment]] = {}
    for a in scheduling.assignments:
        by_tick.setdefault(a.tick, []).append(a)
    assignments: list[Assignment] = []
    task_of: dict[int, Assignment] = {}  # part -> its last task
    picked: set[int] = set()  # parts that picked since their last task was assigned
    ticks: list[tuple[Action, ...]] = []

    def emit(actions: dict[int, Action]) -> None:
        for robot, action in actions.items():
            if action.kind is ActionKind.MOVE:
                position[robot] = index(action.cell)  # type: ignore[arg-type]
        ticks.append(tuple(actions.get(r, Action.wait(r)) for r in robots))

    def wait(count: int) -> None:
        for _ in range(count):
            emit({})

    def reassign(part: int, robot: int, tick: int) -> None:
        if part in task_of:
            assignments.append(replace(task_of[part], tick=tick, robot=robot))

    # After its steps the extra robot waits on its parking tile to the end.
    parked = steps[-1][1] if steps else start
    inserted = (Step.PAUSE, Step.EXCHANGE)
    rest = len(scheduling.ticks) - sum(step not in inserted for step, *_ in steps)
    fixed = iter(scheduling.ticks)
    done = 0  # ticks of the fixed schedule emitted
    relays = scheduling.relays
    for step, to, part, spot in [*steps, *[(Step.ALONG, parked, -1, -1)] * rest]:
        doer = robot_of[extra]
        if step is Step.PAUSE:
            emit({doer: Action(doer, ActionKind.MOVE, cell(to))} if to != position[doer] else {})
            continue
        if step is Step.EXCHANGE:
            # Each action with its waits before it: the tile down, the two steps, the tile
            # up, and the waits of the next action the extra robot does for the other.
            other = robot_of[part]
            cell_of_other = position[other]
            if spot >= 0:
                wait(durations.place - 1)
                emit({other: Action(other, ActionKind.PLACE, cell(spot))})
            wait(durations.move - 1)
            emit(
                {
                    other: Action(other, ActionKind.MOVE, cell(to)),
                    doer: Action(doer, ActionKind.MOVE, cell(cell_of_other)),
                }
            )
            if spot >= 0 or part not in picked:
                reassign(part, doer, len(ticks) + 1)
            relays += spot >= 0
            if spot >= 0:
                wait(durations.pick - 1)
                emit({doer: Action(doer, ActionKind.PICK, cell(spot))})
            wait(durations.longest - 1)
            robot_of[part], robot_of[extra] = doer, other
            continue
        done += 1
        tick = len(ticks) + 1
        for a in by_tick.pop(done, ()):
            task_of[a.robot] = a
            picked.discard(a.robot)
            assignments.append(replace(a, tick=tick, robot=robot_of[a.robot]))
        actions: dict[int, Action] = {}
        for action in next(fixed):
            if action.kind is ActionKind.PICK:
                picked.add(action.robot)
            if action.kind is not ActionKind.WAIT:
                actions[robot_of[action.robot]] = replace(action, robot=robot_of[action.robot])
        if step is Step.HAND_OVER:
            # Neither moves: the extra robot carries on with the part, the mover idles.
            mover = robot_of[part]
            del actions[mover]
            robot_of[part], robot_of[extra] = doer, mover
            if part not in picked:
                reassign(part, doer, tick + 1)
        elif step is Step.STAND_IN:
            # The waiting robot steps aside, the extra robot onto its cell, for its part.
            waiting = robot_of[part]
            actions[waiting] = Action(waiting, ActionKind.MOVE, cell(to))
            actions[doer] = Action(doer, ActionKind.MOVE, cell(position[waiting]))
            robot_of[part], robot_of[extra] = doer, waiting
            if part not in picked:
                reassign(part, doer, tick + 1)
        elif to != position[doer]:
            actions[doer] = Action(doer, ActionKind.MOVE, cell(to))
        emit(actions)
    for left in by_tick.values():  # assignments after the last tick, if any: as they are
        assignments += [replace(a, robot=robot_of[a.robot]) for a in left]
    assignments.sort(key=lambda a: (a.tick, a.robot))
    return (
        replace(scheduling, ticks=tuple(ticks), assignments=tuple(assignments), relays=relays),
        (*starts, start),
    )
