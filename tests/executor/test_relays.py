"""Relays: a carrier barred by a robot that cannot make way puts its tile down next to it for
that robot to carry on, so several robots finish where they used to block each other; and the
relay module's plan, barring robot and hand-over on their own."""

from __future__ import annotations

from pathlib import Path

import pytest
from tilebots.executor.planning import plan_schedule, plan_schedules
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.scheduler.ground import Ground
from tilebots.executor.scheduler.relays import Relays
from tilebots.executor.scheduler.runners import Phase, Runner
from tilebots.executor.scheduler.settings import SchedulerSettings
from tilebots.executor.scheduler.task_book import TaskBook
from tilebots.executor.scheduler.traffic import Traffic
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan
from tilebots.robots.model import UNIT_DURATIONS, ActionKind, Durations

from tests.conftest import make_problem
from tests.executor.checker import problems_of
from tests.executor.instances import paper_instance

PAPER = Path(__file__).resolve().parents[2] / "maps" / "paper"

# A line of tiles with free cells below it: a relay tile fits beside the line.
LINE_WITH_ROOM = """
sbbbbg
......
"""


paper = paper_instance


def actions(schedule, kind: ActionKind) -> list[tuple[int, tuple[int, int]]]:
    """(robot, cell) of every ``kind`` action, in schedule order."""
    return [(a.robot, a.cell) for tick in schedule.ticks for a in tick if a.kind is kind]


@pytest.mark.parametrize("number", [1, 2, 3, 4, 5])
def test_paper_maps_with_glc_plans_finish_for_two_to_four_robots(number):
    problem, plan = paper(number)
    # One call for the three counts: the result for k robots builds on those for fewer, the
    # same results as a call per count at about two thirds of the time.
    results = plan_schedules(problem, plan, (2, 3, 4), ExecutionSettings())
    for robots, result in results.items():
        assert result.status is ExecutionStatus.FINISHED, (robots, result.message)
        # The independent checker replays every rule and ends on the goal with no tile held.
        assert problems_of(problem, result.schedule) == []
        assert result.schedule.robots == robots
        places = len(actions(result.schedule, ActionKind.PLACE))
        assert len(actions(result.schedule, ActionKind.PICK)) == places
        assert places == len(plan.moves) + result.relays
        assert result.metrics.relays == result.relays


def test_relays_are_what_gets_two_robots_through_paper_map_4():
    problem, plan = paper(4)
    without = SchedulerSettings(relays=False)
    blocked = plan_schedule(problem, plan, ExecutionSettings(robots=2, scheduler=without))
    assert blocked.status is ExecutionStatus.BLOCKED and blocked.schedule is None
    relayed = plan_schedule(problem, plan, ExecutionSettings(robots=2))
    assert relayed.status is ExecutionStatus.FINISHED and relayed.relays > 0
    assert problems_of(problem, relayed.schedule) == []


def test_a_tile_carried_past_a_robot_on_a_line_is_relayed_beside_it():
    problem = make_problem(LINE_WITH_ROOM)
    ws = problem.workspace
    plan = Plan((Move(ws.index((0, 0)), ws.index((0, 5))),))
    # Robot 1 stands on the only tile next to the dropoff and has nowhere to step aside.
    settings = ExecutionSettings(robots=2, starts=((0, 1), (0, 4)))
    result = plan_schedule(problem, plan, settings)
    assert result.status is ExecutionStatus.FINISHED, result.message
    assert problems_of(problem, result.schedule) == []
    assert result.relays == 1
    picks = actions(result.schedule, ActionKind.PICK)
    places = actions(result.schedule, ActionKind.PLACE)
    # Robot 0 picks the tile and puts it down below the line; robot 1 takes it on to [0, 5].
    assert picks[0] == (0, (0, 0)) and places[0][0] == 0 and places[0][1][0] == 1
    assert picks[1] == (1, places[0][1]) and places[1] == (1, (0, 5))


