"""GLC and MWPMexpand: completeness of GLC on 500+ random instances, the paper's "every tile
moves at most once once S and G overlap", and MWPMexpand's stuck example."""

from __future__ import annotations

import numpy as np
import pytest
from tilebots.maps.generator import GenerationError, GeneratorSettings, generate
from tilebots.planner.glc import GrowLargestComponent
from tilebots.planner.interface import PlannerStatus
from tilebots.planner.iterated import glc_planner, mwpm_planner
from tilebots.planner.move import Move
from tilebots.planner.mwpm import MWPMExpand
from tilebots.planner.problem import Problem
from tilebots.planner.validator import validate_plan

from tests.conftest import make_problem

STUCK_EXAMPLE = """
    bgb
    bsb
    """


def random_instances(count: int, seed: int):
    rng = np.random.default_rng(seed)
    made = 0
    attempt = 0
    while made < count:
        attempt += 1
        size = int(rng.integers(5, 15))
        settings = GeneratorSettings(
            height=size,
            width=int(rng.integers(5, 15)),
            n=int(rng.integers(2, 21)),
            obstacle_density=float(rng.uniform(0.0, 0.6)),
            overlap=str(rng.choice(["any", "disjoint", "overlapping"])),
            attempts=5,
        )
        try:
            tile_map = generate(settings, seed * 100_000 + attempt)
        except GenerationError:
            continue
        made += 1
        yield Problem.from_map(tile_map)


def overlap_phase_moves_each_tile_once(problem: Problem, moves: tuple[Move, ...]) -> bool:
    config = problem.start
    placed: set[int] = set()
    for move in moves:
        if config.overlap(problem.goal):
            if move.pickup in placed:
                return False
            placed.add(move.dropoff)
        config = config.moved(move.pickup, move.dropoff)
    return True


@pytest.mark.parametrize("chunk", range(4))
def test_glc_is_complete_on_random_instances(chunk):
    planner = glc_planner()
    count = 0
    for problem in random_instances(130, seed=chunk):
        result = planner.solve(problem)
        assert result.status.solved, (problem.name, result.message)
        check = validate_plan(problem, result.plan)
        assert check.valid, (problem.name, check.message)
        # OPTIMAL exactly when the plan meets the total bound: the only proof GLC has
        proven = check.cost.total <= check.total_lower_bound
        assert (result.status is PlannerStatus.OPTIMAL) == proven, problem.name
        assert overlap_phase_moves_each_tile_once(problem, result.plan.moves), problem.name
        count += 1
    assert count == 130  # 4 chunks: 520 instances


def test_glc_hand_traced_on_the_stuck_example():
    problem = make_problem(STUCK_EXAMPLE)
    ws = problem.workspace
    result = glc_planner().solve(problem)
    assert result.status is PlannerStatus.SOLVED
    # M = {(0,0),(1,0)}; (0,2) -> (0,1); then (1,2) -> (0,2); then (1,1) -> (1,2)
    expected = [((0, 2), (0, 1)), ((1, 2), (0, 2)), ((1, 1), (1, 2))]
    assert [(ws.cell(m.pickup), ws.cell(m.dropoff)) for m in result.plan.moves] == expected
    # d_P + d_D: 0 + 1; then (0,1)->(1,1)->(1,2) = 2, carry 1; then (0,2)->(0,1)->(1,1) = 2,
    # carry 1
    assert result.cost.as_dict() == {"total": 7, "pickup": 4, "carry": 3, "moves": 3}


def test_mwpm_reports_stuck_on_the_papers_example():
    problem = make_problem(STUCK_EXAMPLE)
    assert MWPMExpand().step(problem.start, problem.goal) is None
    result = mwpm_planner().solve(problem)
    assert result.status is PlannerStatus.STUCK
    assert result.plan is None
    assert result.message == "no valid move after 0 moves"


def test_mwpm_moves_the_longest_matched_leaf():
    problem = make_problem("ssbgg")
    ws = problem.workspace
    move = MWPMExpand().step(problem.start, problem.goal)
    # matching {0->3, 1->4} or {0->4, 1->3}; the only leaf away from the goal is (0,0)
    assert ws.cell(move.pickup) == (0, 0) and ws.cell(move.dropoff) == (0, 3)


def test_glc_no_overlap_closes_the_gap():
    problem = make_problem("""
        ss....
        ......
        ....gg
        """)
    ws = problem.workspace
    move = GrowLargestComponent().step(problem.start, problem.goal)
    # closest pair (0,1)-(2,4); D: the neighbour of S closest to (2,4) is (1,1) or (0,2)
    # (both 4 away), smaller index (0,2) wins; P: the leaf closest to D other than the only
    # tile D touches... (0,1) is the only tile (0,2) touches, so P = (0,0).
    assert (ws.cell(move.pickup), ws.cell(move.dropoff)) == ((0, 0), (0, 2))


def test_mwpm_stuck_detection_never_loops():
    # a map where MWPMexpand wanders: the planner must stop with a reason
    problem = Problem.from_map(
        generate(GeneratorSettings(height=12, width=12, n=10, obstacle_density=0.3), seed=5)
    )
    result = mwpm_planner().solve(problem)
    assert result.status in (PlannerStatus.SOLVED, PlannerStatus.STUCK)
    if result.status is PlannerStatus.STUCK:
        assert result.message
    else:
        assert validate_plan(problem, result.plan).valid


def test_glc_remembering_its_last_step_moves_as_a_fresh_glc():
    # GLC carries M and N over from one step to the next; from scratch it must agree.
    kept = GrowLargestComponent()
    for problem in random_instances(40, seed=7):
        config = problem.start
        for _ in range(4 * len(problem.start) + problem.workspace.size):
            move = kept.step(config, problem.goal)
            assert move == GrowLargestComponent().step(config, problem.goal), problem.name
            if move is None:
                break
            config = config.moved(move.pickup, move.dropoff)
        assert config == problem.goal, problem.name


@pytest.mark.parametrize("overlap", ["disjoint", "overlapping"])
def test_glc_distances_carried_over_agree_with_fresh_ones_on_a_large_workspace(overlap):
    # Above 2,500 cells the distances come from the compiled BFS and the rows kept by the
    # workspace; the nearest-candidate distances GLC carries over must still match.
    settings = GeneratorSettings(55, 60, 90, 0.1, overlap)
    problem = Problem.from_map(generate(settings, 3))
    assert problem.workspace.size > 2500
    problem.start_bound  # noqa: B018 (the distances among S0 ^ G, as the planner has them)
    kept = GrowLargestComponent()
    config, steps = problem.start, 0
    while config != problem.goal:
        move = kept.step(config, problem.goal)
        assert move is not None and move == GrowLargestComponent().step(config, problem.goal)
        config = config.moved(move.pickup, move.dropoff)
        steps += 1
    assert steps >= len(problem.start) - config.overlap(problem.start)
