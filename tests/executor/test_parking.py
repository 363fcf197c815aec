"""Parking: a schedule for fewer robots becomes one for more, the others walking off every
route in time and waiting (with ticks inserted, or taking over from an acting robot, where a
line leaves no room); and the front door's guarantee that comes of it: more robots are never
slower than fewer where the surplus can be parked."""

from __future__ import annotations

from itertools import pairwise

from tilebots.executor.check.replay import goal_cells, replay, world_of
from tilebots.executor.core.records import Assignment, Scheduling, SchedulingStatus
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.improve import parking
from tilebots.executor.improve.extra_robot import exchange_ticks
from tilebots.executor.improve.parking import parking_candidates, with_parked
from tilebots.executor.improve.retiming import retimed
from tilebots.executor.joint.rescue import rescue
from tilebots.executor.planning import plan_schedule
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.scheduler.loop import Scheduler
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan
from tilebots.robots.model import UNIT_DURATIONS, Action, ActionKind, Durations

from tests.conftest import make_problem
from tests.executor.checker import problems_of
from tests.executor.helpers import moves_of, replayed

# A one-tile-wide line walled in, crossed end to end, with a 2x2 pocket below it.
LINE_WITH_POCKET = """
sbbbbbg
##bb###
##bb###
"""


def line_with_pocket():
    problem = make_problem(LINE_WITH_POCKET)
    at = problem.workspace.index
    return problem, Plan((Move(at((0, 0)), at((0, 6))),)), at


def test_a_robot_parked_on_a_tile_no_one_needs_only_waits():
    problem, plan, at = line_with_pocket()
    alone = Scheduler(problem, plan.moves, (at((0, 1)),), on_stall=rescue).run()
    spots = parking_candidates(problem, alone, (at((0, 1)),))
    assert spots[0] in {at((1, 2)), at((1, 3)), at((2, 2)), at((2, 3))}  # the pocket
    parked = with_parked(problem, alone, [0], 2, (at((0, 1)),), [spots])
    assert parked is not None and parked.parked == (1,)
    assert all(tick[1].kind is ActionKind.WAIT for tick in parked.scheduling.ticks)
    assert [tick[0] for tick in parked.scheduling.ticks] == list(
        a for tick in alone.ticks for a in tick
    )


def test_a_parked_robot_leaves_the_line_before_the_carrier_comes():
    problem, plan, at = line_with_pocket()
    alone = Scheduler(problem, plan.moves, (at((0, 1)),), on_stall=rescue).run()
    parked = with_parked(problem, alone, [0], 2, (at((0, 1)),), [[at((0, 3))]])
    assert parked is not None and parked.starts == (at((0, 1)), at((0, 3)))
    assert len(parked.scheduling.ticks) == len(alone.ticks)
    schedule = Schedule(problem.name, ((0, 1), (0, 3)), parked.scheduling.ticks)
    assert problems_of(problem, schedule) == []


def test_a_robot_that_cannot_get_off_the_line_cannot_be_parked():
    problem = make_problem("sbbbbg")
    at = problem.workspace.index
    alone = Scheduler(
        problem, (Move(at((0, 0)), at((0, 5))),), (at((0, 1)),), on_stall=rescue
    ).run()
    # Nowhere to step aside, and nowhere beside the carrier to put its tile down for it.
    for slack in (0, 100):
        assert with_parked(problem, alone, [0], 2, (at((0, 1)),), [[at((0, 3))]], slack) is None


def checked(problem, parked):
    """The parked schedule, checked (:func:`replayed`)."""
    return replayed(problem, parked.scheduling, parked.starts)


# The carrier starts beside its pickup; the robot at the far end of the line needs three
# steps to reach the pocket and has two before the carrier is there.
FAR_FROM_THE_POCKET = """
#######
#sbbbbg
###b###
#######
"""


def test_a_robot_too_far_from_the_pocket_is_parked_with_a_pause():
    problem = make_problem(FAR_FROM_THE_POCKET)
    at = problem.workspace.index
    plan = (Move(at((1, 1)), at((1, 6))),)
    alone = Scheduler(problem, plan, (at((1, 2)),), on_stall=rescue).run()
    assert len(alone.ticks) == 5
    start, far = (at((1, 2)),), [[at((1, 5))]]
    assert with_parked(problem, alone, [0], 2, start, far) is None  # not without a pause
    parked = with_parked(problem, alone, [0], 2, start, far, slack=1)
    assert parked is not None and parked.pauses == 1 and parked.parked == (1,)
    schedule = checked(problem, parked)
    assert schedule.makespan == 6
    # The inserted tick: the carrier waits while the other robot steps towards the pocket.
    assert schedule.ticks[0][0].kind is ActionKind.WAIT
    assert moves_of(schedule, 1) == [
        (1, ActionKind.MOVE, (1, 4)),
        (2, ActionKind.MOVE, (1, 3)),
        (3, ActionKind.MOVE, (2, 3)),
    ]
    assert [a for _, *a in moves_of(schedule, 0)] == [
        [a.kind, a.cell] for tick in alone.ticks for a in tick
    ]