def test_without_a_free_cell_beside_the_line_no_relay_is_possible():
    # The one-row map of test_multi_robot.py: no cell beside the line, so no schedule.
    problem = make_problem("sbbbbg")
    ws = problem.workspace
    plan = Plan((Move(ws.index((0, 0)), ws.index((0, 5))),))
    result = plan_schedule(problem, plan, ExecutionSettings(robots=2))
    assert result.status is ExecutionStatus.BLOCKED and result.relays == 0


def test_relays_keep_every_rule_with_longer_actions():
    problem, plan = paper(4)
    durations = Durations(move=2, pick=3, place=2)
    result = plan_schedule(problem, plan, ExecutionSettings(robots=3, durations=durations))
    assert result.status is ExecutionStatus.FINISHED, result.message
    assert result.relays > 0
    assert problems_of(problem, result.schedule) == []


def relay_parts(*cells):
    """The relays of a scheduling run on LINE_WITH_ROOM, robots on ``cells``; robot 0 has
    picked (0, 0) for task 0, to (0, 5)."""
    problem = make_problem(LINE_WITH_ROOM)
    at = problem.workspace.index
    ground = Ground(problem.start)
    book = TaskBook((Move(at((0, 0)), at((0, 5))),))
    runners = [Runner(robot, at(cell)) for robot, cell in enumerate(cells)]
    traffic = Traffic(ground, runners, book, UNIT_DURATIONS, 50_000)
    ground.begin_pick(at((0, 0)), 0)
    runners[0].task, runners[0].phase = 0, Phase.CARRYING
    return Relays(ground, runners, book, traffic, patience=1), runners, at


def test_the_relay_plan_puts_the_tile_beside_the_line_where_the_robot_ahead_reaches_it():
    relays, (carrier, ahead), at = relay_parts((0, 1), (0, 4))
    relay = relays.plan(carrier, at((0, 5)))
    assert relay is not None and relay.to == ahead.robot
    assert relay.spot in {at((0, c)) for c in range(1, 4)}
    assert relay.cell == relay.spot + 6  # the free cell below the spot
    assert relay.cell == at((1, 3))  # where the robot ahead reaches it soonest


def test_no_relay_to_a_robot_that_is_busy_with_a_tile_of_its_own():
    relays, (carrier, ahead), at = relay_parts((0, 1), (0, 3))
    # The robot ahead carries a tile to (0, 5) but is not on its way there (barred itself).
    ahead.phase, ahead.task = Phase.CARRYING, 0
    assert relays.barring(carrier, [at((0, 4))]) is None
    assert relays.plan(carrier, at((0, 5))) is None


def test_a_relay_waits_for_a_robot_ahead_that_is_about_to_place_its_own_tile():
    relays, (carrier, ahead), at = relay_parts((0, 1), (0, 4))
    # The robot ahead stands beside the dropoff of its own tile: once it has placed it, it
    # takes the carrier's tile over, so the carrier walks on to meet it (a bucket brigade).
    ahead.phase, ahead.task = Phase.PLACING, 0
    assert relays.barring(carrier, [at((0, 4))]) is None  # it may not take a tile now
    relay = relays.plan(carrier, at((0, 5)))
    assert relay is not None and relay.to == ahead.robot


def test_a_relay_placed_hands_the_task_over_with_the_relay_tile_as_its_pickup():
    relays, (carrier, ahead), at = relay_parts((0, 3), (0, 4))
    carrier.relay = relays.plan(carrier, at((0, 5)))
    assert carrier.relay is not None and carrier.relay.spot == at((0, 3))
    relays.go(carrier, 1)
    assert carrier.phase is Phase.RELAYING and relays.count == 1
    relays.hand_over(carrier, at((1, 3)), 1)
    assert relays.book.tasks[0].pickup == at((1, 3))
    assert ahead.task == 0 and ahead.phase is Phase.COLLECTING and carrier.task is None
    assert relays.ground.has_tile(at((1, 3))) and not relays.ground.mask[at((1, 3))]


