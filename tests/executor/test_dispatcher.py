"""The dispatcher on tiny hand-made schedules and on the simulated fleet: times worked out by
hand in both modes, the events it tells, a lost robot, a resumed run, and refused
acknowledgements (one line each)."""

from __future__ import annotations

import pytest
from tilebots.executor.check.instants import check_action_log
from tilebots.executor.core.events import (
    ActionDone,
    ActionSent,
    DependencyWaited,
    Finished,
    RobotMoved,
    RunStatus,
    TilePicked,
)
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.actionlog import ActionLog
from tilebots.executor.dispatch.delays import Delays, parse_delays
from tilebots.executor.dispatch.dispatcher import (
    DispatchMode,
    DispatchSettings,
    DispatchStatus,
    dispatch,
)
from tilebots.executor.dispatch.graph import build_graph
from tilebots.executor.dispatch.simulation import SimulatedFleet
from tilebots.robots.model import Action, ActionKind, RobotState
from tilebots.robots.port import Completion

ADG = DispatchSettings(mode=DispatchMode.ADG)
LOCKSTEP = DispatchSettings(mode=DispatchMode.LOCKSTEP)


def move(robot: int, row: int, col: int) -> Action:
    return Action(robot, ActionKind.MOVE, (row, col))


# A row of five tiles: robot 0 walks from (0,0) to (0,3), which robot 1 leaves on tick 1.
ROW = Schedule(
    "row",
    ((0, 0), (0, 3)),
    (
        (move(0, 0, 1), move(1, 0, 4)),
        (move(0, 0, 2), Action.wait(1)),
        (move(0, 0, 3), Action.wait(1)),
    ),
)


def run(schedule, spec="none", settings=ADG, seed=0, **fleet_options):
    graph = build_graph(schedule)
    delays = Delays(parse_delays(spec), seed, schedule.robots)
    fleet = SimulatedFleet(schedule.starts, delays.seconds, **fleet_options)
    events: list = []
    return dispatch(graph, fleet, [events.append], settings), events, fleet


@pytest.mark.parametrize("settings", [ADG, LOCKSTEP])
def test_with_no_delays_both_modes_take_the_makespan(settings):
    result, events, fleet = run(ROW, settings=settings)
    assert result.status is DispatchStatus.FINISHED and result.seconds == 3.0
    assert [s.state().cell for s in fleet.robots] == [(0, 3), (0, 4)]
    assert events[-1] == Finished(3, RunStatus.FINISHED, "the goal configuration is reached")


def test_a_slow_robot_holds_only_who_waits_for_it_under_adg_and_everyone_in_lockstep():
    # Robot 1's exit takes 3 s. ADG: robot 0 is on (0,2) at 2 s, enters (0,3) once robot 1 is
    # off it (3 s): done at 4 s. Lockstep: tick 1 ends at 3 s, tick 2 at 4 s, tick 3 at 5 s.
    adg, events, _ = run(ROW, "slow:1:3")
    lockstep, _, _ = run(ROW, "slow:1:3", LOCKSTEP)
    assert (adg.seconds, lockstep.seconds) == (4.0, 5.0)
    waited = [e for e in events if isinstance(e, DependencyWaited)]
    assert waited == [DependencyWaited(3, 0, 2, 1, 0, "cell", 1.0)]  # queued behind its step 1
    assert adg.waits == 1


def test_every_order_is_sent_then_done_with_one_counter_and_its_world_event_after():
    result, events, _ = run(ROW, "slow:1:3")
    told = [e for e in events if isinstance(e, ActionSent | ActionDone | RobotMoved)]
    sent = {(e.robot, e.sequence): e for e in told if isinstance(e, ActionSent)}
    done = [e for e in told if isinstance(e, ActionDone)]
    numbers = [e.number for e in told if isinstance(e, ActionSent | ActionDone)]
    assert numbers == list(range(1, 2 * len(sent) + 1))
    assert len(done) == 4 == result.sent
    for event in done:
        origin = sent[(event.robot, event.sequence)]
        assert (event.sent, event.sent_at) == (origin.number, origin.at)
        assert event.sent < event.number and event.sent_at <= event.done_at
        after = told[told.index(event) + 1]
        assert isinstance(after, RobotMoved) and (after.robot, after.target) == (
            event.robot,
            event.cell,
        )
    last = done[-1]
    assert (last.robot, last.sequence, last.done_at, last.planned_at, last.lag) == (
        0, 2, 4.0, 3.0, 1.0)  # fmt: skip


