"""The independent action-log checker (timeline_checker.py) on hand-made logs, good and broken,
on the logs of schedules carried out in perfect lockstep, and on the dispatcher's own logs under
seeded delays: it accepts every good one and rejects every broken one with the rule, the event,
its time and the robot."""

from __future__ import annotations

import json

import pytest
from tilebots.executor.dispatch.actionlog import ActionLog
from tilebots.executor.dispatch.delays import Delays, parse_delays
from tilebots.executor.dispatch.dispatcher import DispatchMode, DispatchSettings, dispatch
from tilebots.executor.dispatch.graph import build_graph
from tilebots.executor.dispatch.simulation import SimulatedFleet
from tilebots.executor.planning import plan_schedule
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.settings import ExecutionSettings
from tilebots.robots.model import Durations

from tests.executor.checker import check_schedule, problems_of
from tests.executor.instances import FAMILIES
from tests.executor.timeline_checker import (
    LogWorld,
    check_log,
    check_text,
    following_moves,
    lockstep_log,
    planned_steps,
    world_of_problem,
    world_of_schedule,
)

# The board of the hand-made logs (x: obstacle):
#   row 0:  T T T T .
#   row 1:  T T . . .
#   row 2:  . x . . .
TILES = frozenset({(0, 0), (0, 1), (0, 2), (0, 3), (1, 0), (1, 1)})


def world(*starts, goal=TILES) -> LogWorld:
    return LogWorld(3, 5, frozenset({(2, 1)}), TILES, goal and frozenset(goal), tuple(starts))


def act(robot, action, cell, sent, done, sent_at=None, done_at=None) -> dict:
    """One line; times default to the event numbers (in seconds)."""
    return {
        "robot": robot,
        "action": action,
        "cell": list(cell),
        "sent": sent,
        "done": done,
        "sent_at": float(sent if sent_at is None else sent_at),
        "done_at": float(done if done_at is None else done_at),
    }


# Robot 1 steps aside, picks the end tile and sets it on (1,2) while robot 0 walks two cells,
# its second move queued before the first is done.
GOOD = [
    act(1, "move", (0, 2), 1, 4, 0.0, 1.0),
    act(0, "move", (1, 1), 2, 6, 0.0, 1.5),
    act(0, "move", (0, 1), 3, 9, 0.2, 2.5),
    act(1, "pick", (0, 3), 5, 7, 1.0, 2.0),
    act(1, "place", (1, 2), 8, 10, 2.0, 3.0),
]
GOOD_GOAL = (TILES - {(0, 3)}) | {(1, 2)}


def test_a_good_log_passes_with_its_queue_and_its_plan():
    assert check_log(GOOD, world((1, 0), (0, 3), goal=GOOD_GOAL)) == []
    planned = [[("move", (1, 1)), ("move", (0, 1))], [("move", (0, 2)), ("pick", (0, 3)),
               ("place", (1, 2))]]  # fmt: skip
    assert check_log(GOOD, world((1, 0), (0, 3), goal=GOOD_GOAL), planned) == []
    text = "\n".join(json.dumps(line) for line in GOOD) + "\n"
    assert check_text(text, world((1, 0), (0, 3), goal=GOOD_GOAL)) == []


GOOD_TIMINGS = {
    # Robot 0 enters (0,1) only once robot 1's move off it is done.
    "entry after the exit is done": (
        world((0, 0), (0, 1)),
        [act(1, "move", (0, 2), 1, 2), act(0, "move", (0, 1), 3, 4)],
        TILES,
    ),
    # The queued move starts when the one before it is done, after robot 1 left (0,1).
    "a queued entry starts at its robot's previous done": (
        world((1, 0), (0, 1)),
        [act(0, "move", (0, 0), 1, 5), act(0, "move", (0, 1), 2, 6), act(1, "move", (0, 2), 3, 4)],
        TILES,
    ),
    "a step onto a tile once it is placed": (
        world((0, 2), (1, 1)),
        [act(0, "pick", (0, 3), 1, 2), act(0, "place", (1, 2), 3, 5), act(1, "move", (1, 2), 6, 7)],
        (TILES - {(0, 3)}) | {(1, 2)},
    ),
    # (0,1) holds (0,2) to the rest until the tile on (1,2) is down.
    "a pick once the place that holds the rest together is done": (
        world((0, 0), (0, 2)),
        [
            act(1, "pick", (0, 3), 1, 2),
            act(1, "place", (1, 2), 3, 4),
            act(0, "pick", (0, 1), 5, 6),
            act(0, "place", (0, 1), 7, 8),
        ],
        (TILES - {(0, 3)}) | {(1, 2)},
    ),
}


