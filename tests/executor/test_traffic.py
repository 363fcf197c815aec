"""Traffic: tracks to goals, robots on the way asked to step aside (to wide tiles rather than
dead ends), claims on a route being cleared, and stops that cascade to robots whose tracks
meet the stopped one."""

from __future__ import annotations

from tilebots.executor.scheduler.ground import Ground
from tilebots.executor.scheduler.runners import Phase, Runner, stop
from tilebots.executor.scheduler.task_book import TaskBook
from tilebots.executor.scheduler.traffic import Traffic
from tilebots.executor.search.paths import Track
from tilebots.planner.move import Move
from tilebots.robots.model import UNIT_DURATIONS, ActionKind

from tests.conftest import make_problem

# A line with a wide block at its right end.
LINE_AND_BLOCK = """
bbbbbb
....bb
"""


def traffic_on(text, *cells):
    problem = make_problem(text)
    at = problem.workspace.index
    ground = Ground(problem.start)
    runners = [Runner(robot, at(cell)) for robot, cell in enumerate(cells)]
    traffic = Traffic(ground, runners, TaskBook(()), UNIT_DURATIONS, 50_000)
    return traffic, runners, at


def test_a_robot_gets_a_track_to_its_goal():
    traffic, (robot,), at = traffic_on(LINE_AND_BLOCK, (0, 0))
    assert traffic.route(robot, 1, {at((0, 3)): 0})
    assert robot.track.cells == [at((0, c)) for c in range(4)]


def test_a_robot_in_the_way_steps_aside_to_a_wide_tile():
    # Robot 1 stands on the line; robot 0 needs the whole line: robot 1 leaves it.
    traffic, (mover, other), at = traffic_on(LINE_AND_BLOCK, (0, 0), (0, 2))
    mover.phase, mover.task = Phase.CARRYING, 0
    traffic.book = TaskBook((Move(at((1, 5)), at((1, 3))),))
    assert not traffic.route(mover, 1, {at((0, 3)): 0})  # the way must be cleared first
    assert traffic.claims[mover.robot] >= {at((0, c)) for c in range(4)}
    # Off the route, and not on (0, 3), the only tile beside the carrier's dropoff.
    assert other.track.final in {at((0, 4)), at((0, 5)), at((1, 4)), at((1, 5))}
    assert traffic.route(mover, 1, {at((0, 3)): 0})


WIDE_END = """
bbbbbb
....bb
....bb
"""


def test_step_aside_prefers_wide_tiles_and_cells_outside_rather():
    traffic, (robot,), at = traffic_on(WIDE_END, (0, 2))
    assert traffic.step_aside(robot, 1, {at((0, 2))}, rather=set())
    assert robot.track.final == at((0, 4))  # not the nearer tiles of the line
    traffic, (robot,), at = traffic_on(WIDE_END, (0, 2))
    assert traffic.step_aside(robot, 1, {at((0, 2))}, rather={at((0, 4))})
    assert robot.track.final == at((1, 4))


def test_a_stop_cascades_to_the_robots_whose_tracks_meet_the_stopped_one():
    traffic, (first, second, third), at = traffic_on(LINE_AND_BLOCK, (0, 0), (0, 2), (1, 5))
    first.track = Track(0, [at((0, 0)), at((0, 1))])
    second.track = Track(0, [at((0, 2)), at((0, 1)), at((0, 0))])  # walks over first's cell
    third.track = Track(0, [at((1, 5)), at((1, 4))])
    stop(traffic.runners, first, 1)
    assert first.track.cells == [at((0, 0))] and second.track.cells == [at((0, 2))]
    assert third.track.final == at((1, 4))


def test_starting_an_action_stands_still_and_gives_up_the_claim():
    traffic, (robot,), at = traffic_on(LINE_AND_BLOCK, (0, 0))
    traffic.claims[robot.robot] = {at((0, 1))}
    traffic.start(robot, 3, ActionKind.PICK, at((0, 1)), Phase.PICKING)
    assert robot.action == (ActionKind.PICK, at((0, 1))) and robot.busy_until == 3
    assert robot.robot not in traffic.claims
    assert robot.track.cells == [at((0, 0))] and robot.track.start == 2


