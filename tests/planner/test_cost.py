"""Costs and move rules against hand-computed values on tiny inline maps."""

from __future__ import annotations

from tilebots.planner.bounds import carry_lower_bound
from tilebots.planner.cost import Cost, sequence_cost, step_cost
from tilebots.planner.move import Move, MoveRule, check_move
from tilebots.planner.plan import Plan
from tilebots.planner.validator import ValidationStatus, validate_plan

from tests.conftest import make_problem

CORNER = """
bs
bg
"""

ROW = "ssbgg"


def mv(problem, pickup, dropoff) -> Move:
    ws = problem.workspace
    return Move(ws.index(pickup), ws.index(dropoff))


def test_drop_next_to_pickup_costs_one_and_first_pickup_is_free():
    p = make_problem(CORNER)
    move = mv(p, (0, 1), (1, 1))
    assert check_move(p.start, move) is None
    assert step_cost(p.start, None, move) == (0, 1)
    assert sequence_cost(p.start, None, [move]) == Cost(pickup=0, carry=1, moves=1)
    assert carry_lower_bound(p.start, p.goal) == 1


def test_robot_start_walks_over_tiles_to_the_pickup():
    p = make_problem(CORNER, robot_start=(1, 0))
    move = mv(p, (0, 1), (1, 1))
    # (1,0) -> (0,0) -> (0,1): two steps over the tiles, then one carry step
    assert step_cost(p.start, p.robot_start, move) == (2, 1)
    result = validate_plan(p, Plan((move,), p.robot_start))
    assert result.valid and result.cost == Cost(2, 1, 1) and result.cost.total == 3


def test_shift_a_row_by_two_hand_computed():
    p = make_problem(ROW)
    moves = (mv(p, (0, 0), (0, 3)), mv(p, (0, 1), (0, 4)))
    # move 0: d_P 0, carry 0->3 over {0,1,2,3} = 3; robot at 3
    # move 1: d_P 3->1 over {1,2,3} = 2, carry 1->4 over {1,2,3,4} = 3
    result = validate_plan(p, Plan(moves))
    assert result.valid
    assert result.cost == Cost(pickup=2, carry=6, moves=2)
    assert result.cost.total == 8
    assert result.lower_bound == 6


def test_pickup_that_disconnects_is_refused():
    p = make_problem(ROW)
    assert check_move(p.start, mv(p, (0, 1), (0, 3))) is MoveRule.PICKUP_DISCONNECTS


def test_pickup_of_an_empty_cell_is_refused():
    p = make_problem(ROW)
    assert check_move(p.start, mv(p, (0, 4), (0, 3))) is MoveRule.PICKUP_NOT_A_TILE


def test_drop_touching_only_the_picked_tile_is_refused():
    p = make_problem("""
        sb
        .g
        """)
    # (1,0) touches (0,0), the tile being carried, and the empty (1,1): nothing else holds it
    assert check_move(p.start, mv(p, (0, 0), (1, 0))) is MoveRule.DROPOFF_DETACHED
    assert check_move(p.start, mv(p, (0, 0), (1, 1))) is None
    assert step_cost(p.start, None, mv(p, (0, 0), (1, 1))) == (0, 2)


def test_drop_on_obstacle_or_tile_is_refused():
    p = make_problem("""
        ssg
        #.g
        """)
    assert check_move(p.start, mv(p, (0, 0), (1, 0))) is MoveRule.DROPOFF_OBSTACLE
    assert check_move(p.start, mv(p, (0, 0), (0, 1))) is MoveRule.DROPOFF_OCCUPIED
    assert check_move(p.start, mv(p, (0, 0), (0, 0))) is MoveRule.DROPOFF_OCCUPIED


def test_obstacles_lengthen_the_geodesic_bound():
    p = make_problem("""
        s#g
        ...
        """)
    # the tile must go round the obstacle: 4 steps, not 2
    assert carry_lower_bound(p.start, p.goal) == 4


def test_plan_that_misses_the_goal_is_reported():
    p = make_problem(ROW)
    result = validate_plan(p, Plan((mv(p, (0, 0), (0, 3)),)))
    assert result.status is ValidationStatus.GOAL_NOT_REACHED
    assert "1 goal cells are still empty" in result.message


def test_validity_alone_gives_the_same_verdicts_without_the_costs():
    p = make_problem(ROW)
    plans = {
        ValidationStatus.VALID: Plan((mv(p, (0, 0), (0, 3)), mv(p, (0, 1), (0, 4)))),
        ValidationStatus.GOAL_NOT_REACHED: Plan((mv(p, (0, 0), (0, 3)),)),
        ValidationStatus.INVALID_MOVE: Plan((mv(p, (0, 1), (0, 3)),)),  # not a leaf
    }
    for status, plan in plans.items():
        full, alone = validate_plan(p, plan), validate_plan(p, plan, costs=False)
        assert full.status is alone.status is status
        assert (full.message, full.move_index) == (alone.message, alone.move_index)
        assert alone.cost is None
    # Carries of 3 steps each; the second pickup is 2 steps back from the first dropoff.
    assert validate_plan(p, plans[ValidationStatus.VALID]).cost == Cost(2, 6, 2)