@pytest.mark.parametrize("name", GOOD_TIMINGS)
def test_good_timings_pass(name):
    board, lines, goal = GOOD_TIMINGS[name]
    board = LogWorld(board.height, board.width, board.obstacles, board.tiles, frozenset(goal),
                     board.starts)  # fmt: skip
    assert [str(v) for v in check_log(lines, board)] == []


# name: (world, lines, rule, robot, event number of the first violation)
BROKEN = {
    "enters a cell a robot stands on": (
        world((0, 0), (0, 1)),
        [act(0, "move", (0, 1), 1, 2)],
        "cell held",
        0,
        1,
    ),
    "a following move: enters while the other is still leaving": (
        world((0, 0), (0, 1)),
        [act(1, "move", (0, 2), 1, 3), act(0, "move", (0, 1), 2, 4)],
        "cell held",
        0,
        2,
    ),
    "two robots enter one cell": (
        world((0, 0), (0, 2)),
        [act(0, "move", (0, 1), 1, 3), act(1, "move", (0, 1), 2, 4)],
        "cell held",
        1,
        2,
    ),
    "two robots swap cells": (
        world((0, 0), (0, 1)),
        [act(0, "move", (0, 1), 1, 3), act(1, "move", (0, 0), 2, 4)],
        "cell held",
        0,
        1,
    ),
    "a queued entry that starts while the other is still leaving": (
        world((1, 0), (0, 1)),
        [act(0, "move", (0, 0), 1, 4), act(0, "move", (0, 1), 2, 6), act(1, "move", (0, 2), 3, 5)],
        "cell held",
        0,
        4,
    ),
    "a step off the tiles": (
        world((0, 2), (0, 0)),
        [act(0, "move", (1, 2), 1, 2)],
        "resting tile",
        0,
        1,
    ),
    "a step onto a tile being picked": (
        world((1, 0), (0, 1)),
        [act(1, "pick", (1, 1), 1, 3), act(0, "move", (1, 1), 2, 4)],
        "resting tile",
        0,
        2,
    ),
    "a step onto a tile being placed": (
        world((1, 1), (0, 2)),
        [act(1, "pick", (0, 3), 1, 2), act(1, "place", (1, 2), 3, 5), act(0, "move", (1, 2), 4, 6)],
        "resting tile",
        0,
        4,
    ),
    "a pick under a robot standing there": (
        world((0, 2), (0, 3)),
        [act(0, "pick", (0, 3), 1, 2)],
        "pick under a robot",
        0,
        1,
    ),
    "a pick of a tile a robot is leaving": (
        world((0, 1), (1, 1)),
        [act(1, "move", (1, 0), 1, 3), act(0, "pick", (1, 1), 2, 4)],
        "pick under a robot",
        0,
        2,
    ),
    "a pick of a tile a robot is moving onto": (
        world((0, 1), (1, 0)),
        [act(1, "move", (1, 1), 1, 3), act(0, "pick", (1, 1), 2, 4)],
        "pick under a robot",
        0,
        2,
    ),
    "a pick while carrying": (
        world((0, 2), (1, 0)),
        [act(0, "pick", (0, 3), 1, 2), act(0, "pick", (0, 1), 3, 4)],
        "pick",
        0,
        3,
    ),
    "a pick of an empty cell": (
        world((0, 2), (1, 0)),
        [act(0, "pick", (1, 2), 1, 2)],
        "pick",
        0,
        1,
    ),
    "two picks of one tile": (
        world((0, 1), (1, 0)),
        [act(0, "pick", (1, 1), 1, 3), act(1, "pick", (1, 1), 2, 4)],
        "pick",
        1,
        2,
    ),
    "a place carrying nothing": (
        world((0, 2), (1, 0)),
        [act(0, "place", (1, 2), 1, 2)],
        "place",
        0,
        1,
    ),
    "a place on a tile": (
        world((0, 2), (1, 0)),
        [act(0, "pick", (0, 3), 1, 2), act(0, "place", (0, 1), 3, 4)],
        "place",
        0,
        3,
    ),
    "a place on an obstacle": (
        world((1, 1), (0, 3)),
        [act(0, "pick", (1, 0), 1, 2), act(0, "place", (2, 1), 3, 4)],
        "place",
        0,
        3,
    ),
    "a place outside the map": (
        world((0, 0), (0, 3)),
        [act(0, "pick", (1, 0), 1, 2), act(0, "place", (0, -1), 3, 4)],
        "place",
        0,
        3,
    ),
    "two places on one cell": (
        world((0, 2), (1, 1)),
        [
            act(0, "pick", (0, 3), 1, 2),
            act(1, "pick", (1, 0), 3, 4),
            act(0, "place", (1, 2), 5, 7),
            act(1, "place", (1, 2), 6, 8),
        ],
        "place",
        1,
        6,
    ),
    "a pick that cuts the structure": (
        world((0, 1), (1, 0)),
        [act(0, "pick", (0, 2), 1, 2)],
        "connected",
        0,
        1,
    ),
    "a pick while the place that would hold the rest together is under way": (
        world((0, 0), (0, 2)),
        [act(1, "pick", (0, 3), 1, 2), act(1, "place", (1, 2), 3, 5), act(0, "pick", (0, 1), 4, 6)],
        "connected",
        0,
        4,
    ),
    "an action on a cell not next to the robot": (
        world((0, 0), (1, 1)),
        [act(0, "move", (0, 2), 1, 2)],
        "adjacent",
        0,
        1,
    ),
    "a robot done with its actions in another order than sent": (
        world((1, 0), (0, 3)),
        [act(0, "move", (1, 1), 1, 4), act(0, "move", (0, 1), 2, 3)],
        "order",
        0,
        3,
    ),
    "done before sent": (
        world((0, 0), (1, 1)),
        [act(0, "move", (0, 1), 2, 1, 1.0, 1.0)],
        "numbers",
        0,
        1,
    ),
    "an event number twice": (
        world((0, 0), (1, 1)),
        [act(0, "move", (0, 1), 1, 2), act(1, "move", (1, 0), 2, 3)],
        "numbers",
        1,
        2,
    ),
    "a clock that runs backwards along the numbers": (
        world((0, 0), (1, 1)),
        [act(0, "move", (0, 1), 1, 3, 0.0, 2.0), act(1, "move", (1, 0), 2, 4, 2.5, 3.0)],
        "clock",
        0,
        3,
    ),
    "done before sent in seconds": (
        world((0, 0), (1, 1)),
        [act(0, "move", (0, 1), 1, 2, 2.0, 1.0)],
        "clock",
        0,
        2,
    ),
    "not the goal at the end": (
        world((0, 2), (1, 0)),
        [act(0, "pick", (0, 3), 1, 2), act(0, "place", (1, 2), 3, 4)],
        "goal",
        None,
        None,
    ),
    "still carrying at the end": (
        world((0, 2), (1, 0), goal=TILES - {(0, 3)}),
        [act(0, "pick", (0, 3), 1, 2)],
        "goal",
        0,
        None,
    ),
    "a start off the tiles": (world((1, 2), (1, 0)), [], "start", 0, None),
    "two robots on one start": (world((1, 0), (1, 0)), [], "start", 1, None),
}


