"""Long plans in segments (executor/segments.py): the segments join up into one schedule that
the independent checker accepts and that ends in the goal, the same whatever the number of
worker processes; a worker that dies or raises only costs time; the workers are reaped when
this process fails; a walk between segments that cannot be found gives the one-piece
schedule."""

from __future__ import annotations

import multiprocessing
import os
import select
import signal
import subprocess
import sys
import threading

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tilebots.executor import segments, workers
from tilebots.executor.planning import plan_schedule
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.segments import walk_between
from tilebots.executor.settings import ExecutionSettings
from tilebots.executor.workers import run_side_by_side
from tilebots.planner.configuration import Configuration
from tilebots.planner.validator import validate_plan
from tilebots.robots.model import ActionKind

from tests.conftest import make_problem
from tests.executor.checker import problems_of
from tests.executor.instances import block_instance, rooms_instance

# A strip two tiles wide: robots pass each other on it.
STRIP = """
bbbbbbbbbbbb
bbbbbbbbbbbb
"""

# A junction at (1, 1) with dead ends around it: a robot on the junction bars the others.
JUNCTION = """
.b..
bbb.
.b..
.bbb
"""


def segmented(problem, plan, robots: int, workers: int, size: int = 8, **more):
    settings = ExecutionSettings(robots=robots, segment_moves=size, workers=workers, **more)
    return plan_schedule(problem, plan, settings)


def test_a_long_plan_is_scheduled_in_segments_that_join_up():
    problem, plan = block_instance(3, moves=24)
    result = segmented(problem, plan, 3, 2)
    assert result.status is ExecutionStatus.FINISHED, result.message
    assert result.segments == 3  # 24 moves in segments of at most 8
    assert problems_of(problem, result.schedule) == []
    # The order the robots used, segment after segment: a valid plan to the goal.
    assert validate_plan(problem, result.executed).valid
    assert sorted(map(str, result.executed.moves)) == sorted(map(str, plan.moves))
    assert result.metrics.bound.value <= result.schedule.makespan


def test_the_schedule_is_the_same_with_any_number_of_workers():
    problem, plan = block_instance(3, moves=24)
    alone = segmented(problem, plan, 3, 1)
    for count in (2, 3):
        other = segmented(problem, plan, 3, count)
        assert other.schedule.ticks == alone.schedule.ticks
        assert other.assignments == alone.assignments
        assert other.executed == alone.executed
    assert multiprocessing.active_children() == []


@settings(max_examples=6, deadline=None, derandomize=True, database=None)
@given(maker=st.sampled_from([block_instance, rooms_instance]), seed=st.integers(0, 10**6))
def test_segmented_schedules_pass_the_checker_for_two_to_four_robots(maker, seed):
    problem, plan = maker(seed, moves=18)
    joined = 0
    for robots in range(2, min(problem.n - 1, 4) + 1):
        # Neither the portfolio nor the joint search where the robots block each other:
        # they are the dear part here, and the property test covers them without segments.
        result = segmented(problem, plan, robots, 2, size=6, portfolio=False, joint_budget=0)
        if result.status is ExecutionStatus.BLOCKED:
            continue
        joined += result.segments == 3
        assert result.status is ExecutionStatus.FINISHED, result.message
        assert problems_of(problem, result.schedule) == []
        assert validate_plan(problem, result.executed).valid
    assert joined  # the segments joined up for some robot count


def schedule_ticks(problem, plan) -> tuple:
    """The segmented schedule's ticks, asking for two workers (run in a pool's worker)."""
    return segmented(problem, plan, 3, 2).schedule.ticks


def test_a_pool_worker_which_may_have_no_children_schedules_the_segments_itself():
    problem, plan = block_instance(3, moves=24)
    alone = segmented(problem, plan, 3, 1)
    with multiprocessing.get_context("fork").Pool(1) as pool:  # daemonic workers
        ticks = pool.apply(schedule_ticks, (problem, plan))
    assert ticks == alone.schedule.ticks


def test_a_worker_that_dies_costs_only_time(monkeypatch):
    problem, plan = block_instance(3, moves=24)
    alone = segmented(problem, plan, 3, 1)
    monkeypatch.setattr(workers, "_work", lambda *args: os._exit(3))  # dies at once
    other = segmented(problem, plan, 3, 2)
    assert other.schedule.ticks == alone.schedule.ticks
    assert multiprocessing.active_children() == []


def test_a_job_that_raises_in_a_worker_is_run_here():
    here = os.getpid()

    def job(value: int):
        def run() -> int:
            if os.getpid() != here:
                raise RuntimeError("only in a worker")
            return value

        return run

    assert run_side_by_side([job(i) for i in range(5)], 2) == [0, 1, 2, 3, 4]
    assert multiprocessing.active_children() == []


def test_the_workers_are_reaped_when_this_process_fails():
    here = os.getpid()

    def job() -> None:
        if os.getpid() == here:
            raise ValueError("this process fails")
        threading.Event().wait()  # a worker that would never end by itself

    with pytest.raises(ValueError, match="this process fails"):
        run_side_by_side([job, job], 2)
    assert multiprocessing.active_children() == []


