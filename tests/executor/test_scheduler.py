"""The tick loop: one action per robot and tick, ordered by robot; a stall makes one robot
fewer act on tasks, and a stall with one acting robot ends BLOCKED with no ticks."""

from __future__ import annotations

from tilebots.executor.core.records import SchedulingStatus
from tilebots.executor.core.tasks import tasks_of
from tilebots.executor.joint.rescue import rescue
from tilebots.executor.scheduler.loop import Scheduler
from tilebots.executor.scheduler.settings import SchedulerSettings
from tilebots.executor.starts import choose_starts
from tilebots.planner.move import Move

from tests.conftest import make_problem
from tests.executor.helpers import WIDE
from tests.executor.instances import random_instance, rooms_instance


def test_every_tick_has_one_action_per_robot_in_robot_order():
    problem = make_problem(WIDE)
    at = problem.workspace.index
    moves = (Move(at((0, 1)), at((0, 0))), Move(at((0, 10)), at((0, 11))))
    scheduling = Scheduler(problem, moves, (at((1, 2)), at((1, 9))), on_stall=rescue).run()
    assert scheduling.status is SchedulingStatus.FINISHED and scheduling.fallbacks == 0
    assert all([a.robot for a in tick] == [0, 1] for tick in scheduling.ticks)
    assert scheduling.message == f"2 moves in {len(scheduling.ticks)} ticks"
    assert [(a.robot, a.task) for a in scheduling.assignments] == [(0, 0), (1, 1)]


def test_stalls_fall_back_to_fewer_acting_robots_then_block():
    # A line crossed end to end: the second robot can never make way.
    problem = make_problem("sbbbbg")
    at = problem.workspace.index
    moves = (Move(at((0, 0)), at((0, 5))),)
    settings = SchedulerSettings(stall_ticks=5)
    scheduling = Scheduler(
        problem, moves, (at((0, 1)), at((0, 4))), settings=settings, on_stall=rescue
    ).run()
    assert scheduling.status is SchedulingStatus.BLOCKED and scheduling.ticks == ()
    assert scheduling.fallbacks == 1
    assert scheduling.message.startswith("2 robots cannot carry out move 0 (pickup [0, 0]")


def test_a_run_given_longest_stops_there_and_is_unchanged_below_it():
    problem = make_problem(WIDE)
    at = problem.workspace.index
    moves = (Move(at((0, 1)), at((0, 0))), Move(at((0, 10)), at((0, 11))))
    starts = (at((1, 2)), at((1, 9)))
    full = Scheduler(problem, moves, starts, on_stall=rescue).run()
    length = len(full.ticks)
    cut = Scheduler(problem, moves, starts, longest=length, on_stall=rescue).run()
    assert cut.status is SchedulingStatus.LONGER and cut.ticks == ()
    assert Scheduler(problem, moves, starts, longest=length + 1, on_stall=rescue).run() == full


def _schedules(cases, shortcuts=True):
    """The ticks the scheduler gives each case (problem, plan, robots), with or without the
    ``shortcuts`` of SchedulerSettings; and what they saved and cost: the decisions not
    taken again for a robot asleep, the searches not run again, and the searches run (of the
    first scheduler of each case, not of those a stall's rescue carries on with)."""
    found, asleep, not_again, searched = [], 0, 0, 0
    for problem, plan, robots in cases:
        starts = choose_starts(problem, robots, tasks_of(plan.moves))
        settings = SchedulerSettings(shortcuts=shortcuts)
        scheduler = Scheduler(problem, plan.moves, starts, settings=settings, on_stall=rescue)
        found.append(scheduler.run().ticks)
        traffic = scheduler.traffic
        asleep += scheduler.sleepers.saved
        not_again += traffic.saved
        searched += traffic.searches - traffic.saved
    return found, asleep, not_again, searched


def test_robots_that_sleep_and_searches_not_run_again_change_no_tick():
    # Rooms joined by a corridor and small random structures, where three robots wait for
    # each other, relay and back off: the same ticks with and without the shortcuts.
    cases = [(*rooms_instance(seed, moves=12), 3) for seed in (0, 1, 8)]
    cases += [(*random_instance(seed, moves=12), 3) for seed in (2, 3, 8)]
    shortcuts, asleep, not_again, searched = _schedules(cases)
    assert asleep > 300 and not_again > 0
    every_time, *saved, searched_every_time = _schedules(cases, shortcuts=False)
    assert every_time == shortcuts
    assert saved == [0, 0] and searched_every_time > searched
