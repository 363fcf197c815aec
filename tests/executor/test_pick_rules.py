"""The pick rules as pure predicates: connectivity and attachment after a pick, dropoffs kept
reachable, moves valid in a new order, and a task's precedences."""

from __future__ import annotations

from pathlib import Path

from tilebots.executor.check.pick_rules import order_allows, safe_to_pick, valid_in_order
from tilebots.executor.core.tasks import Task
from tilebots.maps.mapfile import read_map
from tilebots.planner.move import Move
from tilebots.planner.problem import Problem

from tests.conftest import make_problem

PAPER = Path(__file__).resolve().parents[2] / "maps" / "paper"

# A line of four tiles with free cells below.
LINE = """
bbbb
....
"""


def setup():
    problem = make_problem(LINE)
    return problem, problem.workspace, problem.workspace.index


def test_a_leaf_may_be_picked_and_a_joint_may_not():
    problem, ws, at = setup()
    bits = problem.start.bits
    assert safe_to_pick(ws, bits, at((0, 0)), at((1, 1)), (), ())
    assert not safe_to_pick(ws, bits, at((0, 1)), at((1, 1)), (), ())


def test_tiles_being_picked_must_stay_attached():
    # (0, 0) is being picked: it hangs on (0, 1), which may then not go.
    problem, ws, at = setup()
    walkable = problem.start.bits & ~(1 << at((0, 0)))
    being_picked = (at((0, 0)),)
    assert not safe_to_pick(ws, walkable, at((0, 1)), at((1, 2)), being_picked, ())
    assert safe_to_pick(ws, walkable, at((0, 3)), at((1, 2)), being_picked, ())


def test_every_tile_in_flight_keeps_a_tile_beside_its_dropoff():
    # A tile in flight lands on (1, 0), beside (0, 0) only: (0, 0) may not go too.
    problem, ws, at = setup()
    bits = problem.start.bits
    assert not safe_to_pick(ws, bits, at((0, 0)), at((1, 2)), (), (at((1, 0)),))
    assert safe_to_pick(ws, bits, at((0, 3)), at((1, 2)), (), (at((1, 0)),))


def test_a_dropoff_may_hang_on_the_dropoff_of_a_tile_in_flight():
    # Picking (0, 0) leaves (1, 0) touching only (1, 1), where a tile in flight lands first
    # (the next tile of a crawling structure lands next to the last one): the pick need not
    # wait for that tile to be down, only the place does.
    problem, ws, at = setup()
    bits = problem.start.bits
    assert safe_to_pick(ws, bits, at((0, 0)), at((1, 0)), (), (at((1, 1)),))
    assert not safe_to_pick(ws, bits, at((0, 0)), at((1, 0)), (), ())
    # A tile in flight to (1, 0) hangs on the new dropoff (1, 1) in turn.
    assert safe_to_pick(ws, bits, at((0, 0)), at((1, 1)), (), (at((1, 0)),))


def test_knowing_the_walkable_tiles_are_one_piece_changes_no_verdict():
    # With ``connected`` a look round the pickup may settle a pick without a search: on the
    # start of every paper map, each tile's verdict is the same either way.
    verdicts = []
    for number in range(1, 6):
        problem = Problem.from_map(read_map(PAPER / f"map{number}.map"))
        ws, config = problem.workspace, problem.start
        boundary = config.boundary()
        for i, cell in enumerate(config.cells):
            dropoff = boundary[i % len(boundary)]
            searched = safe_to_pick(ws, config.bits, cell, dropoff, (), ())
            assert safe_to_pick(ws, config.bits, cell, dropoff, (), (), connected=True) == searched
            verdicts.append(searched)
    assert any(verdicts) and not all(verdicts)


def test_moves_valid_in_order():
    problem, _, at = setup()
    first, second = Move(at((0, 0)), at((1, 1))), Move(at((1, 1)), at((1, 3)))
    assert valid_in_order(problem.start, [first])
    assert not valid_in_order(problem.start, [second])
    assert valid_in_order(problem.start, [first, second])
    assert not valid_in_order(problem.start, [second, first])


def test_order_allows_a_task_once_its_tile_is_there_and_its_dropoff_is_free():
    task = Task(1, pickup=5, dropoff=7, waits_for=0)
    assert not order_allows(task, [False, False], ())
    assert order_allows(task, [True, False], ())
    assert not order_allows(task, [True, False], (7,))
    assert order_allows(Task(0, 5, 7), [False], ())