def test_with_longer_moves_the_robot_far_from_the_pocket_needs_more_pauses():
    problem = make_problem(FAR_FROM_THE_POCKET)
    at = problem.workspace.index
    slow = Durations(move=2, pick=3, place=1)
    plan = (Move(at((1, 1)), at((1, 6))),)
    alone = Scheduler(problem, plan, (at((1, 2)),), slow, on_stall=rescue).run()
    start, far = (at((1, 2)),), [[at((1, 5))]]
    parked = with_parked(problem, alone, [0], 2, start, far, 10, slow)
    # Its moves take two ticks each, the first one too: it is on [1, 3] until tick 6, the
    # carrier steps there in tick 5 but for a tick inserted.
    assert parked is not None and parked.pauses == 1
    cells = tuple(problem.workspace.cell(c) for c in parked.starts)
    schedule = Schedule(problem.name, cells, parked.scheduling.ticks)
    replay(world_of(problem, cells), schedule, goal_cells(problem))
    assert [t for t, *_ in moves_of(schedule, 1)] == [2, 4, 6]


def test_an_acting_robot_walking_onto_the_extra_one_hands_its_part_over():
    problem = make_problem(
        """
        bbbbs
        ...g.
        """
    )
    at = problem.workspace.index
    plan = (Move(at((0, 4)), at((1, 3))),)
    alone = Scheduler(problem, plan, (at((0, 0)),), on_stall=rescue).run()
    parked = with_parked(problem, alone, [0], 2, (at((0, 0)),), [[at((0, 2))]])
    # No tick more: where robot 0 would step onto robot 1, robot 1 goes on in its place.
    assert parked is not None and parked.pauses == 0 and parked.parked == (0,)
    schedule = checked(problem, parked)
    assert schedule.makespan == len(alone.ticks)
    # Robot 0 walks to [0, 1], where at tick 2 it would step onto robot 1: robot 1 goes on
    # from there with its task (assigned again), robot 0 steps back out of the way.
    assert moves_of(schedule, 0) == [(1, ActionKind.MOVE, (0, 1)), (3, ActionKind.MOVE, (0, 0))]
    assert moves_of(schedule, 1) == [
        (3, ActionKind.MOVE, (0, 3)),
        (4, ActionKind.PICK, (0, 4)),
        (5, ActionKind.PLACE, (1, 3)),
    ]
    assert [(a.tick, a.robot) for a in parked.scheduling.assignments] == [(1, 0), (3, 1)]


def test_an_acting_robot_that_waits_beside_the_extra_one_lets_it_stand_in():
    problem = make_problem(
        """
        bbs
        .bg
        """
    )
    at = problem.workspace.index
    # Robot 0 waits a tick on [0, 1], then picks [0, 2], where the extra robot starts: the
    # extra robot can go nowhere, and there is no time for a tick inserted.
    ticks = (
        (Action.wait(0),),
        (Action(0, ActionKind.PICK, (0, 2)),),
        (Action(0, ActionKind.MOVE, (1, 1)),),
        (Action(0, ActionKind.PLACE, (1, 2)),),
    )
    task = Assignment(1, 0, 0, (0, 2), (1, 2))
    waiting = Scheduling(SchedulingStatus.FINISHED, ticks, (task,), "", 0)
    parked = with_parked(problem, waiting, [0], 2, (at((0, 1)),), [[at((0, 2))]])
    assert parked is not None and parked.pauses == 0 and parked.parked == (0,)
    schedule = checked(problem, parked)
    # Instead of waiting, robot 0 steps aside and robot 1 onto its cell, to go on for it.
    assert moves_of(schedule, 0) == [(1, ActionKind.MOVE, (0, 0))]
    assert moves_of(schedule, 1) == [
        (1, ActionKind.MOVE, (0, 1)),
        *((t, a.kind, a.cell) for t, tick in enumerate(ticks, 1) for a in tick if a.cell),
    ]
    assert [(a.tick, a.robot) for a in parked.scheduling.assignments] == [(1, 0), (2, 1)]


def test_a_carrier_hands_its_tile_to_the_robot_in_its_way():
    problem = make_problem(
        """
        sbbbbg
        ......
        """
    )
    at = problem.workspace.index
    alone = Scheduler(
        problem, (Move(at((0, 0)), at((0, 5))),), (at((0, 1)),), on_stall=rescue
    ).run()
    start, blocking = (at((0, 1)),), [[at((0, 3))]]
    relay = exchange_ticks(Durations(), carrying=True)
    assert relay == 3  # the tile down, the two steps, the tile up
    assert with_parked(problem, alone, [0], 2, start, blocking, slack=relay - 1) is None
    parked = with_parked(problem, alone, [0], 2, start, blocking, slack=relay)
    assert parked is not None and parked.pauses == relay
    schedule = checked(problem, parked)
    assert schedule.makespan == len(alone.ticks) + relay
    assert parked.scheduling.relays == 1
    # Robot 0 puts the tile down below the line and steps back; robot 1 carries it on.
    assert moves_of(schedule, 0)[-2:] == [
        (3, ActionKind.PLACE, (1, 2)),
        (4, ActionKind.MOVE, (0, 1)),
    ]
    assert moves_of(schedule, 1)[-1] == (8, ActionKind.PLACE, (0, 5))
    assert [(a.tick, a.robot) for a in parked.scheduling.assignments] == [(1, 0), (5, 1)]


