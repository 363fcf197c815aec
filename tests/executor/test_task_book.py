"""Task assignment: the nearest free robots take the next tasks, a robot on its way keeps its
task unless another is clearly closer, a task handed over is not given back, and tasks may
jump the plan's order only when the moves stay valid."""

from __future__ import annotations

from tilebots.executor.scheduler.ground import Ground
from tilebots.executor.scheduler.runners import Phase, Runner, stop
from tilebots.executor.scheduler.task_book import TaskBook
from tilebots.executor.search.walks import distances_to
from tilebots.planner.move import Move

from tests.conftest import make_problem

# A line of tiles with free cells below it.
LINE = """
bbbbbb
......
"""


def setup(*pairs):
    problem = make_problem(LINE)
    at = problem.workspace.index
    moves = [Move(at(p), at(d)) for p, d in pairs]
    return Ground(problem.start), TaskBook(moves), at


def runners_on(at, *cells):
    return [Runner(robot, at(cell)) for robot, cell in enumerate(cells)]


def assign(book, ground, runners, active=None, tick=1):
    book.assign(tick, runners, active or len(runners), ground, lambda r, t: stop(runners, r, t))


def test_the_nearest_robot_takes_the_first_task_and_the_next_one_the_second():
    ground, book, at = setup(((0, 0), (1, 1)), ((0, 5), (1, 4)))
    runners = runners_on(at, (0, 1), (0, 4))
    assign(book, ground, runners)
    assert [r.task for r in runners] == [0, 1]
    assert all(r.phase is Phase.FETCHING for r in runners)
    assert [(a.robot, a.task) for a in book.assignments] == [(0, 0), (1, 1)]


def test_fewer_acting_robots_leave_the_others_idle():
    ground, book, at = setup(((0, 0), (1, 1)), ((0, 5), (1, 4)))
    runners = runners_on(at, (0, 4), (0, 1))
    assign(book, ground, runners, active=1)
    assert [r.task for r in runners] == [None, 0]
    assert runners[0].phase is Phase.IDLE


def test_a_robot_on_its_way_keeps_its_task_unless_another_is_two_steps_closer():
    ground, book, at = setup(((0, 0), (1, 1)))
    runners = runners_on(at, (0, 2), (0, 1))
    runners[0].task, runners[0].phase = 0, Phase.FETCHING
    assign(book, ground, runners, active=1)
    assert [r.task for r in runners] == [0, None]  # one step closer is not enough
    runners[0].cell = at((0, 4))
    book.reassign = True
    assign(book, ground, runners, active=1)
    assert [r.task for r in runners] == [None, 0]


def test_a_task_handed_over_is_not_given_back():
    ground, book, at = setup(((0, 0), (1, 1)))
    runners = runners_on(at, (0, 1), (0, 3))
    runners[0].passed = 0
    assign(book, ground, runners, active=1)
    assert [r.task for r in runners] == [None, 0]


def test_commit_and_complete_move_the_front_of_the_plan():
    _, book, at = setup(((0, 0), (1, 1)), ((0, 5), (1, 4)), ((1, 1), (1, 2)))
    assert book.uncommitted(5) == [0, 1, 2] and book.tasks[2].waits_for == 0
    book.commit(1)
    assert book.next_pick == 0 and book.uncommitted(2) == [0, 2]
    book.commit(0)
    assert book.next_pick == 2
    assert book.upcoming_pickups(1) == {at((1, 1))}
    for index in range(3):
        book.complete(index)
    assert book.finished


def test_a_task_may_jump_the_order_only_when_the_moves_stay_valid():
    # Task 1 is independent of task 0; task 2 picks the tile task 0 puts down.
    ground, book, at = setup(((0, 0), (1, 1)), ((0, 5), (1, 4)), ((1, 1), (1, 2)))
    runners = runners_on(at, (0, 2))
    assert book.may_jump(book.tasks[1], ground, runners)
    assert not book.may_jump(book.tasks[2], ground, runners)
    # Only as many earlier tasks as there are robots may be jumped.
    assert not book.may_jump(book.tasks[2], ground, [])


def test_the_distances_to_a_pickup_kept_across_picks_and_places_are_the_fresh_ones():
    # Tile distances over the walkable tiles, the landing cells and the pickup, from the
    # pickup of the last task, while the first tasks' tiles are picked and placed.
    ground, book, at = setup(((0, 0), (1, 0)), ((0, 1), (1, 1)), ((0, 5), (1, 5)))
    pickup = book.tasks[2].pickup

    def fresh(landing):
        walkable = bytearray(ground.mask)
        for cell in (*landing, pickup):
            walkable[cell] = 1
        return distances_to(ground.workspace.neighbours, walkable, {pickup: 0}, 1)

    assert book._around(pickup, ground, []) == fresh([])
    for task in book.tasks[:2]:
        ground.begin_pick(task.pickup, task.index)
        assert book._around(pickup, ground, [task.dropoff]) == fresh([task.dropoff])
        ground.end_pick(task.pickup)
        ground.place(task.dropoff)
        assert book._around(pickup, ground, []) == fresh([])
    assert book._around(pickup, ground, [])[at((0, 2))] == 3
