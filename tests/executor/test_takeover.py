"""A lost robot's work taken over, on tiny inline maps: the world it left (the steps done
folded, what the others can still do), the survivors' goal, and the takeover's outcomes
(rescheduled, replanned, goal changed, stopped with one line), every schedule it gives
checked from the start of the run by the tick rules and the independent checker."""

from __future__ import annotations

from tilebots.executor.check.replay import replay, world_of
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.takeover import TakeoverStatus, take_over
from tilebots.executor.takeover_goal import survivors_goal
from tilebots.executor.takeover_world import drain_ticks, drained, remains
from tilebots.planner.configuration import Configuration, cells_of
from tilebots.planner.problem import Problem
from tilebots.planner.workspace import Workspace
from tilebots.robots.model import Action, ActionKind

from tests.conftest import make_problem
from tests.executor.checker import problems_of
from tests.executor.helpers import moves
from tests.executor.lost_robots import (
    HAND,
    HAND_STARTS,
    HAND_TICKS,
    ROW,
    ROW_MOVES,
    ROW_STARTS,
    act,
    graph_of,
    scheduled,
    settings_for,
    up_to,
)


def whole_run(problem: Problem, schedule: Schedule, tick: int, takeover) -> Schedule:
    """The run as one schedule: the first ``tick`` ticks, then the takeover's, checked from
    the problem's start by the tick rules and the independent checker to the takeover's
    goal; the lost robot waits throughout the takeover's ticks."""
    assert takeover.schedule is not None
    ws = problem.workspace
    assert all(
        tick_actions[takeover.lost].kind is ActionKind.WAIT
        for tick_actions in takeover.schedule.ticks
    )
    run = Schedule(problem.name, schedule.starts, schedule.ticks[:tick] + takeover.schedule.ticks)
    replay(world_of(problem, schedule.starts), run, takeover.goal)
    goal = Configuration.from_cells(ws, map(ws.index, takeover.goal))
    assert problems_of(Problem(problem.name, ws, problem.start, goal), run) == []
    return run


# The world a lost robot leaves ----------------------------------------------------------


def test_the_steps_done_fold_into_cells_carrying_tiles_and_moves_started():
    problem = make_problem(HAND)
    ws = problem.workspace
    schedule = Schedule("hand", HAND_STARTS, HAND_TICKS)
    order = moves(problem, ((0, 0), (0, 3))).moves
    graph, start = graph_of(problem, schedule, order)
    world = remains(ws, graph, start, up_to(graph, 2), lost=1)
    assert [ws.cell(c) for c in world.situation.cells] == [(1, 1), (2, 2)]
    assert world.situation.carrying == (True, False)
    assert [ws.cell(c) for c in cells_of(world.situation.tiles)] == [
        (r, c) for r in (1, 2) for c in range(4)
    ]
    assert world.started == (0,) and world.situation.moves == ()
    assert world.situation.dropoffs == 1 << ws.index((0, 3))
    assert world.holds == (ws.index((2, 2)),) and not world.carrying


def test_what_the_others_can_still_do_is_drained_on_the_schedules_ticks():
    problem = make_problem(HAND)
    schedule = Schedule("hand", HAND_STARTS, HAND_TICKS)
    graph, _ = graph_of(problem, schedule, moves(problem, ((0, 0), (0, 3))).moves)
    # Robot 1 lost after tick 1: robot 0 walks and places on its own, nothing waits for 1.
    more = drained(graph, up_to(graph, 1), lost={1})
    assert [graph.steps[n].action for n in sorted(more)] == [
        a for tick in HAND_TICKS[1:] for a in tick if a.robot == 0
    ]
    ticks = drain_ticks(graph, more, longest=1)
    assert [t[0] for t in ticks] == [t[0] for t in HAND_TICKS[1:]]
    assert all(t[1].kind is ActionKind.WAIT for t in ticks)
    # Robot 0 lost: robot 1's steps wait for nothing of it, and are all it can do.
    assert {graph.steps[n].robot for n in drained(graph, up_to(graph, 1), lost={0})} == {1}


