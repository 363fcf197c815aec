"""The lower bounds on the makespan: the work of the moves with their geodesic carries, the
walks to the pickups shared among the robots, the chain of moves that wait for each other's
tile; no schedule beats them, and the exact joint search meets them where they are tight."""

from __future__ import annotations

from math import comb

from tilebots.bench.bounds import former_bound
from tilebots.executor.core import bounds
from tilebots.executor.core.bounds import (
    anchor_distances,
    makespan_bound,
    move_work,
    relayed_span,
    single_robot_bound,
)
from tilebots.executor.joint.search import JointStatus, joint_search, start_situation
from tilebots.executor.planning import plan_schedule
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.move import Move
from tilebots.planner.workspace import UNREACHABLE, Workspace
from tilebots.robots.model import Durations

from tests.conftest import make_problem
from tests.executor.instances import block_instance, corridor_instance, random_instance


def test_work_chain_and_value():
    problem = make_problem("sbbbg.")
    at, ws = problem.workspace.index, problem.workspace
    first, second = Move(at((0, 0)), at((0, 4))), Move(at((0, 4)), at((0, 5)))
    assert move_work(ws, first, Durations()) == 1 + 1 + 2
    assert move_work(ws, first, Durations(move=2, pick=3, place=1)) == 3 + 1 + 4
    bound = makespan_bound(ws, (first, second), 2, Durations())
    # The second move's carrier stands beside (0, 4) and must get beside (0, 5), on (0, 4)
    # itself: one step, where |P - D|_1 - 2 says none. Tiles are identical, so the tile
    # picked at (0, 0) on tick 1 might be the one placed on (0, 5), 3 steps on: tick 5, no
    # earlier than the second move's pick (a tick after the first place, tick 4 at the
    # earliest).
    assert (bound.work, bound.chain, bound.value) == (4 + 3, 5, 5)
    assert bound.gap(10) == 1.0


def test_carries_go_round_obstacles():
    problem = make_problem("s#g\nbbb")
    at, ws = problem.workspace.index, problem.workspace
    move = Move(at((0, 0)), at((0, 2)))
    # |P - D|_1 - 2 = 0; beside (0, 0) is only (1, 0), beside (0, 2) only (1, 2): 2 steps.
    bound = makespan_bound(ws, (move,), 1, Durations(), start_tiles=problem.start.cells)
    assert (bound.work, bound.walking, bound.chain, bound.value) == (4, 4, 4, 4)
    result = plan_schedule(problem, plan_of(move), ExecutionSettings(robots=1))
    assert result.metrics.makespan == 4 and result.metrics.bound.value == 4


def plan_of(*moves: Move):
    from tilebots.planner.plan import Plan

    return Plan(tuple(moves))


def test_two_robots_share_the_moves_and_dear_handovers_count_the_walks():
    problem = make_problem("gs....sg\nbbbbbbbb")
    at, ws = problem.workspace.index, problem.workspace
    moves = (Move(at((0, 1)), at((0, 0))), Move(at((0, 6)), at((0, 7))))
    tiles = problem.start.cells
    # Each move: pick, one step, place (3 ticks, a start tile beside its pickup).
    alone = makespan_bound(ws, moves, 1, Durations(), start_tiles=tiles)
    assert (alone.work, alone.walking, alone.chain, alone.value) == (6, 6, 3, 6)
    pair = makespan_bound(ws, moves, 2, Durations(), start_tiles=tiles)
    assert (pair.walking, pair.value) == (6, 3)
    one = plan_schedule(problem, plan_of(*moves), ExecutionSettings(robots=1))
    two = plan_schedule(problem, plan_of(*moves), ExecutionSettings(robots=2))
    assert one.metrics.makespan >= 6 and two.metrics.makespan == 3 == two.metrics.bound.value
    # Picks and places of 2 ticks make relays (4 ticks) dearer than the 4 steps one saves, so
    # the walks to the pickups count: one from a start (0), one from beside a dropoff (1: a
    # robot beside (0, 7) steps beside (0, 6); no order is assumed).
    dear = Durations(move=1, pick=2, place=2)
    slow = makespan_bound(ws, moves, 1, dear, start_tiles=tiles)
    assert (slow.work, slow.walking) == (2 * 4 + 2, 2 * 4 + 2 + 1)


