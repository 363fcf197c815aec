"""A whole schedule checked against the rules of a tick (rules.py) from the problem's world
to its goal: :func:`replay`, and :func:`accepted` for a scheduling of the scheduler's; the
world and goal tiles of a problem."""

from __future__ import annotations

from collections.abc import Sequence

from tilebots.executor.check.connectivity import CellGround
from tilebots.executor.check.rules import ScheduleViolation, TickRules, World, start_world
from tilebots.executor.core.records import Scheduling
from tilebots.executor.core.schedule import Schedule
from tilebots.maps.tilemap import Cell
from tilebots.planner.problem import Problem


def world_of(problem: Problem, starts: Sequence[Cell]) -> World:
    workspace = problem.workspace
    obstacles = frozenset(workspace.cell(i) for i in range(workspace.size) if not workspace.free[i])
    tiles = frozenset(workspace.cell(i) for i in problem.start.cells)
    return start_world(workspace.height, workspace.width, obstacles, tiles, starts)


def goal_cells(problem: Problem) -> frozenset[Cell]:
    return frozenset(problem.workspace.cell(i) for i in problem.goal.cells)


def replay(world: World, schedule: Schedule, goal: frozenset[Cell]) -> World:
    """Apply ``schedule`` to ``world`` tick by tick, every rule checked:
    the world after the last tick, or :class:`ScheduleViolation` at the first broken rule, or
    when the last tick does not leave exactly ``goal`` with no robot carrying."""
    # The tiles stay one piece from tick to tick once they are (every tick checks it).
    rules = TickRules(world)
    joined = CellGround.connected(world.tiles)
    for index in range(schedule.makespan):
        rules.apply(index + 1, schedule.ticks[index], joined)
    world = rules.world()
    check_goal(world, schedule, goal)
    return world


def check_goal(world: World, schedule: Schedule, goal: frozenset[Cell]) -> None:
    """The last tick leaves exactly ``goal`` with no robot carrying."""
    if world.tiles != goal or any(r.carrying for r in world.robots):
        missing = len(goal - world.tiles)
        raise ScheduleViolation(
            f"after tick {schedule.makespan}: {missing} goal cells are empty"
            + (", a robot still carries a tile" if any(r.carrying for r in world.robots) else "")
        )


def accepted(problem: Problem, starts: tuple[int, ...], scheduling: Scheduling) -> bool:
    """Whether a finished scheduling is accepted, rule by rule, tick by tick."""
    cells = tuple(problem.workspace.cell(c) for c in starts)
    schedule = Schedule(problem.name, cells, scheduling.ticks)
    try:
        replay(world_of(problem, cells), schedule, goal_cells(problem))
    except ScheduleViolation:
        return False
    return True