@pytest.mark.parametrize("name", BROKEN)
def test_every_broken_log_is_rejected_naming_the_rule_the_event_and_the_robot(name):
    board, lines, rule, robot, number = BROKEN[name]
    problems = check_log(lines, board)
    assert problems, name
    first = problems[0]
    assert (first.rule, first.robot, first.number) == (rule, robot, number), str(first)
    text = str(first)
    assert text.startswith(f"{rule}: ")
    if number is not None:
        assert f"event {number} at " in text and f"robot {robot}: " in text


def test_a_run_that_stopped_short_is_checked_without_its_goal():
    board = world((0, 2), (1, 0), goal=None)
    assert check_log([act(0, "pick", (0, 3), 1, 2)], board) == []
    problems = check_log([act(0, "pick", (0, 3), 1, 2), act(0, "place", (0, 1), 3, 4)], board)
    assert problems[0].rule == "place"


def test_a_log_that_is_not_the_schedule_is_rejected():
    planned = [[("move", (1, 1)), ("move", (0, 1))], [("move", (0, 2)), ("pick", (0, 3))]]
    problems = check_log(GOOD, world((1, 0), (0, 3), goal=GOOD_GOAL), planned)
    assert [(p.rule, p.robot) for p in problems] == [("schedule", 1)]
    assert "action 2 differs" in problems[0].text