# The only tile beside the dropoff (3, 2) is (2, 2), the widest tile of all.
SOLE_STAND = """
.....
bbbbb
.bbb.
.....
"""


def test_an_idle_robot_keeps_off_the_only_tile_beside_a_dropoff():
    traffic, (_, idle), at = traffic_on(SOLE_STAND, (1, 0), (1, 2))
    traffic.book = TaskBook((Move(at((1, 0)), at((3, 2))),))
    assert at((2, 2)) in traffic.kept_clear()
    assert traffic.step_aside(idle, 1, {at((1, 2))}, set())
    assert idle.track.final == at((2, 2))  # where it would go on width alone
    idle.track = Track.hold(0, at((1, 2)))
    assert traffic.step_aside(idle, 1, {at((1, 2))}, traffic.kept_clear())
    assert idle.track.final not in {at((2, 2)), at((1, 1))}


def test_a_carrier_whose_dropoff_hangs_on_a_tile_in_flight_heads_beside_that_tile():
    # A line (0, 0)-(0, 3); robot 0 carries a tile to (0, 4), robot 1 one to (0, 5), which
    # touches the tiles only once (0, 4) is placed: robot 1 heads for (0, 3) meanwhile.
    problem = make_problem("bbbb...\n.......\n")
    at = problem.workspace.index
    ground = Ground(problem.start)
    runners = [Runner(0, at((0, 2))), Runner(1, at((0, 1)))]
    book = TaskBook((Move(at((1, 0)), at((0, 4))), Move(at((1, 1)), at((0, 5)))))
    traffic = Traffic(ground, runners, book, UNIT_DURATIONS, 50_000)
    assert traffic.dropoff_stands(at((0, 5))) == []  # nothing in flight lands next to it
    for runner, task in zip(runners, (0, 1), strict=True):
        runner.phase, runner.task = Phase.CARRYING, task
    assert traffic.dropoff_stands(at((0, 4))) == [at((0, 3))]
    assert traffic.dropoff_stands(at((0, 5))) == [at((0, 3))]


# A corridor with a side tile below its middle.
CORRIDOR_WITH_SIDING = """
bbbbbbb
...b...
"""


def test_a_robot_waiting_for_a_carrier_on_that_carriers_way_steps_off_it():
    traffic, (waiting, carrier), at = traffic_on(CORRIDOR_WITH_SIDING, (0, 3), (0, 5))
    # Robot 0 collects a relay tile at the east end (task 0); robot 1 carries a later tile
    # (task 1) west, through robot 0's cell. Robot 1 may not send robot 0 off (it is more
    # urgent), and robot 0 waits for the carrier to pass the corridor: it must not wait on
    # the carrier's way, or each waits for the other for good.
    traffic.book = TaskBook((Move(at((1, 6)), at((1, 1))), Move(at((0, 6)), at((1, 0)))))
    waiting.phase, waiting.task = Phase.COLLECTING, 0
    carrier.phase, carrier.task = Phase.CARRYING, 1
    assert traffic.crosses_carriers(waiting, 1, [at((0, 6))])
    assert waiting.track.final == at((1, 3))  # the siding, off the carrier's way
    # A robot with less urgent work than the carrier waits where it is: the carrier may
    # send it off itself, where it is in the way.
    traffic, (waiting, carrier), at = traffic_on(CORRIDOR_WITH_SIDING, (0, 3), (0, 5))
    traffic.book = TaskBook((Move(at((1, 6)), at((1, 1))), Move(at((0, 6)), at((1, 0)))))
    waiting.phase, waiting.task = Phase.FETCHING, 1
    carrier.phase, carrier.task = Phase.CARRYING, 0
    assert traffic.crosses_carriers(waiting, 1, [at((0, 6))])
    assert waiting.track.final == at((0, 3))