def test_the_survivors_goal_leaves_out_an_empty_leaf_next_to_the_lost_robot():
    ws = Workspace(3, 3, frozenset())
    goal = sum(1 << ws.index((0, c)) for c in range(3))
    tiles = sum(1 << ws.index(c) for c in ((0, 0), (0, 1), (1, 1)))
    kept, dropped = survivors_goal(ws, goal, [ws.index((1, 1))], tiles)
    # (0,1) would part the goal; (0,0) is covered, (0,2) is not: a move fewer.
    assert [ws.cell(c) for c in cells_of(kept)] == [(0, 0), (0, 1)]
    assert [ws.cell(c) for c in dropped] == [(0, 2)]
    # A lost robot on a goal cell keeps the goal as it is, less its cell.
    on_goal = survivors_goal(ws, goal, [ws.index((0, 0))], goal)
    assert on_goal is not None and on_goal[1] == ()
    # Off the goal: a bridge of free cells to it, never left empty; the leaves beyond go.
    bridged = survivors_goal(ws, goal, [ws.index((2, 2))], tiles)
    assert bridged is not None
    assert [ws.cell(c) for c in cells_of(bridged[0])] == [(0, 2), (1, 2)]
    assert [ws.cell(c) for c in bridged[1]] == [(0, 0), (0, 1)]
    # Parting the goal: its largest piece, grown by a tile that touches it to the size.
    parted = survivors_goal(ws, goal, [ws.index((0, 1))], goal | 1 << ws.index((1, 0)))
    assert parted is not None
    assert [ws.cell(c) for c in cells_of(parted[0])] == [(0, 0), (1, 0)]
    assert [ws.cell(c) for c in parted[1]] == [(0, 2)]
    # Walled in, off the goal: no goal keeps it.
    walled = Workspace(3, 3, frozenset({(1, 2), (2, 1)}))
    assert survivors_goal(walled, goal, [walled.index((2, 2))], tiles) is None


# Takeovers that go on -------------------------------------------------------------------


def test_the_other_robot_finishes_the_plan_rescheduled():
    problem, schedule, order = scheduled(ROW, ROW_MOVES, ROW_STARTS)
    graph, start = graph_of(problem, schedule, order)
    takeover = take_over(problem, graph, start, up_to(graph, 0), 0, None, settings_for(2))
    assert takeover.status is TakeoverStatus.RESCHEDULED
    assert takeover.message.startswith("robot 0 lost at [1, 2]: the 3 moves left rescheduled")
    assert takeover.goal == {problem.workspace.cell(c) for c in problem.goal.cells}
    whole_run(problem, schedule, 0, takeover)


def test_a_lost_robot_on_a_tile_the_plan_moves_is_planned_around():
    problem, schedule, order = scheduled(ROW, ROW_MOVES, ROW_STARTS)
    graph, start = graph_of(problem, schedule, order)
    takeover = take_over(problem, graph, start, up_to(graph, 0), 1, None, settings_for(2))
    # Robot 1 on (1,1), a goal tile: the plan's goal, by a new plan around it.
    assert takeover.status is TakeoverStatus.REPLANNED
    assert takeover.goal == {problem.workspace.cell(c) for c in problem.goal.cells}
    run = whole_run(problem, schedule, 0, takeover)
    assert all(a.cell != (1, 1) for tick in run.ticks for a in tick if a.robot == 0)


def test_a_lost_robot_off_the_goal_changes_it_by_the_cell_left_empty():
    problem, schedule, order = scheduled(ROW, ROW_MOVES, ROW_STARTS)
    graph, start = graph_of(problem, schedule, order)
    world = remains(problem.workspace, graph, start, up_to(graph, 1), 1)
    assert problem.workspace.cell(world.situation.cells[1]) == (0, 1)  # a start tile
    takeover = take_over(problem, graph, start, up_to(graph, 1), 1, None, settings_for(2))
    assert takeover.status is TakeoverStatus.GOAL_CHANGED
    assert takeover.dropped == ((0, 8),)
    goal = {problem.workspace.cell(c) for c in problem.goal.cells}
    assert takeover.goal == (goal - {(0, 8)}) | {(0, 1)}
    assert "leaving [0, 8] empty" in takeover.message
    whole_run(problem, schedule, 1, takeover)