@pytest.mark.parametrize(
    ("line", "says"),
    [
        ("{not json", "not JSON"),
        ("[1, 2]", "not a JSON object"),
        (
            json.dumps({k: v for k, v in act(0, "move", (0, 1), 1, 2).items() if k != "done_at"}),
            "no 'done_at'",
        ),
        (json.dumps(act(0, "jump", (0, 1), 1, 2)), "action: expected move, pick or place"),
        (json.dumps(act(2, "move", (0, 1), 1, 2)), "robot: expected 0 to 1"),
        (json.dumps(act(True, "move", (0, 1), 1, 2)), "robot: expected 0 to 1"),
        (json.dumps({**act(0, "move", (0, 1), 1, 2), "cell": [0]}), "cell: expected [row, col]"),
        (json.dumps({**act(0, "move", (0, 1), 1, 2), "sent": 1.5}), "sent: expected an event"),
        (json.dumps({**act(0, "move", (0, 1), 1, 2), "done_at": -1}), "done_at: expected seconds"),
        (json.dumps({**act(0, "move", (0, 1), 1, 2), "sent_at": "0"}), "sent_at: expected seconds"),
    ],
)
def test_a_line_that_does_not_parse_is_named_by_its_number(line, says):
    good = json.dumps(act(1, "move", (1, 0), 3, 4))
    problems = check_text(good + "\n" + line + "\n", world((0, 0), (1, 1)))
    assert [p.rule for p in problems] == ["format"]
    assert problems[0].text.startswith("line 2: ") and says in problems[0].text


# -- logs of schedules in lockstep ---------------------------------------------------------------


def test_a_lockstep_log_passes_exactly_when_the_schedule_has_no_following_move():
    # Lockstep is safe only where no robot enters a cell in the tick another leaves it: the
    # checker must accept every other checked schedule and refuse those.
    seen = {True: 0, False: 0}
    for family in sorted(FAMILIES):
        for seed in range(6):
            problem, plan = FAMILIES[family](seed, moves=6)
            for robots in (2, 3):
                result = plan_schedule(problem, plan, ExecutionSettings(robots=robots))
                if result.status is not ExecutionStatus.FINISHED:
                    continue  # blocked or too many robots: no schedule to carry out
                assert problems_of(problem, result.schedule) == []
                document = json.loads(result.schedule.dumps())
                board = world_of_problem(problem, document)
                problems = check_log(lockstep_log(document), board, planned_steps(document))
                following = following_moves(document) > 0
                seen[following] += 1
                case = (family, seed, robots, [str(p) for p in problems[:1]])
                if following:
                    assert problems and problems[0].rule == "cell held", case
                else:
                    assert problems == [], case
    # Measured: 28 schedules with following moves, 14 without (34 and 8 before the handover
    # stage put off the following moves that cost no tick).
    assert seen[True] >= 20 and seen[False] >= 5, seen


def test_the_lockstep_log_of_a_following_move_fails_and_its_serialised_log_passes():
    # A checked schedule: robot 1 steps on along the row in the tick robot 0 enters its cell.
    document = {
        "format": "tilebots-schedule/1", "map": "row", "makespan": 1,
        "robots": [{"id": 0, "start": [0, 0]}, {"id": 1, "start": [0, 1]}],
        "ticks": [[{"robot": 0, "action": "move", "cell": [0, 1]},
                   {"robot": 1, "action": "move", "cell": [0, 2]}]],
    }  # fmt: skip
    tiles = [(0, 0), (0, 1), (0, 2)]
    assert check_schedule(document, 1, 3, [], tiles, tiles) == []
    board = world_of_schedule(document, 1, 3, [], tiles, tiles)
    log = lockstep_log(document)
    problems = check_log(log, board)
    assert [(p.rule, p.robot) for p in problems] == [("cell held", 0)]
    assert "robot 1 holds [0, 1]" in str(problems[0])
    # The exit done before the entry is sent: safe at any pace.
    serial = [act(1, "move", (0, 2), 1, 2), act(0, "move", (0, 1), 3, 4)]
    assert check_log(serial, board) == []


