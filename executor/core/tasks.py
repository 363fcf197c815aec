"""Tasks: the plan's moves as units of work, with the precedences that keep them valid.

Tiles are identical, so any robot may carry out any task. What must keep the plan's order:

- picks start in plan order (the executor's *prefix rule*): when every tile in flight has been
  placed the ground is exactly one of the plan's intermediate configurations, in which the
  next move is valid, so the executor can always go on;
- a task whose pickup cell received its tile from an earlier task waits until that task has
  placed it (``waits_for``);
- a task placing where an earlier task picked needs that pick to have taken effect, which the
  prefix rule and the pick and place durations already ensure.
"""

from __future__ import annotations

from dataclasses import dataclass

from tilebots.planner.move import Move


@dataclass(frozen=True, slots=True)
class Task:
    """Move ``index`` of the plan: carry the tile at ``pickup`` to ``dropoff`` (flat cells).

    ``waits_for`` is the earlier task that placed the tile at ``pickup`` (``None`` when the
    tile lies there from the start); it must be done before this task picks.
    """

    index: int
    pickup: int
    dropoff: int
    waits_for: int | None = None


def tasks_of(moves: tuple[Move, ...] | list[Move]) -> tuple[Task, ...]:
    """The tasks of a move sequence with their precedences."""
    placed_by: dict[int, int] = {}
    tasks = []
    for index, move in enumerate(moves):
        tasks.append(Task(index, move.pickup, move.dropoff, placed_by.pop(move.pickup, None)))
        placed_by[move.dropoff] = index
    return tuple(tasks)
