"""The joint search at a stall (executor/joint/rescue.py): over the robots involved, the rest
frozen, widened only when that finds nothing; the same schedule every time; a search over
every robot still behind any proof. Every schedule passes the independent checker."""

from __future__ import annotations

from tilebots.executor.core.records import SchedulingStatus
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.joint.rescue import MOST_ROBOTS, involved, rescue
from tilebots.executor.joint.search import JointStatus, Situation, joint_search, start_situation
from tilebots.executor.scheduler.loop import Scheduler
from tilebots.executor.scheduler.settings import SchedulerSettings
from tilebots.executor.scheduler.stalls import StallHook
from tilebots.planner.validator import validate_plan

from tests.conftest import make_problem
from tests.executor.checker import problems_of
from tests.executor.helpers import LINE_MOVES, moves

# The line crossed by carriers of test_joint.py (helpers.LINE), with a one-tile arm at its
# far end: the third robot stands on the arm, far from the two that get in each other's way
# at the other end.
ARM = """
######b#
sbbbbbbg
sb####.g
"""
ARM_MOVES = tuple(((p[0] + 1, p[1]), (d[0] + 1, d[1])) for p, d in LINE_MOVES)
ARM_STARTS = ((1, 0), (2, 0), (0, 6))


def arm_instance():
    problem = make_problem(ARM)
    plan = moves(problem, *ARM_MOVES)
    starts = tuple(problem.workspace.index(cell) for cell in ARM_STARTS)
    return problem, plan, starts


Searched = tuple[Situation, int, frozenset[int], JointStatus]
"""A stall's joint search: the situation, the moves to start, the frozen robots, the outcome."""


def recording_rescue(searches: list[Searched]) -> StallHook:
    """The stall hook :func:`rescue`, with every joint search it runs recorded in
    ``searches`` (those of the schedulers it carries on with too: they get the same hook)."""

    def recording(workspace, situation, *args, **kwargs):
        found = joint_search(workspace, situation, *args, **kwargs)
        searches.append((situation, kwargs["until"], kwargs["frozen"], found.status))
        return found

    return lambda stall: rescue(stall, search=recording)


def test_a_stall_is_solved_by_the_two_robots_involved_with_the_third_frozen():
    problem, plan, starts = arm_instance()
    alone = Scheduler(problem, plan.moves, starts, settings=SchedulerSettings(stall_search=0))
    assert alone.run().status is SchedulingStatus.BLOCKED  # the scheduler by itself gives up
    searches: list[Searched] = []
    rescued = Scheduler(problem, plan.moves, starts, on_stall=recording_rescue(searches)).run()
    assert rescued.status is SchedulingStatus.FINISHED
    assert rescued.rescues >= 1 and rescued.fallbacks == 0
    # The first search found it, with the robot on the arm frozen: no wider search ran.
    assert searches[0][2:] == (frozenset({2}), JointStatus.FOUND)
    cells = tuple(problem.workspace.cell(c) for c in starts)
    assert problems_of(problem, Schedule(problem.name, cells, rescued.ticks)) == []
    executed = type(plan)(tuple(plan.moves[i] for i in rescued.order))
    assert validate_plan(problem, executed).valid


def test_the_rescued_schedule_is_the_same_every_time():
    problem, plan, starts = arm_instance()
    first = Scheduler(problem, plan.moves, starts, on_stall=rescue).run()
    again = Scheduler(problem, plan.moves, starts, on_stall=rescue).run()
    assert first.status is SchedulingStatus.FINISHED and first == again


def test_the_robots_involved_are_those_with_work_and_those_on_their_ways():
    problem, plan, starts = arm_instance()
    situation = start_situation(problem.start.bits, starts, plan.moves)
    # Move 0 picks (1, 0): the robot on it and the one beside it, not the one on the arm;
    # widened, every robot.
    groups = involved(problem.workspace, situation, until=1)
    assert groups == (frozenset({0, 1}), frozenset({0, 1, 2}))
    assert involved(problem.workspace, situation, until=1) == groups


def test_the_cap_on_a_search_applies_to_the_robots_it_acts_with():
    # Eight robots on a long line: the groups stay within the cap, the others frozen.
    problem = make_problem("s" + "b" * 10 + "g")
    plan = moves(problem, ((0, 0), (0, 11)))
    starts = tuple(range(1, 9))
    situation = start_situation(problem.start.bits, starts, plan.moves)
    groups = involved(problem.workspace, situation, until=1)
    assert groups and all(len(group) <= MOST_ROBOTS for group in groups)
    assert 0 in groups[0]  # the robot beside the pickup


def test_stalls_after_a_fallback_are_searched_too_and_no_search_twice():
    # A line walled in with two robots has no schedule: every stall's search misses, the
    # second stall (after the fallback to one acting robot) is searched as well, and no
    # search runs twice with the same situation and robots.
    problem = make_problem("sbbbbg")
    plan = moves(problem, ((0, 0), (0, 5)))
    stalls: list[int] = []
    searches: list[Searched] = []
    recorded = recording_rescue(searches)

    def counting(stall):
        stalls.append(len(stall.ticks))
        return recorded(stall)

    result = Scheduler(problem, plan.moves, (1, 2), on_stall=counting).run()
    assert result.status is SchedulingStatus.BLOCKED and result.fallbacks == 1
    assert len(stalls) == SchedulerSettings().stall_search_misses == 2
    asked = [(situation, until, frozen) for situation, until, frozen, _ in searches]
    assert asked and len(set(asked)) == len(asked)
    assert all(status is not JointStatus.FOUND for *_, status in searches)
