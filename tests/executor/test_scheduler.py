"""The tick loop: one action per robot and tick, ordered by robot; a stall makes one robot
fewer act on tasks, and a stall with one acting robot ends BLOCKED with no ticks."""

from __future__ import annotations

from tilebots.executor.core.records import SchedulingStatus
from tilebots.executor.core.tasks import tasks_of
from tilebots.executor.joint.rescue import rescue
from tilebots.executor.scheduler import traffic
from tilebots.executor.scheduler.loop import Scheduler, SchedulerSettings
from tilebots.executor.scheduler.sleepers import Sleepers
from tilebots.executor.search.paths import Reservations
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


def _schedules(cases):
    """The ticks the scheduler gives each case (problem, plan, robots)."""
    found = []
    for problem, plan, robots in cases:
        starts = choose_starts(problem, robots, tasks_of(plan.moves))
        found.append(Scheduler(problem, plan.moves, starts, on_stall=rescue).run().ticks)
    return found


def test_robots_that_sleep_and_searches_not_run_again_change_no_tick(monkeypatch):
    # Rooms joined by a corridor and small random structures, where three robots wait for
    # each other, relay and back off: the same ticks with and without the shortcuts.
    cases = [(*rooms_instance(seed, moves=12), 3) for seed in (0, 1, 8)]
    cases += [(*random_instance(seed, moves=12), 3) for seed in (2, 3, 8)]
    skipped = []
    asleep = Sleepers.asleep

    def counted(self, runner, tick):
        skipped.append(asleep(self, runner, tick))
        return skipped[-1]

    monkeypatch.setattr(Sleepers, "asleep", counted)
    searched = []
    find_track = traffic.find_track
    monkeypatch.setattr(traffic, "find_track", lambda *a: searched.append(1) or find_track(*a))
    shortcuts = _schedules(cases)
    assert sum(skipped) > 300
    runs = len(searched)
    monkeypatch.setattr(Sleepers, "asleep", lambda self, runner, tick: False)
    monkeypatch.setattr(Reservations, "first_taken", lambda self, cell, tick: -1)
    assert _schedules(cases) == shortcuts
    assert len(searched) - runs > runs