def test_relays_are_allowed_for():
    unit, slow = Durations(), Durations(move=3, pick=1, place=1)
    assert relayed_span(5, unit) == 5 + 1
    # Moves of 3 ticks: a relay (a place, a pick a tick later: 2 ticks) skips 2 steps (6
    # ticks) or the last step (3 ticks): 3 relays and the place.
    assert relayed_span(5, slow) == 3 * 2 + 1


def optimum(problem, plan, robots: int, budget: int = 3_000) -> tuple[int | None, tuple]:
    """The shortest makespan of ``plan`` for ``robots`` robots with the moves started in plan
    order, proved by the joint search (``None``: out of its budget), and the starts it was
    proved for: any start tiles where there are few ways to choose them, else the first."""
    tiles = problem.start.cells
    anywhere = comb(len(tiles), robots) <= budget // 4
    roots = tiles if anywhere else None
    situation = start_situation(problem.start.bits, tiles[:robots], plan.moves)
    found = joint_search(problem.workspace, situation, budget=budget, starts=roots)
    best = None
    while found.status is JointStatus.FOUND and (best is None or len(found.ticks) < best):
        best = len(found.ticks)
        found = joint_search(
            problem.workspace, situation, budget=budget, starts=roots, shorter_than=best
        )
    proved = found.status is JointStatus.NONE or best == 0
    return (best if proved else None), (() if anywhere else tiles[:robots])


def test_the_exact_joint_search_never_beats_the_bound_and_meets_it_where_tight():
    problem = make_problem("gs....sg\nbbbbbbbb")
    at = problem.workspace.index
    plan = plan_of(Move(at((0, 1)), at((0, 0))), Move(at((0, 6)), at((0, 7))))
    assert optimum(problem, plan, 2)[0] == 3
    proved = tight = 0
    instances = [random_instance(seed, moves=4) for seed in range(40)]
    instances += [corridor_instance(seed, moves=5) for seed in range(24)]
    for problem, plan in instances:
        for robots in (1, 2, 3):
            if robots >= problem.n:
                continue
            best, starts = optimum(problem, plan, robots)
            if best is None:
                continue
            bound = makespan_bound(
                problem.workspace, plan.moves, robots, Durations(), starts=starts,
                start_tiles=problem.start.cells, ordered=True,
            ).value  # fmt: skip
            proved += 1
            assert bound <= best, (problem.name, robots)
            tight += bound == best
    assert proved >= 100 and tight >= 3
    # The former bound (|P - D|_1 - 2 carries of the plan's own pairs, chains of whole moves)
    # was above what the joint search proves here: 2 robots carry out these 5 moves in 13
    # ticks (the tiles being identical, a carrier may place on any dropoff in flight).
    problem, plan = corridor_instance(19, moves=5)
    assert optimum(problem, plan, 2)[0] == 13
    assert former_bound(problem.workspace, plan.moves, 2) == 24
    now = makespan_bound(
        problem.workspace, plan.moves, 2, Durations(), start_tiles=problem.start.cells
    )
    assert now.value <= 13


def test_no_schedule_beats_the_bound():
    for seed in range(4):
        problem, plan = block_instance(seed)
        for robots in (1, 2, 3):
            result = plan_schedule(problem, plan, ExecutionSettings(robots=robots))
            metrics = result.metrics
            assert metrics.bound is not None and metrics.bound.robots == robots
            assert metrics.makespan >= metrics.bound.value and metrics.gap >= 0


