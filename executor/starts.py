"""Robot start cells: the robot-count limit, checks of given starts, and automatic choice.

The limit: while a tile is being picked no robot stands on it, and every robot stands on a
tile, so ``k`` robots need ``k + 1`` tiles: ``k <= n - 1`` whenever the plan moves a tile
(``k <= n`` for an empty plan). Robots that fit this count can still block each other on a
narrow structure; the scheduler finds that out and reports it before any tick is executed.
"""

from __future__ import annotations

from collections.abc import Sequence

from tilebots.executor.core.tasks import Task
from tilebots.maps.tilemap import Cell
from tilebots.planner.configuration import tile_distances
from tilebots.planner.problem import Problem


class StartError(ValueError):
    """Robots that cannot be started as asked; the message is one line saying why."""


def robot_limit(problem: Problem, moves: int) -> int:
    """The most robots the structure can hold while the plan's tiles move."""
    return problem.n - 1 if moves else problem.n


def check_count(problem: Problem, count: int, moves: int) -> None:
    if count < 1:
        raise StartError(f"robots: expected at least 1 robot, found {count}")
    limit = robot_limit(problem, moves)
    if count > limit:
        rule = "n - 1" if moves else "n"
        why = " while tiles move" if moves else ""
        raise StartError(
            f"robots: {count} robots are more than the structure can hold: it has n = "
            f"{problem.n} tiles, so at most {rule} = {limit} robots{why}"
        )


def check_starts(problem: Problem, starts: Sequence[Cell], count: int) -> tuple[int, ...]:
    """The flat cells of user-given starts, or :class:`StartError` naming the bad one."""
    if len(starts) != count:
        raise StartError(f"starts: {len(starts)} start cells given for {count} robots")
    workspace = problem.workspace
    seen: dict[int, int] = {}
    cells = []
    for robot, cell in enumerate(starts):
        if not workspace.inside(cell) or workspace.index(cell) not in problem.start:
            raise StartError(f"robot {robot}: start {list(cell)} is not a start tile")
        index = workspace.index(cell)
        if index in seen:
            raise StartError(
                f"robot {robot}: start {list(cell)} is robot {seen[index]}'s start as well"
            )
        seen[index] = robot
        cells.append(index)
    return tuple(cells)


def choose_starts(problem: Problem, count: int, tasks: Sequence[Task]) -> tuple[int, ...]:
    """``count`` distinct start tiles, robot ``i`` near the pickup of task ``i`` (deterministic).

    Robots do not start on the first pickups, which would have to be vacated first.
    """
    start = problem.start
    soon = {t.pickup for t in tasks[: count + 1]}
    chosen: list[int] = []
    for robot in range(count):
        if tasks:
            target = tasks[min(robot, len(tasks) - 1)].pickup
            if target not in start:
                target = tasks[0].pickup
            around = tile_distances(problem.workspace, start.bits, target)
        else:
            around = {}
        free = [c for c in start.cells if c not in chosen]
        preferred = [c for c in free if c not in soon] or free
        chosen.append(min(preferred, key=lambda c: (around.get(c, 1 << 30), c)))
    return tuple(chosen)


def spread_starts(problem: Problem, count: int, tasks: Sequence[Task]) -> tuple[int, ...]:
    """``count`` distinct start tiles spread out and away from the first pickup, on wide
    parts of the structure where they can (the second choice, when robots started near the
    first pickups block each other)."""
    start, workspace = problem.start, problem.workspace
    soon = {t.pickup for t in tasks[: count + 1]}
    origin = tasks[0].pickup if tasks and tasks[0].pickup in start else start.cells[0]
    far = tile_distances(workspace, start.bits, origin)
    degree = {c: sum(start.bits >> nb & 1 for nb in workspace.neighbours[c]) for c in start.cells}
    chosen: list[int] = []
    for _ in range(count):
        free = [c for c in start.cells if c not in chosen]
        preferred = [c for c in free if c not in soon] or free
        nearest = {c: far.get(c, 0) for c in preferred}
        for robot in chosen:
            around = tile_distances(workspace, start.bits, robot)
            for c in preferred:
                nearest[c] = min(nearest[c], around.get(c, 0))
        chosen.append(max(preferred, key=lambda c: (degree[c] >= 3, nearest[c], -c)))
    return tuple(chosen)