def test_a_move_of_two_ticks_into_a_cell_still_being_left_fails_in_lockstep():
    # With moves of 2 ticks the schedule lets robot 0 start into (0,1) on the tick robot 1's
    # move off it ends (the tick rules look at the tick an action takes effect only), so robot
    # 0 enters a cell robot 1 still holds: not safe off perfect lockstep either.
    document = {
        "format": "tilebots-schedule/1", "map": "row", "makespan": 3,
        "robots": [{"id": 0, "start": [0, 0]}, {"id": 1, "start": [0, 1]}],
        "ticks": [[{"robot": 0, "action": "wait"}, {"robot": 1, "action": "wait"}],
                  [{"robot": 0, "action": "wait"}, {"robot": 1, "action": "move", "cell": [0, 2]}],
                  [{"robot": 0, "action": "move", "cell": [0, 1]}, {"robot": 1, "action": "wait"}]],
    }  # fmt: skip
    tiles = [(0, 0), (0, 1), (0, 2)]
    assert check_schedule(document, 1, 3, [], tiles, tiles) == []
    board = world_of_schedule(document, 1, 3, [], tiles, tiles)
    assert check_log(lockstep_log(document, (1, 1, 1)), board) == []
    problems = check_log(lockstep_log(document, (2, 1, 1)), board)
    assert [(p.rule, p.robot, p.at) for p in problems] == [("cell held", 0, 1.0)]


# -- logs of the dispatcher ------------------------------------------------------------------------


def test_every_log_of_the_dispatcher_passes_in_both_modes_with_following_moves_too():
    # The dispatcher's own logs (the --action-log text) on seeded delays, both modes on the
    # same draws, moves of 2 ticks too: every rule kept at every instant. Lockstep holds a
    # step of the tick back while a step it waits for is under way (a following move, or an
    # entry begun while a longer exit runs), as physical robots need; perfect lockstep would
    # break "cell held" there (the lockstep logs of test_a_lockstep_log_passes_exactly_...).
    seen: dict[tuple, int] = {}
    for durations in ((1, 1, 1), (2, 1, 1)):
        for family in sorted(FAMILIES):
            for seed in range(3):
                problem, plan = FAMILIES[family](seed, moves=6)
                settings = ExecutionSettings(robots=2 + seed % 2, durations=Durations(*durations))
                result = plan_schedule(problem, plan, settings)
                if result.status is not ExecutionStatus.FINISHED:
                    continue
                schedule = result.schedule
                assert problems_of(problem, schedule) == []
                document = json.loads(schedule.dumps())
                board = world_of_problem(problem, document)
                graph = build_graph(schedule, Durations(*durations))
                spec = ("lognormal:0.5", "stops:2", "slow:0:2")[seed]
                delays = Delays(parse_delays(spec), seed, schedule.robots)
                for mode in DispatchMode:
                    log = ActionLog()
                    fleet = SimulatedFleet(schedule.starts, delays.seconds)
                    outcome = dispatch(graph, fleet, [log], DispatchSettings(mode=mode))
                    assert outcome.finished, outcome.message
                    problems = check_text(log.text(), board, planned_steps(document))
                    case = (family, seed, durations, mode.value, [str(p) for p in problems[:1]])
                    following = following_moves(document) > 0
                    assert problems == [], case
                    key = (durations, mode.value, following, bool(problems))
                    seen[key] = seen.get(key, 0) + 1
    for mode in ("adg", "lockstep"):
        assert seen[((1, 1, 1), mode, False, False)] and seen[((1, 1, 1), mode, True, False)]
        assert seen.get(((2, 1, 1), mode, True, False)), seen