def test_a_robot_holds_at_most_queue_orders_not_done():
    for queue in (1, 2, 3):
        _, events, _ = run(ROW, "slow:0:2", DispatchSettings(queue=queue))
        holding, most = 0, 0
        for event in events:
            if isinstance(event, ActionSent) and event.robot == 0:
                holding += 1
                most = max(most, holding)
            elif isinstance(event, ActionDone) and event.robot == 0:
                holding -= 1
        assert most == queue


def test_a_lost_robot_stops_the_sending_and_the_survivors_finish_what_they_hold():
    # Robot 1 never finishes leaving (0,3): robot 0 walks to (0,2), and its step onto (0,3)
    # is never sent.
    result, events, fleet = run(ROW, lose_on={1: 0})
    graph = build_graph(ROW)
    assert result.status is DispatchStatus.ROBOT_LOST and result.lost == 1
    assert result.done == frozenset(graph.of_robot[0][:2])
    assert "robot 1: lost" in result.message and "next move to [0, 4]" in result.message
    assert fleet.robots[0].state().cell == (0, 2)
    assert not [e for e in events if isinstance(e, Finished)]  # the caller tells the end


def test_a_robot_lost_with_nothing_left_is_let_go_and_the_run_finishes():
    result, _, _ = run(ROW, lose_at={1: 2.5})
    assert result.status is DispatchStatus.FINISHED and result.idle_lost == (1,)
    assert result.lost is None and result.seconds == 3.0


def test_a_resumed_dispatch_sends_only_the_steps_not_done():
    graph = build_graph(ROW)
    done = frozenset({graph.of_robot[0][0], graph.of_robot[1][0]})
    fleet = SimulatedFleet(((0, 1), (0, 4)))
    events: list = []
    result = dispatch(graph, fleet, [events.append], ADG, done)
    assert result.finished and result.done == frozenset(range(len(graph)))
    assert [(e.robot, e.sequence) for e in events if isinstance(e, ActionSent)] == [(0, 1), (0, 2)]
    with pytest.raises(ValueError, match="robot 0's done steps are not its first steps"):
        dispatch(graph, fleet, (), ADG, frozenset({graph.of_robot[0][1]}))


class Garbage:
    """A fleet that acknowledges whatever it is told to, on a clock that never moves."""

    def __init__(self, answers):
        self.answers = list(answers)

    def states(self):
        return [RobotState(0, (0, 0)), RobotState(1, (0, 3))]

    def now(self):
        return 0.0

    def send(self, orders):
        pass

    def wait(self, timeout=None):
        return self.answers.pop(0) if self.answers else []


FAILED = "motor stalled"


@pytest.mark.parametrize(
    ("answer", "says"),
    [
        (Completion(5, 0, RobotState(5, (0, 1)), 1.0), "robot 5, which the run does not have"),
        (Completion(0, 3, RobotState(0, (0, 1)), 1.0), "step 3, the step awaited is 0"),
        (
            Completion(0, 0, RobotState(0, (1, 1)), 1.0),
            "robot 0: reports [1, 1] empty after step 0 (move), expected [0, 1] empty",
        ),
        (
            Completion(0, 0, RobotState(0, (0, 0)), 1.0, FAILED),
            "robot 0: step 0 (move to [0, 1]) failed: motor stalled",
        ),
    ],
)
def test_a_garbage_acknowledgement_fails_the_run_in_one_line(answer, says):
    events: list = []
    result = dispatch(build_graph(ROW), Garbage([[answer]]), [events.append], ADG)
    assert result.status is DispatchStatus.ROBOT_FAILED and says in result.message
    assert "\n" not in result.message
    assert events[-1] == Finished(0, RunStatus.ROBOT_FAILED, result.message)


