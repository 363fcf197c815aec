"""One robot: it walks the plan's moves in order along shortest tile paths; the makespan is
exactly the walking and the pick and place ticks (hand-checked on tiny maps)."""

from __future__ import annotations

from collections import deque

import pytest
from tilebots.executor.planning import plan_schedule
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan
from tilebots.robots.model import ActionKind, Durations

from tests.conftest import make_problem
from tests.executor.checker import problems_of
from tests.executor.instances import block_instance, corridor_instance, random_instance

ROW = "ssbgg"
CORNER = """
bs
bg
"""


def plan_of(problem, *moves) -> Plan:
    ws = problem.workspace
    return Plan(tuple(Move(ws.index(p), ws.index(d)) for p, d in moves))


def run(problem, plan, **settings):
    result = plan_schedule(problem, plan, ExecutionSettings(**settings))
    assert result.status is ExecutionStatus.FINISHED, result.message
    assert problems_of(problem, result.schedule) == []
    return result


def test_row_by_hand():
    problem = make_problem(ROW)
    plan = plan_of(problem, ((0, 0), (0, 3)), ((0, 1), (0, 4)))
    result = run(problem, plan)
    # Robot chosen on (0,2), next to nothing it must pick first. Move 0: walk 1 to (0,1),
    # pick (0,0), carry 1 to (0,2), place (0,3): 4 ticks. Move 1: (0,2) is next to (0,1):
    # pick, carry 1 to (0,3), place (0,4): 3 ticks.
    assert result.starts == ((0, 2),) and result.starts_chosen
    assert result.schedule.makespan == 7
    kinds = [tick[0].kind for tick in result.schedule.ticks]
    assert kinds == [
        ActionKind.MOVE, ActionKind.PICK, ActionKind.MOVE, ActionKind.PLACE,
        ActionKind.PICK, ActionKind.MOVE, ActionKind.PLACE,
    ]  # fmt: skip
    metrics = result.metrics
    assert (metrics.robots[0].steps, metrics.robots[0].carry_steps) == (3, 2)
    assert metrics.waiting == 0 and metrics.utilisation == 1.0


def test_robot_starting_on_the_first_pickup_steps_off_it():
    problem = make_problem(ROW)
    plan = plan_of(problem, ((0, 0), (0, 3)), ((0, 1), (0, 4)))
    result = run(problem, plan, starts=((0, 0),))
    assert result.schedule.makespan == 7 and not result.starts_chosen
    assert result.schedule.ticks[0][0].cell == (0, 1)


def test_corner_by_hand_and_the_plans_robot_start():
    problem = make_problem(CORNER)
    plan = plan_of(problem, ((0, 1), (1, 1)))
    # From (0,0): pick (0,1), step to (1,0), place (1,1).
    assert run(problem, plan).schedule.makespan == 3
    # The plan's robot_start (1,0) is next to the dropoff but not to the pickup: walk 1 first.
    started = Plan(plan.moves, problem.workspace.index((1, 0)))
    assert run(problem, started).schedule.makespan == 4


def test_durations_scale_each_action():
    problem = make_problem(ROW)
    plan = plan_of(problem, ((0, 0), (0, 3)), ((0, 1), (0, 4)))
    result = run(problem, plan, durations=Durations(move=2, pick=3, place=1))
    # 3 moves of 2 ticks, 2 picks of 3, 2 places of 1; the first ticks of each are waits.
    assert result.schedule.makespan == 3 * 2 + 2 * 3 + 2 * 1
    assert result.metrics.waiting == 0


def _distances(tiles: set, source) -> dict:
    found, queue = {source: 0}, deque([source])
    while queue:
        r, c = queue.popleft()
        for nb in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if nb in tiles and nb not in found:
                found[nb] = found[(r, c)] + 1
                queue.append(nb)
    return found


def cheapest_move(tiles: set, robot, p, d) -> int:
    """The fewest ticks for one move from ``robot``: walk to a tile next to ``P``, pick, carry
    over ``S - P`` to a tile next to ``D``, place; written independently of the executor."""
    walk = _distances(tiles, robot)
    rest = tiles - {p}
    costs = []
    for stand in rest:
        if abs(stand[0] - p[0]) + abs(stand[1] - p[1]) != 1 or stand not in walk:
            continue
        carry = _distances(rest, stand)
        for place in rest:
            if abs(place[0] - d[0]) + abs(place[1] - d[1]) == 1 and place in carry:
                costs.append(walk[stand] + 1 + carry[place] + 1)
    return min(costs)


@pytest.mark.parametrize("seed", range(12))
def test_makespan_is_walking_plus_picks_and_places(seed):
    maker = (random_instance, corridor_instance, block_instance)[seed % 3]
    problem, plan = maker(seed)
    result = run(problem, plan)
    ws = problem.workspace
    tiles = {ws.cell(i) for i in problem.start.cells}
    robot, began, moves = result.starts[0], 0, list(plan.moves)
    start_of_move = robot
    for tick, (action,) in enumerate(result.schedule.ticks, start=1):
        if action.kind is ActionKind.MOVE:
            robot = action.cell
        elif action.kind is ActionKind.PLACE:
            move = moves.pop(0)
            p, d = ws.cell(move.pickup), ws.cell(move.dropoff)
            # Each move takes exactly the fewest ticks from where the robot stood.
            assert tick - began == cheapest_move(tiles, start_of_move, p, d)
            tiles = (tiles - {p}) | {d}
            began, start_of_move = tick, robot
    assert not moves and began == result.schedule.makespan
