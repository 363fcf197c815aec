"""RRT* over tile configurations: tree invariants, anytime behaviour, seeding, determinism."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.planner.configuration import Configuration
from tilebots.planner.cost import sequence_cost
from tilebots.planner.interface import PlannerStatus
from tilebots.planner.iterated import glc_planner, mwpm_planner
from tilebots.planner.problem import Problem
from tilebots.planner.rrt import RRTParameters, RRTStar
from tilebots.planner.rrt.sampling import PolyominoSampler
from tilebots.planner.rrt.tree import NO_ROBOT
from tilebots.planner.termination import (
    Cancel,
    CancelToken,
    MaxIterations,
    StopReason,
    TargetCost,
    TimeLimit,
)
from tilebots.planner.validator import validate_plan

from tests.conftest import make_problem


def generated(seed: int, size: int = 12, n: int = 8, density: float = 0.2) -> Problem:
    settings = GeneratorSettings(height=size, width=size, n=n, obstacle_density=density)
    return Problem.from_map(generate(settings, seed))


def assert_tree_consistent(planner: RRTStar, problem: Problem) -> None:
    """Every node's stored cost is the cost of its path from the root, and its robot cell is
    the last dropoff of that path: the invariant that keeps rewiring from raising costs.

    A node's path is its parent's path and then its own edge, so the replay of the parent's
    path (configuration, robot cell, cost) is carried on by the edge: the same sums as
    replaying every path from the root, without the stored costs, in linear time."""
    tree = planner.tree
    replays: dict[int, tuple[Configuration, int | None, int]] = {}

    def replay(node: int) -> tuple[Configuration, int | None, int]:
        """The state at the end of ``tree.path(node)`` and the cost of that path."""
        chain = []
        while node > 0 and node not in replays:
            chain.append(node)
            node = tree.parents[node]
        state = replays[node] if node > 0 else (problem.start, problem.robot_start, 0)
        for child in reversed(chain):
            config, robot, cost = state
            edge = tree.edges[child]
            cost += sequence_cost(config, robot, edge).total
            for move in edge:
                config, robot = config.moved(move.pickup, move.dropoff), move.dropoff
            state = replays[child] = (config, robot, cost)
        return state

    for node in range(len(tree)):
        config, robot, cost = replay(node)
        assert config == tree.configs[node]
        assert tree.robots[node] == (NO_ROBOT if robot is None else robot)
        assert tree.costs[node] == cost
        assert 1 <= len(tree.edges[node]) <= planner.parameters.rad or node == 0


@pytest.mark.parametrize("rad", [1, 3])
@pytest.mark.parametrize("local", ["glc", "mwpm"])
def test_tree_invariants_and_valid_plan(rad, local):
    problem = generated(seed=rad * 10 + len(local))
    planner = RRTStar(RRTParameters(max_nodes=600, rad=rad, local=local, seed=3))
    result = planner.solve(problem)
    assert_tree_consistent(planner, problem)
    if result.status is PlannerStatus.SOLVED:
        check = validate_plan(problem, result.plan)
        assert check.valid, check.message
        assert check.cost == result.cost
    else:
        assert local == "mwpm" and result.status is PlannerStatus.TIMEOUT
    assert result.stats["nodes"] == len(planner.tree)


def test_the_index_finds_the_nodes_one_dropoff_away_that_a_scan_finds():
    problem = generated(seed=5)
    planner = RRTStar(RRTParameters(max_nodes=600, seed=1))
    planner.solve(problem)
    tree = planner.tree
    assert tree.indexed
    region = tuple(c for c in range(problem.workspace.size) if problem.workspace.free[c])
    sampler = PolyominoSampler(problem.workspace, region, len(problem.start), 0)
    queries = [*tree.configs, *(sampler.sample() for _ in range(200))]
    found = 0
    for config in queries:
        scanned = np.flatnonzero(tree.overlaps(config.bits) == tree.n - 1).tolist()
        assert tree.one_dropoff_away(config) == scanned
        found += len(scanned)
    assert found > len(tree)  # the queries do have neighbours in the tree


def test_the_goal_heap_picks_the_node_a_scan_picks_until_every_node_is_extended():
    problem = generated(seed=6)
    planner = RRTStar(RRTParameters(max_nodes=400, seed=2))
    planner.solve(problem)
    tree = planner.tree
    before = set(np.flatnonzero(tree.extended_to_goal[: len(tree)]).tolist())
    assert before  # the run extended some toward the goal (and dropped them from its heap)
    picked = []
    while (node := tree.nearest(problem.goal, skip_extended=True)) is not None:
        assert node == tree.scan_nearest(problem.goal, skip_extended=True)
        picked.append(node)
        tree.extended_to_goal[node] = True
    assert sorted([*before, *picked]) == list(range(len(tree)))
    assert tree.scan_nearest(problem.goal, skip_extended=True) is None


def test_best_cost_never_increases_and_is_reported():
    problem = generated(seed=4, size=14, n=9)
    seen: list[float] = []
    planner = RRTStar(RRTParameters(max_nodes=1500, seed=1, progress_every=10))
    result = planner.solve(problem, progress=lambda p: seen.append(p.best_cost))
    assert result.status is PlannerStatus.SOLVED
    assert len(seen) > 10
    assert all(b <= a for a, b in pairwise(seen))
    history = [cost for _, _, cost in result.stats["best_cost_history"]]
    assert history == sorted(history, reverse=True) and len(set(history)) == len(history)
    assert history[-1] == result.cost.total == seen[-1]
    assert result.stats["nodes_to_first_solution"] <= result.stats["nodes"]
    assert result.stats["rewires"] >= 0 and result.stats["iterations"] >= 1500 - 1


def test_best_plan_is_available_while_it_runs():
    problem = generated(seed=5, size=12, n=8)
    planner = RRTStar(RRTParameters(max_nodes=800, seed=2, progress_every=25))
    checked: list[int] = []

    def look(progress):
        plan = planner.best_plan()
        if plan is None:
            assert progress.best_cost == float("inf")
            return
        check = validate_plan(problem, plan)
        assert check.valid and check.cost.total == progress.best_cost
        checked.append(check.cost.total)

    result = planner.solve(problem, progress=look)
    assert result.status.solved and len(checked) > 5
    assert checked[-1] == result.cost.total and planner.best_plan() == result.plan


def test_same_seed_same_plan_other_seed_other_tree():
    problem = generated(seed=6)
    a = RRTStar(RRTParameters(max_nodes=500, seed=11)).solve(problem)
    b = RRTStar(RRTParameters(max_nodes=500, seed=11)).solve(problem)
    c = RRTStar(RRTParameters(max_nodes=500, seed=12)).solve(problem)
    assert a.plan == b.plan and a.stats["best_cost_history"] == b.stats["best_cost_history"]
    assert a.stats["iterations"] == b.stats["iterations"]
    assert (a.plan, a.stats["iterations"]) != (c.plan, c.stats["iterations"])


@pytest.mark.parametrize("seed", range(4))
def test_initial_solution_is_never_worsened(seed):
    problem = generated(seed=20 + seed, size=12, n=8, density=0.25)
    glc = glc_planner().solve(problem)
    mwpm = mwpm_planner().solve(problem)
    seeds = [r.cost.total for r in (glc, mwpm) if r.status.solved]
    planner = RRTStar(RRTParameters(max_nodes=800, init_solution=True, rad=2, seed=seed))
    result = planner.solve(problem)
    assert result.status is PlannerStatus.SOLVED
    assert result.stats["seed_cost"] == min(seeds)
    assert result.stats["best_cost_history"][0][2] <= min(seeds)
    assert result.cost.total <= min(seeds)
    assert validate_plan(problem, result.plan).valid
    assert_tree_consistent(planner, problem)


def test_a_time_limited_seeded_rrt_returns_at_least_its_seed():
    # The clock runs out long before GLC finishes: the first seed still runs to its end
    # (docs/planners.md), RRT* stops on the clock at once and returns the seed.
    problem = generated(seed=3)
    planner = RRTStar(RRTParameters(init_solution=True, seed=0))
    result = planner.solve(problem, TimeLimit(1e-9))
    assert result.status.solved and result.stop is StopReason.TIME
    assert result.stats["seed_past_clock"] is True and result.stats["iterations"] == 0
    assert result.cost.total == result.stats["seed_cost"]
    assert validate_plan(problem, result.plan).cost == result.cost
    # A cancel still stops the seed: no plan, said as such.
    token = CancelToken()
    token.cancel()
    cancelled = RRTStar(RRTParameters(init_solution=True, seed=0)).solve(problem, Cancel(token))
    assert cancelled.status is PlannerStatus.TIMEOUT and cancelled.stop is StopReason.CANCELLED
    assert cancelled.stats["seed"] is None


def test_seeding_gets_only_the_clock_of_the_termination():
    # GLC needs 122 moves here; a seed run that counted them against MaxIterations(50) would
    # stop at move 64 and leave RRT* with no plan at all.
    problem = generated(seed=0, size=40, n=150, density=0.2)
    glc = glc_planner().solve(problem)
    assert glc.status.solved and len(glc.plan.moves) > 64
    planner = RRTStar(RRTParameters(init_solution=True, seed=0))
    result = planner.solve(problem, MaxIterations(50))
    assert result.status.solved and result.stop is StopReason.MAX_ITERATIONS
    assert result.stats["seed"] == "glc" and result.stats["seed_cost"] == glc.cost.total
    assert result.cost.total <= glc.cost.total
    assert validate_plan(problem, result.plan).cost == result.cost


def test_finds_the_hand_computed_optimum_on_a_tiny_map():
    # 1x5 row: (0,0)->(0,3) costs 0 + 3, then (0,1)->(0,4) costs 2 + 3: 8 is optimal, as
    # (0,1) is never a leaf while (0,0) is in place and each carry is at least 3.
    problem = make_problem("ssbgg")
    result = RRTStar(RRTParameters(max_nodes=200, seed=0)).solve(problem)
    assert result.status.solved and result.cost.total == 8


def test_terminations_compose():
    problem = generated(seed=8)
    planner = RRTStar(RRTParameters(max_nodes=100_000, seed=0))
    result = planner.solve(problem, MaxIterations(50))
    assert result.stats["iterations"] == 50 and result.stop is StopReason.MAX_ITERATIONS
    assert result.stats["stop"] == "max_iterations"
    glc_cost = glc_planner().solve(problem).cost.total
    result = planner.solve(problem, TargetCost(glc_cost) | MaxIterations(5000))
    assert result.status is PlannerStatus.SOLVED and result.cost.total <= glc_cost


def test_stalls_out_on_a_tiny_state_space():
    # the paper's U-to-n example: optimum 7 (the exact solver agrees), total bound only 1,
    # so nothing proves optimality and the tree runs out of new configurations
    problem = make_problem("""
        bgb
        bsb
        """)
    result = RRTStar(RRTParameters(max_nodes=10_000, max_stall=200, seed=0)).solve(problem)
    assert result.status is PlannerStatus.SOLVED and result.stop is StopReason.STALL
    assert result.stats["stop"] == "stall"
    assert result.cost.total == 7


def test_stops_as_soon_as_the_total_bound_is_met():
    problem = make_problem("ssbgg")  # total bound 8 = the optimum
    result = RRTStar(RRTParameters(max_nodes=10_000, seed=0)).solve(problem)
    assert result.status is PlannerStatus.OPTIMAL and result.stop is StopReason.BOUND_MET
    assert result.stats["stop"] == "bound_met"
    assert result.cost.total == 8 and result.stats["nodes"] < 50
    same = make_problem("bb")
    result = RRTStar(RRTParameters(max_nodes=10_000, seed=0)).solve(same)
    assert result.status is PlannerStatus.OPTIMAL and result.plan.moves == ()
    assert result.stats["nodes"] == 1


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("rad", 0, "rad must be at least 1"),
        ("local", "astar", "local planner must be 'glc' or 'mwpm'"),
        ("bias_max", 0.05, "goal bias needs 0 <= bias_base <= bias_max <= 1"),
        ("max_nodes", 0, "max_nodes must be at least 1"),
    ],
)
def test_bad_parameters_are_refused(field, value, message):
    with pytest.raises(ValueError, match=message):
        RRTParameters(**{field: value})