def test_no_acknowledgement_in_time_fails_the_run_naming_the_robot():
    result = dispatch(build_graph(ROW), Garbage([]), (), DispatchSettings(timeout=2.0))
    assert result.status is DispatchStatus.ROBOT_FAILED
    assert result.message == "robot 0: no acknowledgement within 2 s"


def test_a_stop_from_outside_lets_the_orders_in_flight_finish():
    graph = build_graph(ROW)
    fleet = SimulatedFleet(ROW.starts)
    asked: list[int] = []

    def stop():
        asked.append(1)
        return KeyboardInterrupt() if len(asked) == 1 else None

    events: list = []
    result = dispatch(graph, fleet, [events.append], ADG, stop=stop)
    assert result.status is DispatchStatus.INTERRUPTED
    # Queue 2: both robots' first steps and robot 0's second were out; all of them finish.
    assert result.done == frozenset({graph.of_robot[0][0], graph.of_robot[0][1],
                                     graph.of_robot[1][0]})  # fmt: skip
    assert events[-1].status is RunStatus.INTERRUPTED


def test_tile_events_name_the_task_and_a_pick_after_the_robot_on_it_left():
    # Robot 1 steps off (0,2); robot 0 picks it and puts it on (1,1).
    schedule = Schedule(
        "bend",
        ((0, 1), (0, 2)),
        (
            (Action.wait(0), move(1, 0, 3)),
            (Action(0, ActionKind.PICK, (0, 2)), Action.wait(1)),
            (Action(0, ActionKind.PLACE, (1, 1)), Action.wait(1)),
        ),
    )
    result, events, fleet = run(schedule, "slow:1:4")
    assert result.finished and result.seconds == 6.0  # the pick waits for the exit (4 s)
    picked = [e for e in events if isinstance(e, TilePicked)]
    assert picked == [TilePicked(2, 0, (0, 2), None, False)]
    assert fleet.robots[0].state() == RobotState(0, (0, 1), False)


# A cross: robot 0 walks (0,0) -> (1,0) -> (1,1) -> (1,2); robot 1 then crosses (1,1) from
# (0,1) down to (2,1).
CROSS = Schedule(
    "cross",
    ((0, 0), (0, 1)),
    (
        (move(0, 1, 0), Action.wait(1)),
        (move(0, 1, 1), Action.wait(1)),
        (move(0, 1, 2), Action.wait(1)),
        (Action.wait(0), move(1, 1, 1)),
        (Action.wait(0), move(1, 2, 1)),
    ),
)
CROSS_TILES = [(0, 0), (0, 1), (1, 0), (1, 1), (1, 2), (2, 1)]


def test_with_reordering_a_ready_robot_crosses_before_a_late_one():
    # Robot 0 takes 10 s an action. Plain ADG: robot 1 waits for robot 0 to leave (1,1) at
    # 30 s and is done at 32 s. Reordering: robot 1 crosses first (done at 2 s), robot 0 steps
    # onto (1,1) after it has left: done at 30 s.
    plain, _, _ = run(CROSS, "slow:0:10", DispatchSettings(queue=1))
    log = ActionLog()
    delays = Delays(parse_delays("slow:0:10"), 0, 2)
    fleet = SimulatedFleet(CROSS.starts, delays.seconds)
    switched = dispatch(build_graph(CROSS), fleet, [log], DispatchSettings(queue=1, reorder=True))
    assert (plain.seconds, plain.switches) == (32.0, 0)
    assert (switched.seconds, switched.switches) == (30.0, 1)
    assert check_action_log(log.text(), CROSS.starts, CROSS_TILES) == []
    order = [(a.robot, a.sequence) for a in sorted(log.actions, key=lambda a: a.done)]
    assert order == [(1, 0), (1, 1), (0, 0), (0, 1), (0, 2)]