# Four tiles crawl from the left end of a one-tile-wide line to its right end; the row below
# is free, so relay tiles fit beside the line but no robot can pass another on it.
CRAWLING_LINE = """
ssssbbbbbbbbgggg
................
"""


def test_two_robots_on_a_line_hand_over_in_the_middle_and_beat_one():
    problem = make_problem(CRAWLING_LINE)
    at = problem.workspace.index
    plan = Plan(tuple(Move(at((0, i)), at((0, 12 + i))) for i in range(4)))
    one = plan_schedule(problem, plan, ExecutionSettings(robots=1))
    two = plan_schedule(problem, plan, ExecutionSettings(robots=2))
    assert two.status is ExecutionStatus.FINISHED, two.message
    assert problems_of(problem, two.schedule) == []
    # Relaying beside the robot waiting at the head made it 79 ticks, slower than one robot
    # (76): the carrier walked nearly the whole line both ways. Now the robot at the head
    # comes to meet it and they hand over in the middle (71 ticks), and the next tile is
    # picked while the last one is still carried (55).
    assert two.schedule.makespan < one.schedule.makespan == 76
    assert two.schedule.makespan <= 55
    places = actions(two.schedule, ActionKind.PLACE)
    relays = [cell for cell in (c for _, c in places) if cell[0] == 1]
    assert len(relays) == two.relays >= 3
    # After the first move (the robots start at the tail) every relay tile is put down in
    # the middle third of the line, not beside the head.
    assert all(5 <= col <= 10 for _, col in relays[1:]), relays

    # Two tiles in flight at once: a tile is picked at the tail (row 0) before the tile of
    # the move before it has landed at the head.
    def ticks_of(kind: ActionKind) -> list[int]:
        return [
            t
            for t, tick in enumerate(two.schedule.ticks)
            for a in tick
            if a.kind is kind and a.cell[0] == 0
        ]

    tail_picks, head_places = ticks_of(ActionKind.PICK), ticks_of(ActionKind.PLACE)
    assert any(tail_picks[i + 1] < head_places[i] for i in range(3)), (tail_picks, head_places)


def promised_relay():
    """A carrier on (0, 3) that has put its tile down on (1, 3) on tick 1 for the robot on
    (0, 4), which is still busy placing a tile of its own then: the tile is promised."""
    relays, (carrier, ahead), at = relay_parts((0, 3), (0, 4))
    carrier.relay = relays.plan(carrier, at((0, 5)))
    relays.go(carrier, 1)
    ahead.phase, ahead.action, ahead.busy_until = Phase.PLACING, (ActionKind.PLACE, 0), 2
    relays.hand_over(carrier, at((1, 3)), 1)
    return relays, carrier, ahead


def test_a_relay_tile_put_down_while_its_robot_still_places_is_handed_over_once_it_has():
    relays, carrier, ahead = promised_relay()
    # Meanwhile the carrier holds the task, so the tile stays in flight ...
    assert carrier.task == 0 and carrier.phase is Phase.COLLECTING and ahead.task is None
    assert not relays.keep_promise(carrier, 2)
    # ... and hands it over as soon as that robot is free (it used to carry it on itself,
    # still barred by that robot).
    ahead.phase, ahead.action = Phase.IDLE, None
    assert relays.keep_promise(carrier, 2)
    assert ahead.task == 0 and ahead.phase is Phase.COLLECTING
    assert carrier.task is None and carrier.phase is Phase.IDLE
    assert relays.promised == {}


def test_a_promised_relay_tile_stays_with_its_carrier_past_the_patience():
    relays, carrier, ahead = promised_relay()
    ahead.phase, ahead.action = Phase.IDLE, None
    assert not relays.keep_promise(carrier, 1 + relays.patience + 1)
    assert carrier.task == 0 and ahead.task is None and relays.promised == {}
