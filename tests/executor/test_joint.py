"""The joint search (executor/joint/search.py): schedules where the scheduler alone blocks, proofs
that none exists, its budget, determinism, longer actions; every schedule passes the
independent checker."""

from __future__ import annotations

from dataclasses import replace

from tilebots.executor.core.records import SchedulingStatus
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.joint.rescue import MOST_ROBOTS, rescue
from tilebots.executor.joint.search import (
    JointStatus,
    joint_search,
    situation_after,
    start_situation,
)
from tilebots.executor.planning import plan_schedule
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.scheduler.loop import Scheduler
from tilebots.executor.scheduler.settings import SchedulerSettings
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.validator import validate_plan
from tilebots.robots.model import Durations

from tests.conftest import make_problem
from tests.executor.checker import problems_of
from tests.executor.helpers import (
    CRAMPED,
    CRAMPED_MOVES,
    LINE,
    LINE_MOVES,
    WIDE,
    moves,
    replayed,
)

NO_STALL_SEARCH = SchedulerSettings(stall_search=0)
# The scheduler by itself: no joint search, and no portfolio (whose parking, with pauses and
# exchanges, gets the cramped instance below through in 21 ticks on its own).
NO_JOINT = ExecutionSettings(joint_budget=0, scheduler=NO_STALL_SEARCH, portfolio=False)


def finished_jointly(text, pairs, robots):
    problem = make_problem(text)
    plan = moves(problem, *pairs)
    alone = plan_schedule(problem, plan, replace(NO_JOINT, robots=robots))
    assert alone.status is ExecutionStatus.BLOCKED  # the scheduler by itself gives up
    result = plan_schedule(problem, plan, ExecutionSettings(robots=robots))
    assert result.status is ExecutionStatus.FINISHED, result.message
    assert problems_of(problem, result.schedule) == []
    assert validate_plan(problem, result.executed).valid  # the order the moves ran in
    return result


def test_a_line_crossed_by_carriers_with_three_robots_on_it_finishes():
    result = finished_jointly(LINE, LINE_MOVES, 3)
    assert result.schedule.makespan <= 30


def test_idle_robots_stand_clear_of_the_only_tiles_beside_pickups_and_dropoffs():
    result = finished_jointly(CRAMPED, CRAMPED_MOVES, 3)
    assert result.relays == 0
    assert result.schedule.makespan <= 20


def test_at_a_stall_the_joint_search_gets_the_robots_past_each_other_before_any_fallback():
    problem = make_problem(LINE)
    plan = moves(problem, *LINE_MOVES)
    ws = problem.workspace
    starts = (0, 8, 9)
    alone = Scheduler(problem, plan.moves, starts, settings=NO_STALL_SEARCH).run()
    assert alone.status is SchedulingStatus.BLOCKED
    rescued = Scheduler(problem, plan.moves, starts, on_stall=rescue).run()
    assert rescued.status is SchedulingStatus.FINISHED
    assert rescued.rescues >= 1 and rescued.fallbacks == 0
    assert rescued.order == tuple(range(len(plan.moves)))
    cells = tuple(ws.cell(c) for c in starts)
    schedule = Schedule(problem.name, cells, rescued.ticks)
    assert problems_of(problem, schedule) == []
    assert {a.task for a in rescued.assignments} == set(range(len(plan.moves)))


def test_no_joint_search_without_a_stall():
    # Two jobs far apart: the scheduler never stalls, so its stall hook (the joint search) is
    # never asked, and the front door gives the schedule it gives with no joint search at all.
    problem = make_problem(WIDE)
    plan = moves(problem, ((0, 1), (0, 0)), ((0, 10), (0, 11)))
    result = plan_schedule(problem, plan, ExecutionSettings(robots=2))
    assert result.status is ExecutionStatus.FINISHED
    without = ExecutionSettings(robots=2, joint_budget=0, scheduler=NO_STALL_SEARCH)
    assert plan_schedule(problem, plan, without).schedule == result.schedule
    stalls = []

    def counting(stall):
        stalls.append(stall)
        return rescue(stall)

    starts = tuple(problem.workspace.index(cell) for cell in result.starts)
    scheduling = Scheduler(problem, plan.moves, starts, on_stall=counting).run()
    assert scheduling.status is SchedulingStatus.FINISHED
    assert stalls == [] and scheduling.rescues == 0


def test_a_line_walled_in_is_proven_to_have_no_schedule_for_two_robots():
    problem = make_problem("sbbbbg")
    plan = moves(problem, ((0, 0), (0, 5)))
    situation = start_situation(problem.start.bits, (1, 2), plan.moves)
    found = joint_search(problem.workspace, situation)
    assert found.status is JointStatus.NONE and found.ticks == ()
    result = plan_schedule(problem, plan, ExecutionSettings(robots=2))
    assert result.status is ExecutionStatus.BLOCKED
    assert "no schedule exists for this plan with 2 robots: the joint search explored" in (
        result.message
    )