def test_a_relay_for_the_extra_robot_waits_out_longer_actions():
    problem = make_problem(
        """
        sbbbbg
        ......
        """
    )
    at = problem.workspace.index
    slow = Durations(move=2, pick=3, place=2)
    alone = Scheduler(
        problem, (Move(at((0, 0)), at((0, 5))),), (at((0, 1)),), slow, on_stall=rescue
    ).run()
    parked = with_parked(problem, alone, [0], 2, (at((0, 1)),), [[at((0, 3))]], 100, slow)
    assert parked is not None and parked.pauses == exchange_ticks(slow, carrying=True)
    cells = tuple(problem.workspace.cell(c) for c in parked.starts)
    schedule = Schedule(problem.name, cells, parked.scheduling.ticks)
    replay(world_of(problem, cells), schedule, goal_cells(problem))
    assert problems_of(problem, schedule) == []
    for robot in (0, 1):
        # Every action has at least its duration's waits before it, the first one too.
        acted = [(0, None), *((t, kind) for t, kind, _ in moves_of(schedule, robot))]
        for (before, _), (t, kind) in pairwise(acted):
            assert t - before >= slow.of(kind), (robot, t, kind)


def test_a_line_crossed_by_a_carrier_with_robots_on_it_is_never_slower_than_one_robot():
    problem, plan, _ = line_with_pocket()
    one = plan_schedule(problem, plan, ExecutionSettings(robots=1)).schedule
    for robots, starts in ((2, None), (3, None), (2, ((0, 1), (0, 3)))):
        # Without retiming (which makes the two robots' own schedule as short as one robot's
        # here), the robots' own schedule is slower and the parked one wins.
        unretimed = ExecutionSettings(robots=robots, starts=starts, retime_moves=0)
        result = plan_schedule(problem, plan, unretimed)
        assert result.status is ExecutionStatus.FINISHED, result.message
        assert problems_of(problem, result.schedule) == []
        assert result.schedule.makespan <= one.makespan
        assert result.parked and "parked" in result.message
        assert set(result.parked) <= set(result.metrics.idle)


# rooms_instance(22) of tests/executor/instances.py: three robots take 17 ticks, as two do,
# and so do four with one parked (19 before the late timings: the "parking-timings"
# strategy, fewer.timings).
ROOMS = """
g..#.g##
gbbbbbs#
#sb##bs.
####..#.
"""


def test_a_robot_finds_room_where_the_acting_robots_wait_late():
    problem = make_problem(ROOMS)
    at = problem.workspace.index
    pairs = (((1, 6), (0, 5)), ((2, 1), (1, 0)), ((0, 5), (0, 0)), ((2, 6), (0, 5)))
    pairs += (((2, 2), (0, 1)), ((0, 1), (2, 2)))
    plan = Plan(tuple(Move(at(p), at(d)) for p, d in pairs))
    three = plan_schedule(problem, plan, ExecutionSettings(robots=3))
    assert three.schedule.makespan == 17
    # Into the three robots' schedule as it is (each action as early as it may be), the
    # fourth robot needs ticks inserted; with their actions as late as they may be, none.
    base = Scheduling(SchedulingStatus.FINISHED, three.schedule.ticks, three.assignments, "", 0)
    starts = tuple(at(c) for c in three.starts)
    spots = [parking_candidates(problem, base, starts)]
    early = with_parked(problem, base, range(3), 4, starts, spots, slack=10)
    assert early is not None and early.pauses > 0
    late = retimed(problem, base, starts, UNIT_DURATIONS, late=range(3))
    parked = with_parked(problem, late, range(3), 4, starts, spots, slack=10)
    assert parked is not None and parked.pauses == 0 and len(parked.scheduling.ticks) == 17
    checked(problem, parked)


def test_the_tiles_of_any_tick_come_from_the_snapshots_as_from_a_replay():
    problem = make_problem(FAR_FROM_THE_POCKET)
    at = problem.workspace.index
    plan = (Move(at((1, 1)), at((1, 6))),)
    alone = Scheduler(problem, plan, (at((1, 2)),), on_stall=rescue).run()
    # Snapshots every 2 ticks: the tiles of most ticks come from a snapshot and the ticks after.
    timeline = parking._Timeline(problem, alone.ticks, (at((1, 2)),), snapshot_ticks=2)
    tiles = set(problem.start.cells)
    expected = [set(tiles)]
    for t in range(1, len(alone.ticks) + 1):
        tiles = (tiles - timeline.picks[t]) | timeline.places[t]
        expected.append(set(tiles))
    for t in (5, 0, 3, 4, 1, 2):  # in any order
        assert timeline.tiles_after(problem.start.cells, t) == expected[t]
    assert expected[-1] == set(problem.goal.cells)