# A process that runs two blocking jobs side by side, its worker saying its pid when it
# starts; with "raise" its own job raises under the CLI's signal handlers instead.
SIDE_BY_SIDE = """
import os, sys, threading
from tilebots.bridge.cli.stopping import Stopped, handling_signals
from tilebots.executor.workers import run_side_by_side
here = os.getpid()
def job():
    if os.getpid() != here:
        print(os.getpid(), flush=True)
    elif sys.argv[1] == "raise":
        sys.stdin.readline()  # the test has read the worker's pid
        raise ValueError("this process fails")
    threading.Event().wait()
try:
    with handling_signals():
        run_side_by_side([job, job], 2)
except ValueError:
    print("failed", flush=True)
except Stopped as stop:  # as the CLI ends on a signal
    sys.exit(stop.status)
"""


def side_by_side(tmp_path, mode: str) -> tuple[subprocess.Popen, int]:
    script = tmp_path / "side_by_side.py"
    script.write_text(SIDE_BY_SIDE)
    process = subprocess.Popen(
        [sys.executable, str(script), mode],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )
    assert process.stdout is not None
    return process, int(process.stdout.readline())


def gone(pid: int, seconds: float = 30) -> bool:
    """Whether process ``pid`` ends within ``seconds`` (waiting on its pidfd, readable once
    it has ended); one left behind is killed, so the test fails but leaves nothing."""
    try:
        watch = os.pidfd_open(pid)
    except ProcessLookupError:
        return True
    try:
        if select.select([watch], [], [], seconds)[0]:
            return True
        signal.pidfd_send_signal(watch, signal.SIGKILL)
        return False
    finally:
        os.close(watch)


def test_ctrl_c_to_the_process_group_stops_and_reaps_the_workers(tmp_path):
    process, worker = side_by_side(tmp_path, "wait")
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=30)
    assert process.returncode == 130
    assert stderr == ""  # no traceback, from this process or its worker
    assert gone(worker)


def test_a_worker_ends_with_its_parent_killed(tmp_path):
    process, worker = side_by_side(tmp_path, "wait")
    watch = os.pidfd_open(worker)  # before the parent dies: the worker's pid stays its own
    try:
        process.kill()  # no cleanup at all in the parent
        process.wait(timeout=30)
        ended = bool(select.select([watch], [], [], 30)[0])
        if not ended:
            signal.pidfd_send_signal(watch, signal.SIGKILL)
    finally:
        os.close(watch)
        for stream in (process.stdin, process.stdout, process.stderr):
            stream.close()
    assert ended


def test_a_worker_stopped_under_the_cli_signal_handlers_ends_quietly(tmp_path):
    process, worker = side_by_side(tmp_path, "raise")
    stdout, stderr = process.communicate("go\n", timeout=30)
    assert process.returncode == 0
    assert stdout == "failed\n"
    assert "Traceback" not in stderr and stderr == ""
    assert gone(worker)


def test_a_walk_between_segments_that_is_not_found_gives_the_one_piece_schedule(monkeypatch):
    problem, plan = block_instance(3, moves=24)
    whole = plan_schedule(problem, plan, ExecutionSettings(robots=3, segment_moves=0))
    monkeypatch.setattr(segments, "walk_between", lambda *args: None)
    result = segmented(problem, plan, 3, 2)
    assert result.segments == 1
    assert result.schedule.ticks == whole.schedule.ticks


def walked(problem, ends, starts) -> tuple[list, list[int], dict[int, tuple[int, int]]]:
    """The walk between two segments from ``ends`` to ``starts`` (cells) over all the
    tiles, checked tick by tick for two robots on one cell; where each robot ends."""
    ws = problem.workspace
    config = Configuration.from_cells(ws, problem.start.cells)
    index = [ws.index(cell) for cell in ends], [ws.index(cell) for cell in starts]
    walk = walk_between(problem, config, *map(tuple, index), ExecutionSettings(robots=len(ends)))
    assert walk is not None
    steps, robot_of = walk
    cells = dict(enumerate(ends))
    for tick in steps:
        for action in tick:
            if action.kind is ActionKind.MOVE:
                cells[action.robot] = action.cell
        assert len(set(cells.values())) == len(cells)
    return steps, robot_of, cells


def test_the_robots_walk_to_the_next_starts_nearest_first_without_meeting():
    problem = make_problem(STRIP)
    steps, robot_of, cells = walked(problem, ((0, 0), (1, 4)), ((1, 8), (0, 2)))
    # Least walking in all: robot 0 (at (0, 0)) takes the start (0, 2), 2 steps, and robot
    # 1 (at (1, 4)) the start (1, 8), 4 steps, rather than 9 + 3.
    assert robot_of == [1, 0]
    assert cells == {0: (0, 2), 1: (1, 8)}
    assert len(steps) == 4  # the longer walk, not held up


def test_a_robot_on_a_start_that_bars_the_way_walks_on_to_the_other_start():
    problem = make_problem(JUNCTION)
    # Robot 0 stands on the start (1, 1), the only way out of robot 1's dead end: staying
    # there (as little walking in all as the other way) leaves robot 1 no way.
    steps, robot_of, cells = walked(problem, ((1, 1), (1, 2)), ((1, 1), (3, 2)))
    assert robot_of == [1, 0]
    assert cells == {0: (3, 2), 1: (1, 1)}
    assert len(steps) == 3
