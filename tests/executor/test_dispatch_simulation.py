"""The simulated fleet at its own pace: orders carried out back to back on a virtual clock,
the robot's own rules, and a lost robot told once."""

from __future__ import annotations

import pytest
from tilebots.executor.dispatch.simulation import SimulatedFleet
from tilebots.robots.model import Action, ActionKind, RobotState
from tilebots.robots.port import Order, RobotError


def order(robot, sequence, kind, cell, ticks=1):
    return Order(robot, sequence, Action(robot, kind, cell), ticks)


def test_orders_run_back_to_back_and_the_clock_jumps_to_each_completion():
    fleet = SimulatedFleet(((0, 0), (5, 5)), lambda robot, sequence, ticks: 2.0 * ticks + robot)
    fleet.send([order(0, 0, ActionKind.MOVE, (0, 1)), order(0, 1, ActionKind.MOVE, (0, 2), 2)])
    fleet.send([order(1, 0, ActionKind.PICK, (5, 6))])
    first = fleet.wait()
    assert [(c.robot, c.sequence, c.at) for c in first] == [(0, 0, 2.0)]
    assert fleet.now() == 2.0
    carrying = RobotState(1, (5, 5), True)
    assert [(c.robot, c.at, c.state) for c in fleet.wait()] == [(1, 3.0, carrying)]
    assert fleet.wait(timeout=1.0) == [] and fleet.now() == 4.0  # robot 0 is busy till 6 s
    assert [(c.robot, c.sequence, c.at) for c in fleet.wait()] == [(0, 1, 6.0)]
    assert fleet.states()[0].cell == (0, 2)
    assert fleet.wait() == []  # nothing in flight


def test_an_order_against_the_robots_own_rules_comes_back_failed():
    fleet = SimulatedFleet(((0, 0),))
    fleet.send([order(0, 0, ActionKind.PLACE, (0, 1))])
    (completion,) = fleet.wait()
    assert not completion.ok and "place with no tile" in completion.error


def test_a_lost_robot_is_told_once_and_its_orders_never_done():
    fleet = SimulatedFleet(((0, 0), (3, 3)), lose_on={0: 1})
    fleet.send([order(0, 0, ActionKind.MOVE, (0, 1)), order(0, 1, ActionKind.MOVE, (0, 2))])
    fleet.send([order(1, 0, ActionKind.MOVE, (3, 4)), order(1, 1, ActionKind.MOVE, (3, 5))])
    assert {(c.robot, c.sequence) for c in fleet.wait()} == {(0, 0), (1, 0)}
    with pytest.raises(RobotError) as lost:
        fleet.wait()
    assert lost.value.robot == 0
    assert [(c.robot, c.sequence, c.at) for c in fleet.wait()] == [(1, 1, 2.0)]
    assert fleet.wait() == [] and fleet.states()[0].cell == (0, 1)
    fleet.send([order(0, 2, ActionKind.MOVE, (0, 0))])  # a lost robot hears nothing
    assert fleet.wait() == []