def test_given_starts_are_kept_and_said_so():
    problem = make_problem("sbbbbg")
    plan = moves(problem, ((0, 0), (0, 5)))
    given = ExecutionSettings(robots=2, starts=((0, 1), (0, 2)))
    result = plan_schedule(problem, plan, given)
    assert result.status is ExecutionStatus.BLOCKED
    assert "with 2 robots from these starts: the joint search explored every state" in (
        result.message
    )


def test_a_spent_budget_is_reported_as_such():
    problem = make_problem(LINE)
    plan = moves(problem, *LINE_MOVES)
    settings = ExecutionSettings(robots=3, joint_budget=50, scheduler=NO_STALL_SEARCH)
    result = plan_schedule(problem, plan, settings)
    assert result.status is ExecutionStatus.BLOCKED and result.schedule is None
    assert result.message.startswith("3 robots cannot carry out move ")
    assert "the joint search budget of 50 states was exhausted" in result.message


def test_the_search_is_deterministic():
    problem = make_problem(CRAMPED)
    plan = moves(problem, *CRAMPED_MOVES)
    situation = start_situation(problem.start.bits, (0, 1, 8), plan.moves)
    first = joint_search(problem.workspace, situation)
    again = joint_search(problem.workspace, situation)
    assert first.status is JointStatus.FOUND
    assert first == again


def test_a_bound_on_the_ticks_cuts_the_search_and_keeps_the_schedules_below_it():
    problem = make_problem(CRAMPED)
    plan = moves(problem, *CRAMPED_MOVES)
    situation = start_situation(problem.start.bits, (0, 1, 8), plan.moves)
    free = joint_search(problem.workspace, situation)
    assert free.status is JointStatus.FOUND
    ticks = len(free.ticks)
    # A bound above the schedule keeps it, with no more states; at its length the search
    # runs dry: no schedule here is shorter than those 14 ticks (NONE: "none shorter").
    kept = joint_search(problem.workspace, situation, shorter_than=ticks + 1)
    assert (kept.status, kept.ticks, kept.starts) == (free.status, free.ticks, free.starts)
    assert kept.states <= free.states
    assert ticks == 14
    assert joint_search(problem.workspace, situation, shorter_than=ticks).status is JointStatus.NONE


def test_longer_actions_get_their_waits_before_them():
    problem = make_problem(CRAMPED)
    plan = moves(problem, *CRAMPED_MOVES)
    durations = Durations(move=1, pick=2, place=3)
    situation = start_situation(problem.start.bits, (0, 1, 8), plan.moves)
    found = joint_search(problem.workspace, situation, durations, budget=60_000)
    assert found.status is JointStatus.FOUND
    # Every rule, the independent checker, and each action after its d - 1 waits.
    replayed(problem, found, found.starts, durations)


def test_a_situation_midway_continues_to_the_goal():
    # Cut a found schedule after some ticks: the search from there finishes it again.
    problem = make_problem(LINE)
    plan = moves(problem, *LINE_MOVES)
    situation = start_situation(problem.start.bits, (0, 8, 9), plan.moves)
    whole = joint_search(problem.workspace, situation)
    assert whole.status is JointStatus.FOUND
    cut = len(whole.ticks) // 2
    ws = problem.workspace
    middle, started = situation_after(
        ws, problem.start.bits, (0, 8, 9), plan.moves, whole.ticks[:cut]
    )
    assert started == tuple(range(len(started)))  # the moves start in plan order
    rest = joint_search(ws, middle)
    assert rest.status is JointStatus.FOUND
    cells = tuple(ws.cell(c) for c in (0, 8, 9))
    schedule = Schedule(problem.name, cells, whole.ticks[:cut] + rest.ticks)
    assert problems_of(problem, schedule) == []


def test_a_spent_time_budget_ends_stalled_attempts_and_says_so():
    # A budget of 0 s is spent at once: every attempt that stalls ends there (no fallbacks),
    # and with the joint search off the message names the budget.
    problem = make_problem("sbbbbg")
    plan = moves(problem, ((0, 0), (0, 5)))
    settings = ExecutionSettings(robots=2, joint_budget=0, time_budget=0.0)
    result = plan_schedule(problem, plan, settings)
    assert result.status is ExecutionStatus.BLOCKED and result.fallbacks == 0
    assert "they stalled past the scheduling budget of 0 s" in result.message
    # Attempts that never stall are not cut: the same schedule as without a budget.
    wide = make_problem(CRAMPED)
    wide_plan = moves(wide, *CRAMPED_MOVES)
    timed = plan_schedule(wide, wide_plan, ExecutionSettings(robots=1, time_budget=0.0))
    untimed = plan_schedule(wide, wide_plan, ExecutionSettings(robots=1))
    assert timed.schedule is not None and timed.schedule == untimed.schedule


def test_no_joint_search_for_more_robots_than_it_can_branch_over():
    # Seven robots on eight tiles of a line: the search would branch over 5^7 choices a state.
    problem = make_problem("sbbbbbbbg")
    plan = moves(problem, ((0, 0), (0, 8)))
    settings = ExecutionSettings(robots=MOST_ROBOTS + 1, time_budget=0.0)
    result = plan_schedule(problem, plan, settings)
    assert result.status is ExecutionStatus.BLOCKED
    assert f"no joint search for more than {MOST_ROBOTS} robots" in result.message