def test_a_robot_lost_moving_holds_both_cells():
    problem, schedule, order = scheduled(ROW, ROW_MOVES, ROW_STARTS)
    graph, start = graph_of(problem, schedule, order)
    # Robot 0's walk back from its first place: lost stepping from one tile to the next.
    ws = problem.workspace
    moving = next(
        s
        for s in graph.steps
        if s.robot == 0
        and s.action.kind is ActionKind.MOVE
        and s.index > 0
        and not remains(ws, graph, start, up_to(graph, s.tick - 1), 0).situation.carrying[0]
    )
    done = up_to(graph, moving.tick - 1)
    takeover = take_over(problem, graph, start, done, 0, moving.node, settings_for(2))
    assert takeover.status.goes_on, takeover.message
    assert takeover.holds == (moving.origin, moving.cell)
    assert f"(or {list(moving.cell)}, where it was moving)" in takeover.message
    assert takeover.schedule is not None
    entered = {a.cell for tick in takeover.schedule.ticks for a in tick if a.robot == 1}
    assert not entered & set(takeover.holds)
    assert set(takeover.holds) <= takeover.goal
    whole_run(problem, schedule, moving.tick - 1, takeover)


def test_the_same_inputs_give_the_same_takeover():
    problem, schedule, order = scheduled(ROW, ROW_MOVES, ROW_STARTS)
    graph, start = graph_of(problem, schedule, order)
    first, second = (
        take_over(problem, graph, start, up_to(graph, 0), 1, None, settings_for(2))
        for _ in range(2)
    )
    assert first.schedule == second.schedule and first.message == second.message


# No way on: one line each -----------------------------------------------------------------


def test_a_robot_lost_carrying_stops_the_run_with_one_line():
    problem = make_problem(HAND)
    schedule = Schedule("hand", HAND_STARTS, HAND_TICKS)
    graph, start = graph_of(problem, schedule, moves(problem, ((0, 0), (0, 3))).moves)
    takeover = take_over(problem, graph, start, up_to(graph, 2), 0, None, settings_for(2))
    assert takeover.status is TakeoverStatus.STOPPED and takeover.schedule is None
    assert takeover.message == ("robot 0 lost at [1, 1]: it carries a tile; no way on without it")


def test_a_robot_lost_picking_stops_the_run_for_its_tile_is_unknown():
    problem = make_problem(HAND)
    schedule = Schedule("hand", HAND_STARTS, HAND_TICKS)
    graph, start = graph_of(problem, schedule, moves(problem, ((0, 0), (0, 3))).moves)
    takeover = take_over(problem, graph, start, frozenset(), 0, 0, settings_for(2))
    assert takeover.status is TakeoverStatus.STOPPED
    assert takeover.message == (
        "robot 0 lost at [1, 0]: it was lost during a pick, so whether it holds a tile is "
        "unknown; no way on without it"
    )


def test_the_others_beyond_a_lost_robot_wait_and_the_rest_keeps_their_tiles():
    # (1,2) joins the two halves; robot 0 was to carry (0,0) across, robots 1 and 2 stand on
    # either side and have nothing to do. The left side (6 tiles) goes on with robot 1; the
    # right side's tiles stay, robot 2 waits on them, and the goal cell (2,4) beyond stays
    # empty: the left side builds the rest of the goal and a bridge to the lost robot.
    problem = make_problem("\nsb.bb\nbbbbb\nbb.bg\n")
    walk = [(1, 1), (0, 1), "pick", (1, 1), (1, 2), (1, 3), (1, 4), "place"]
    ticks = tuple(
        (
            act(0, "pick", 0, 0)
            if step == "pick"
            else act(0, "place", 2, 4)
            if step == "place"
            else act(0, "move", *step),
            Action.wait(1),
            Action.wait(2),
        )
        for step in walk
    )
    schedule = Schedule("dumbbell", ((1, 2), (2, 0), (0, 4)), ticks)
    graph, start = graph_of(problem, schedule, moves(problem, ((0, 0), (2, 4))).moves)
    takeover = take_over(problem, graph, start, frozenset(), 0, None, settings_for(3))
    assert takeover.status is TakeoverStatus.GOAL_CHANGED
    assert takeover.dropped == ((2, 4),)
    assert "robot 2, beyond it, waits there" in takeover.message
    assert "5 tiles beyond it, out of their reach, kept in place" in takeover.message
    run = whole_run(problem, schedule, 0, takeover)
    assert all(a.kind is ActionKind.WAIT for tick in run.ticks for a in tick if a.robot == 2)


def test_the_only_robot_lost_stops_the_run():
    problem, schedule, order = scheduled(ROW, ROW_MOVES, ROW_STARTS[:1])
    graph, start = graph_of(problem, schedule, order)
    takeover = take_over(problem, graph, start, frozenset(), 0, None, settings_for(1))
    assert takeover.message == ("robot 0 lost at [1, 2]: no robot is left to go on")
