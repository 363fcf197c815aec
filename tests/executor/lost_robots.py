"""What the takeover tests share: a wide structure with three tiles to carry for two or
three robots, a hand-made schedule of one carry, and a schedule's graph and start."""

from __future__ import annotations

from tilebots.executor.check.replay import goal_cells, replay, world_of
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.graph import build_graph
from tilebots.executor.joint.search import start_situation
from tilebots.executor.planning import plan_schedule
from tilebots.executor.settings import ExecutionSettings
from tilebots.executor.takeover import TakeoverSettings
from tilebots.planner.problem import Problem
from tilebots.robots.model import Action, ActionKind

from tests.conftest import make_problem
from tests.executor.helpers import moves

# Three tiles to carry across a wide structure (GLC's moves), two robots.
ROW = """
sss....ggg
bbbbbbbbbb
bbbbbbbbbb
"""
ROW_MOVES = (((0, 2), (0, 7)), ((0, 0), (0, 9)), ((0, 1), (0, 8)))
ROW_STARTS = ((1, 2), (1, 1))

# One tile carried along a wide structure, by hand: robot 0 carries, robot 1 steps aside.
#   tick 1: 0 picks (0,0)        tick 2: 0 -> (1,1), 1 -> (2,2)   tick 3: 0 -> (1,2), 1 -> (2,1)
#   tick 4: 0 -> (1,3)           tick 5: 0 places (0,3)
HAND = """
s..g
bbbb
bbbb
"""


def act(robot: int, kind: str, row: int, col: int) -> Action:
    return Action(robot, ActionKind(kind), (row, col))


HAND_TICKS = (
    (act(0, "pick", 0, 0), Action.wait(1)),
    (act(0, "move", 1, 1), act(1, "move", 2, 2)),
    (act(0, "move", 1, 2), act(1, "move", 2, 1)),
    (act(0, "move", 1, 3), Action.wait(1)),
    (act(0, "place", 0, 3), Action.wait(1)),
)
HAND_STARTS = ((1, 0), (2, 3))


def scheduled(text: str, pairs, starts):
    """The problem, its checked schedule for robots on ``starts``, the graph and the start."""
    problem = make_problem(text)
    result = plan_schedule(
        problem, moves(problem, *pairs), ExecutionSettings(robots=len(starts), starts=starts)
    )
    assert result.schedule is not None and result.executed is not None
    return problem, result.schedule, result.executed.moves


def graph_of(problem: Problem, schedule: Schedule, order):
    """The graph of a schedule (checked here: some are written by hand) and its start."""
    replay(world_of(problem, schedule.starts), schedule, goal_cells(problem))
    ws = problem.workspace
    start = start_situation(problem.start.bits, [ws.index(c) for c in schedule.starts], order)
    return build_graph(schedule), start


def up_to(graph, tick: int) -> frozenset[int]:
    """The steps of the schedule's first ``tick`` ticks: what lockstep did by then."""
    return frozenset(s.node for s in graph.steps if s.tick <= tick)


def settings_for(robots: int) -> TakeoverSettings:
    return TakeoverSettings(execution=ExecutionSettings(robots=robots))
