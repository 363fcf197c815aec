"""The action dependency graph on tiny hand-made schedules: the dependencies it holds, the
following moves it serialises and counts, and a ring of robots reported as a cycle."""

from __future__ import annotations

import gc

import pytest
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.graph import DependencyCycle, DependencyKind, build_graph
from tilebots.executor.planning import plan_schedule
from tilebots.executor.settings import ExecutionSettings
from tilebots.robots.model import Action, ActionKind

from tests.executor.instances import random_instance


def move(robot: int, row: int, col: int) -> Action:
    return Action(robot, ActionKind.MOVE, (row, col))


def test_a_following_move_waits_for_the_exit_and_is_counted():
    # Robot 1 leaves (0,1) for (0,2) on the tick robot 0 enters (0,1).
    schedule = Schedule("row", ((0, 0), (0, 1)), ((move(0, 0, 1), move(1, 0, 2)),))
    graph = build_graph(schedule)
    assert graph.following == 1
    exit_, entry = graph.steps  # the robot that leaves first: the steps' order is a valid one
    assert (entry.robot, exit_.robot) == (0, 1)
    assert [(d.node, d.kind) for d in graph.waits[entry.node]] == [
        (exit_.node, DependencyKind.CELL)
    ]
    assert graph.waits[exit_.node] == ()


def test_a_pick_waits_for_the_robot_that_stood_on_the_tile_and_a_place_for_the_pick():
    # Robot 1 stands on (0,2), leaves it; robot 0 picks it, then places it back.
    ticks = (
        (Action.wait(0), move(1, 0, 3)),
        (Action(0, ActionKind.PICK, (0, 2)), Action.wait(1)),
        (Action(0, ActionKind.PLACE, (0, 2)), Action.wait(1)),
        (Action.wait(0), move(1, 0, 2)),
    )
    graph = build_graph(Schedule("row", ((0, 1), (0, 2)), ticks))
    leave, pick, place, back = graph.steps
    assert [(d.node, d.kind) for d in graph.waits[pick.node]] == [(leave.node, DependencyKind.CELL)]
    assert graph.waits[place.node] == ()  # its own pick: robot order
    assert [(d.node, d.kind) for d in graph.waits[back.node]] == [(place.node, DependencyKind.TILE)]
    assert graph.following == 0


def test_robots_rotating_on_a_ring_of_cells_are_a_cycle_named_by_robot_and_cell():
    ring = ((0, 0), (0, 1), (1, 1), (1, 0))
    ticks = (tuple(move(r, *ring[(r + 1) % 4]) for r in range(4)),)
    with pytest.raises(DependencyCycle, match=r"tick 1: .*robot 0 from \[0, 0\] to \[0, 1\]"):
        build_graph(Schedule("square", ring, ticks))


@pytest.mark.parametrize("enabled", [True, False])
def test_building_leaves_the_cyclic_collector_as_it_found_it_also_after_a_cycle(enabled):
    # The construction switches the collector off while it runs (graph.py says why).
    row = Schedule("row", ((0, 0), (0, 1)), ((move(0, 0, 1), move(1, 0, 2)),))
    ring = ((0, 0), (0, 1), (1, 1), (1, 0))
    square = Schedule("square", ring, (tuple(move(r, *ring[(r + 1) % 4]) for r in range(4)),))
    was = gc.isenabled()
    try:
        (gc.enable if enabled else gc.disable)()
        assert build_graph(row).following == 1
        assert gc.isenabled() is enabled
        with pytest.raises(DependencyCycle):
            build_graph(square)
        assert gc.isenabled() is enabled
    finally:
        (gc.enable if was else gc.disable)()


@pytest.mark.parametrize("seed", [2, 3, 5, 7, 8, 10])  # instances 2 and 3 robots finish
def test_every_step_comes_after_what_it_waits_for_on_scheduled_instances(seed):
    problem, plan = random_instance(seed, moves=8)
    for robots in (2, 3):
        result = plan_schedule(problem, plan, ExecutionSettings(robots=robots))
        assert result.schedule is not None
        graph = build_graph(result.schedule)
        actions = sum(a.kind is not ActionKind.WAIT for tick in result.schedule.ticks for a in tick)
        assert len(graph) == actions
        for step in graph.steps:
            assert all(d.node < step.node for d in graph.waits[step.node])
            assert all(graph.steps[d.node].robot != step.robot for d in graph.waits[step.node])
            previous = graph.previous(step.node)
            assert previous is None or previous < step.node
