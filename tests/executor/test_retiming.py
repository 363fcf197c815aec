"""Retiming: each robot keeps its actions in their order, each as early as the actions it depends
on allow; a robot that waited for nothing goes earlier, one that waited for another still
does, and picks and places keep their order (so the tiles stay one piece)."""

from __future__ import annotations

from tilebots.executor.core.records import Assignment, Scheduling, SchedulingStatus
from tilebots.executor.improve.retiming import retimed
from tilebots.executor.joint.rescue import rescue
from tilebots.executor.planning import plan_schedule
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.scheduler.loop import Scheduler
from tilebots.executor.settings import ExecutionSettings
from tilebots.robots.model import Action, ActionKind, Durations

from tests.conftest import make_problem
from tests.executor.checker import problems_of
from tests.executor.helpers import moves_of, replayed
from tests.executor.instances import rooms_instance

ROW = "bbbbb"


def scheduling_of(rows, assignments=()):
    """A finished scheduling of ``rows``: per tick the robots' actions, ``None`` a wait."""
    ticks = tuple(
        tuple(Action.wait(r) if a is None else Action(r, a[0], a[1]) for r, a in enumerate(row))
        for row in rows
    )
    return Scheduling(SchedulingStatus.FINISHED, ticks, tuple(assignments), "", 0)


def test_a_robot_that_waited_for_nothing_acts_at_once():
    problem = make_problem(ROW)
    at = problem.workspace.index
    move = ActionKind.MOVE
    # Robot 0 steps right at tick 2, robot 1 (at the other end) steps left at tick 3.
    slow = scheduling_of([(None, None), ((move, (0, 1)), None), (None, (move, (0, 3)))])
    starts = (at((0, 0)), at((0, 4)))
    fast = retimed(problem, slow, starts, Durations())
    assert [moves_of(fast, r) for r in (0, 1)] == [
        [(1, move, (0, 1))],
        [(1, move, (0, 3))],
    ]
    replayed(problem, fast, starts)


def test_a_robot_that_follows_another_still_waits_for_it():
    problem = make_problem(ROW)
    at = problem.workspace.index
    move = ActionKind.MOVE
    # Robot 0 leaves (0, 1) at tick 3; robot 1 steps onto it at tick 4, and both robots move
    # on in one tick at tick 6 (robot 1 right behind robot 0).
    rows = [(None, None)] * 2 + [((move, (0, 2)), None), (None, (move, (0, 1)))]
    rows += [(None, None), ((move, (0, 3)), (move, (0, 2)))]
    starts = (at((0, 1)), at((0, 0)))
    fast = retimed(problem, scheduling_of(rows), starts, Durations())
    assert moves_of(fast, 0) == [(1, move, (0, 2)), (3, move, (0, 3))]
    assert moves_of(fast, 1) == [(2, move, (0, 1)), (3, move, (0, 2))]
    replayed(problem, fast, starts)


def test_robots_put_off_wait_first_and_act_just_in_time():
    problem = make_problem(ROW)
    at = problem.workspace.index
    move = ActionKind.MOVE
    # Robot 0 steps right once; robot 1, at the other end, steps left twice.
    rows = [((move, (0, 1)), (move, (0, 3))), (None, (move, (0, 2)))]
    starts = (at((0, 0)), at((0, 4)))
    for late, first in (((), 1), ((1,), 1), ((0,), 2), ((0, 1), 2)):
        timed = retimed(problem, scheduling_of(rows), starts, Durations(), late)
        assert len(timed.ticks) == 2
        assert moves_of(timed, 0) == [(first, move, (0, 1))]
        assert moves_of(timed, 1) == [(1, move, (0, 3)), (2, move, (0, 2))]  # no slack
        replayed(problem, timed, starts)


def test_longer_actions_keep_their_waits_and_assignments_move_with_their_robot():
    problem = make_problem(ROW)
    at = problem.workspace.index
    move = ActionKind.MOVE
    rows = [(None, None)] * 4 + [((move, (0, 1)), None), (None, (move, (0, 3)))]
    task = Assignment(4, 1, 0, (0, 4), (0, 0))
    starts = (at((0, 0)), at((0, 4)))
    slow = Durations(move=2)
    fast = retimed(problem, scheduling_of(rows, [task]), starts, slow)
    # A move of two ticks: one wait before it at the start too.
    assert [moves_of(fast, r) for r in (0, 1)] == [[(2, move, (0, 1))], [(2, move, (0, 3))]]
    # Two ticks before its robot's next action, as before: at the first tick.
    assert fast.assignments == (Assignment(1, 1, 0, (0, 4), (0, 0)),)
    replayed(problem, fast, starts, slow)


def test_a_schedule_of_several_robots_keeps_its_actions_and_the_order_of_picks_and_places():
    checked = 0
    for seed in range(6):
        problem, plan = rooms_instance(seed)
        for robots in (2, 3):
            starts = tuple(sorted(problem.start.cells)[-robots:])
            scheduling = Scheduler(problem, plan.moves, starts, on_stall=rescue).run()
            if scheduling.status is not SchedulingStatus.FINISHED:
                continue
            checked += 1
            fast = retimed(problem, scheduling, starts, Durations())
            assert len(fast.ticks) <= len(scheduling.ticks)
            for robot in range(robots):
                before, after = moves_of(scheduling, robot), moves_of(fast, robot)
                assert [a[1:] for a in after] == [a[1:] for a in before]
                assert all(new <= old for (new, *_), (old, *_) in zip(after, before, strict=True))
            tiles = (ActionKind.PICK, ActionKind.PLACE)
            order = [[(a.kind, a.cell) for a in tick if a.kind in tiles] for tick in fast.ticks]
            was = [[(a.kind, a.cell) for a in tick if a.kind in tiles] for tick in scheduling.ticks]
            assert [o for o in order if o] == [w for w in was if w]
            replayed(problem, fast, starts)
    assert checked == 12  # every one of the 6 instances with 2 and 3 robots finishes


def test_the_front_door_retimes_several_robots_schedules():
    shorter = 0
    for seed in range(4):
        problem, plan = rooms_instance(seed)
        result = plan_schedule(problem, plan, ExecutionSettings(robots=2))
        unretimed = plan_schedule(problem, plan, ExecutionSettings(robots=2, retime_moves=0))
        assert result.status is ExecutionStatus.FINISHED, result.message
        assert problems_of(problem, result.schedule) == []
        assert result.schedule.makespan <= unretimed.schedule.makespan
        shorter += result.schedule.makespan < unretimed.schedule.makespan
    assert shorter >= 2
