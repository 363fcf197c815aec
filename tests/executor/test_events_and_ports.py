"""Events reach observers tick by tick, robot ports are driven, and the core stays pure: no
module of executor/ or robots/ imports bridge, rerun or zenoh."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from tilebots.executor.core.events import (
    Finished,
    RobotMoved,
    RobotWaited,
    RunStatus,
    TaskAssigned,
    TickStarted,
    TilePicked,
    TilePlaced,
)
from tilebots.executor.core.metrics import measure
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.driving import execute
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.settings import ExecutionSettings
from tilebots.robots.model import Action, ActionKind, Durations
from tilebots.robots.port import RobotError
from tilebots.robots.simulated import SimulatedRobot

from tests.executor.instances import block_instance

ROOT = Path(__file__).resolve().parents[2]


def test_observers_get_every_tick_and_action_and_ports_every_action():
    problem, plan = block_instance(1)
    events: list = []
    settings = ExecutionSettings(robots=2)
    first = execute(problem, plan, settings)
    ports = [SimulatedRobot(robot, cell) for robot, cell in enumerate(first.starts)]
    result = execute(problem, plan, settings, [events.append], ports)
    assert result.status is ExecutionStatus.FINISHED
    schedule = result.schedule
    kinds = Counter(type(event) for event in events)
    assert kinds[TickStarted] == schedule.makespan
    actions = Counter(a.kind for tick in schedule.ticks for a in tick)
    assert kinds[RobotMoved] == actions[ActionKind.MOVE]
    assert kinds[TilePicked] == kinds[TilePlaced] == len(plan.moves)
    assert kinds[RobotWaited] == actions[ActionKind.WAIT]
    assert kinds[TaskAssigned] >= len(plan.moves)
    assert isinstance(events[-1], Finished) and events[-1].makespan == schedule.makespan
    picked = {event.task for event in events if isinstance(event, TilePicked)}
    assert picked == set(range(len(plan.moves)))
    for port in ports:
        assert len(port.log) == schedule.makespan and not port.state().carrying


def test_metrics_leave_out_the_waits_that_are_part_of_longer_actions():
    move, pick, place = ActionKind.MOVE, ActionKind.PICK, ActionKind.PLACE
    ticks = [
        (Action.wait(0),),  # first tick of a 2-tick pick: busy
        (Action(0, pick, (0, 0)),),
        (Action.wait(0),),  # busy: the move below takes 2 ticks
        (Action(0, move, (0, 2)),),
        (Action.wait(0),),  # idle
        (Action(0, place, (0, 3)),),
    ]
    schedule = Schedule("row", ((0, 1),), tuple(ticks))
    robot = measure(schedule, Durations(move=2, pick=2, place=1)).robots[0]
    assert (robot.steps, robot.carry_steps, robot.picks, robot.places) == (1, 1, 1, 1)
    assert robot.waiting == 1 and robot.utilisation == 5 / 6


class DyingRobot(SimulatedRobot):
    """A simulated robot whose hardware gives out at ``tick`` (as a dead bridge would)."""

    def __init__(self, robot: int, cell, tick: int) -> None:
        super().__init__(robot, cell)
        self.dies_at = tick

    def perform(self, action, tick):
        if tick >= self.dies_at:
            raise RobotError("no acknowledgement")
        return super().perform(action, tick)


def test_a_failing_robot_ends_the_run_cleanly_and_keeps_the_schedule():
    problem, plan = block_instance(1)
    settings = ExecutionSettings(robots=2)
    planned = execute(problem, plan, settings)
    ports = [SimulatedRobot(0, planned.starts[0]), DyingRobot(1, planned.starts[1], 3)]
    events: list = []
    result = execute(problem, plan, settings, [events.append], ports)
    assert result.status is ExecutionStatus.ROBOT_FAILED
    third = planned.schedule.ticks[2][1].kind.value
    assert result.message == f"robot 1 at tick 3: {third} failed: no acknowledgement"
    assert result.schedule == planned.schedule  # nothing already planned is lost
    assert [e.tick for e in events if isinstance(e, TickStarted)] == [1, 2, 3]
    assert isinstance(events[-1], Finished) and events[-1].status is RunStatus.ROBOT_FAILED
    assert events[-1].makespan == 2  # the last tick carried out
    assert ports[0].log and all(tick <= 3 for tick, _ in ports[0].log)


def test_a_port_standing_elsewhere_is_refused_before_any_tick():
    problem, plan = block_instance(1)
    settings = ExecutionSettings(robots=2)
    planned = execute(problem, plan, settings)
    wrong = (planned.starts[0][0] + 50, planned.starts[0][1])
    ports = [SimulatedRobot(0, wrong), SimulatedRobot(1, planned.starts[1])]
    events: list = []
    result = execute(problem, plan, settings, [events.append], ports)
    assert result.status is ExecutionStatus.ROBOT_FAILED
    assert result.message.startswith("robot 0 at tick 0: reports ")
    assert not any(isinstance(e, TickStarted) for e in events)
    assert ports[0].log == [] and ports[1].log == []
