"""Where robots wait and why: the scheduler's account (``Scheduler.held``) of every tick a
robot stood without an action, by what held it."""

from __future__ import annotations

from tilebots.executor.core.records import SchedulingStatus
from tilebots.executor.scheduler.loop import Hold, Scheduler
from tilebots.planner.move import Move
from tilebots.robots.model import ActionKind

from tests.conftest import make_problem
from tests.executor.helpers import replayed

# Move 0 carries (0, 0) round to (2, 4) past (1, 4), which has two tile neighbours (narrow);
# move 1 then carries that tile on to (2, 3).
BROUGHT = """
sbbbb..
bbbbb..
...g...
"""


def scheduled(*starts):
    problem = make_problem(BROUGHT)
    at = problem.workspace.index
    moves = (Move(at((0, 0)), at((2, 4))), Move(at((2, 4)), at((2, 3))))
    cells = tuple(at(cell) for cell in starts)
    scheduler = Scheduler(problem, moves, cells)
    scheduling = scheduler.run()
    assert scheduling.status is SchedulingStatus.FINISHED
    replayed(problem, scheduling, cells)
    waits = [a.robot for tick in scheduling.ticks for a in tick if a.kind is ActionKind.WAIT]
    return scheduler.held, waits


def test_every_wait_is_told_once_by_what_held_the_robot():
    held, waits = scheduled((0, 1), (1, 3))
    assert sum(held.values()) == len(waits) == 10
    # Robot 1 has move 1 from the start, but its way to the stand (1, 4) is narrow and the
    # carrier of move 0 still has to cross it: it waits outside until the carrier is through.
    assert held[Hold.CARRIER_AHEAD] == 6
    assert held[Hold.NO_TASK] == 3  # robot 0, done, while robot 1 carries move 1


def test_a_robot_without_a_task_is_held_by_no_task():
    held, waits = scheduled((0, 1), (1, 3), (1, 1))
    assert waits.count(2) == 11  # the third robot never has a task
    assert held[Hold.NO_TASK] == 11 + 3 and held[Hold.CARRIER_AHEAD] == 6