def test_slow_moves_and_picks_keep_the_bound_below_the_schedules():
    slow = Durations(move=3, pick=2, place=1)
    for seed in range(5):
        problem, plan = random_instance(seed)
        for robots in (1, 2, 3):
            if robots >= problem.n:
                continue
            result = plan_schedule(problem, plan, ExecutionSettings(robots=robots, durations=slow))
            if result.metrics is not None:
                assert result.metrics.makespan >= result.metrics.bound.value, (seed, robots)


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
        assert result.schedule.makespan >= bound


def test_the_searches_in_batches_give_the_steps_of_one_search(monkeypatch):
    ws = Workspace(3, 5, {(0, 1), (1, 2)})
    at = ws.index
    anchors, origins = (at((0, 0)), at((0, 2)), at((2, 4))), (at((1, 0)), at((2, 2)))
    whole = anchor_distances(ws, anchors, origins)
    # Beside (0, 0) is only (1, 0), beside (0, 2) only (0, 3): round both walls, 6 steps; to
    # beside (2, 4), (1, 4) or (2, 3), 4; from (0, 3) to (1, 4), 2.
    assert whole.beside.tolist() == [[0, 6, 4], [6, 0, 2], [4, 2, 0]]
    # To the origins (1, 0) and (2, 2): from (1, 0) 0 and 3, from (0, 3) 6 and 3, from
    # beside (2, 4) 4 and 1.
    assert whole.origins.tolist() == [[0, 3], [6, 3], [4, 1]]
    # One anchor per batch: entry for entry the same.
    monkeypatch.setattr(bounds, "ANCHOR_BATCH", 1)
    monkeypatch.setattr(bounds, "_last", [])
    batched = anchor_distances(ws, anchors, origins)
    assert batched is not whole
    assert batched.beside.tolist() == whole.beside.tolist()
    assert batched.origins.tolist() == whole.origins.tolist()
    # Only the nearest origin: one column.
    nearest = anchor_distances(ws, anchors, origins, each=False)
    assert nearest.origins.tolist() == [[0], [3], [1]]
    # Walled off: (0, 0) has no free neighbour, so nothing leads from beside it.
    cut = anchor_distances(Workspace(1, 3, {(0, 1)}), (0, 2), (0,))
    assert cut.beside.tolist() == [[UNREACHABLE] * 2] * 2
    assert cut.origins.tolist() == [[UNREACHABLE]] * 2


def test_the_distances_of_one_set_of_cells_are_worked_out_once():
    open_map, walled = Workspace(2, 6, set()), Workspace(2, 6, {(1, 3)})
    at = open_map.index
    moves = (Move(at((0, 0)), at((0, 4))), Move(at((1, 0)), at((1, 5))))
    tiles, robots = (at((0, 0)), at((1, 0))), (at((0, 2)), at((1, 2)))
    bound = makespan_bound(open_map, moves, 2, Durations(), start_tiles=tiles)
    known = bounds._last[0]
    # The carries pair (0, 0) with (0, 4), 2 steps, and (1, 0) with (1, 5), 3 steps.
    assert (bound.work, bound.chain) == (2 * 2 + 2 + 3, 5)
    turned = makespan_bound(open_map, moves[::-1], 2, Durations(), start_tiles=tiles)
    assert bounds._last[0] is known and turned == bound
    # Other origins or another map are other distances: worked out again.
    given = makespan_bound(open_map, moves, 2, Durations(), starts=robots)
    assert bounds._last[0] is not known and (given.work, given.chain) == (9, 6)
    # The wall at (1, 3) makes (1, 0) to (1, 5) 5 steps: (1, 0) pairs with (0, 4), 3 steps,
    # and (0, 0) with (1, 5), 4.
    far = makespan_bound(walled, moves, 2, Durations(), start_tiles=tiles)
    assert bounds._last[0].workspace is walled and far.work == 2 * 2 + 3 + 4
