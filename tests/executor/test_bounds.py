"""The lower bound on the makespan: work / k and the longest chain of moves that wait for each
other's tile; no schedule beats it."""

from __future__ import annotations

from tilebots.executor.core.bounds import makespan_bound, move_work, single_robot_bound
from tilebots.executor.planning import plan_schedule
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.move import Move
from tilebots.robots.model import Durations

from tests.conftest import make_problem
from tests.executor.instances import block_instance


def test_work_chain_and_value():
    problem = make_problem("sbbbg.")
    at, ws = problem.workspace.index, problem.workspace
    first, second = Move(at((0, 0)), at((0, 4))), Move(at((0, 4)), at((0, 5)))
    assert move_work(ws, first, Durations()) == 1 + 1 + 2
    assert move_work(ws, first, Durations(move=2, pick=3, place=1)) == 3 + 1 + 4
    bound = makespan_bound(ws, (first, second), 2, Durations())
    assert (bound.work, bound.chain, bound.value) == (6, 6, 6)  # the second waits for the first
    assert bound.gap(9) == 0.5


def test_no_schedule_beats_the_bound():
    for seed in range(4):
        problem, plan = block_instance(seed)
        for robots in (1, 2, 3):
            result = plan_schedule(problem, plan, ExecutionSettings(robots=robots))
            metrics = result.metrics
            assert metrics.bound is not None and metrics.bound.robots == robots
            assert metrics.makespan >= metrics.bound.value and metrics.gap >= 0


def test_one_robot_walks_between_its_moves():
    problem = make_problem("sbbbg\nb...b\nbbbbb")
    at, ws = problem.workspace.index, problem.workspace
    there, back = Move(at((0, 0)), at((0, 4))), Move(at((2, 4)), at((2, 0)))
    # Beside (0, 4) to beside (2, 4): at least 2 - 2 = 0 steps; the carries 2 steps each.
    assert single_robot_bound(ws, (there, back), Durations()) == 4 + 4
    far = Move(at((2, 0)), at((2, 4)))
    # Beside (0, 4) to beside (2, 0): at least 6 - 2 = 4 steps of 2 ticks.
    slow = Durations(move=2, pick=3, place=1)
    assert single_robot_bound(ws, (there, far), slow) == 2 * (3 + 1 + 2 * 2) + 4 * 2


def test_no_one_robot_schedule_beats_its_walking_bound():
    for seed in range(4):
        problem, plan = block_instance(seed)
        result = plan_schedule(problem, plan, ExecutionSettings(robots=1))
        bound = single_robot_bound(problem.workspace, plan.moves, Durations())
        assert result.schedule is not None
        assert bound >= result.metrics.bound.value and result.schedule.makespan >= bound
