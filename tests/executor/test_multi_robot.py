"""Several robots: concurrency where it is safe, waiting in corridors, refusals before any tick,
and BLOCKED when the structure leaves no room for robots to get past each other, not even by
a relay (test_relays.py)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import pytest
from tilebots.executor import descent
from tilebots.executor.core.metrics import measure
from tilebots.executor.core.records import SchedulingStatus
from tilebots.executor.planning import plan_schedule
from tilebots.executor.results import ExecutionStatus
from tilebots.executor.scheduler.settings import SchedulerSettings
from tilebots.executor.settings import ExecutionSettings
from tilebots.planner.termination import Progress, StopReason, Termination
from tilebots.robots.model import Action, ActionKind, Durations

from tests.conftest import make_problem
from tests.executor.checker import problems_of
from tests.executor.helpers import WIDE, moves
from tests.executor.instances import block_instance

# Two rooms joined by a one-tile corridor; tiles go from the left room to the right one.
ROOMS = """
sss####bbb
ssbbbbbbbb
sss####bbb
#######ggg
#######ggg
#######.gg
"""


def execute_ok(problem, plan, robots, **kwargs):
    result = plan_schedule(problem, plan, ExecutionSettings(robots=robots, **kwargs))
    assert result.status is ExecutionStatus.FINISHED, result.message
    assert problems_of(problem, result.schedule) == []
    return result


def carrying_ticks(result) -> list[int]:
    """How many robots carry a tile at the end of each tick."""
    carrying = [False] * result.schedule.robots
    counts = []
    for tick in result.schedule.ticks:
        for action in tick:
            if action.kind is ActionKind.PICK:
                carrying[action.robot] = True
            elif action.kind is ActionKind.PLACE:
                carrying[action.robot] = False
        counts.append(sum(carrying))
    return counts


def test_two_robots_carry_at_once_and_halve_the_makespan():
    problem = make_problem(WIDE)
    plan = moves(problem, ((0, 1), (0, 0)), ((0, 10), (0, 11)))
    single = execute_ok(problem, plan, 1)
    double = execute_ok(problem, plan, 2, compare_single=True)
    assert max(carrying_ticks(double)) == 2
    assert double.schedule.makespan <= single.schedule.makespan / 2
    assert double.metrics.speedup == single.schedule.makespan / double.schedule.makespan


def test_robots_wait_for_each_other_at_a_corridor():
    problem = make_problem(ROOMS)
    left = sorted(
        ((r, c) for r in (0, 1, 2) for c in (0, 1, 2) if (r, c) != (1, 2)), key=lambda x: x[1]
    )
    right = [(r, c) for r in (3, 4, 5) for c in (7, 8, 9) if (r, c) != (5, 7)]
    plan = moves(problem, *zip(left, right, strict=True))
    single = execute_ok(problem, plan, 1)
    for robots in (2, 3, 4):
        result = execute_ok(problem, plan, robots)
        assert result.schedule.makespan < single.schedule.makespan


def test_a_line_of_tiles_crossed_end_to_end_blocks_two_robots():
    # The structure is a path; the carried tile goes from one end to the other, and the
    # second robot has nowhere to step aside, nor is there a free cell beside the line for a
    # relay (test_relays.py): no schedule exists for two robots.
    problem = make_problem("sbbbbg")
    plan = moves(problem, ((0, 0), (0, 5)))
    assert execute_ok(problem, plan, 1).schedule.makespan == 5  # pick, 3 steps, place
    blocked = plan_schedule(problem, plan, ExecutionSettings(robots=2))
    assert blocked.status is ExecutionStatus.BLOCKED and blocked.schedule is None
    assert blocked.message == (
        "2 robots cannot carry out move 0 (pickup [0, 0], dropoff [0, 5]): no schedule exists "
        "for this plan with 2 robots: the joint search explored every state (26); use fewer "
        "robots"
    )


def test_one_acting_robot_at_a_time_is_valid_and_deterministic():
    problem, plan = block_instance(3)
    sequential = SchedulerSettings(max_active=1)
    first = execute_ok(problem, plan, 3, scheduler=sequential)
    again = execute_ok(problem, plan, 3, scheduler=sequential)
    assert first.schedule == again.schedule
    assert max(carrying_ticks(first)) == 1


@pytest.mark.parametrize("robots", [2, 3, 4])
def test_no_target_swapping_still_finishes(robots):
    problem, plan = block_instance(7)
    settings = SchedulerSettings(swap_targets=False)
    result = execute_ok(problem, plan, robots, scheduler=settings)
    assert result.schedule.robots == robots


@pytest.mark.parametrize("seed", range(4))
def test_longer_actions_keep_every_rule(seed):
    problem, plan = block_instance(seed)
    durations = Durations(move=2, pick=3, place=1)
    for robots in (2, 3):
        result = plan_schedule(problem, plan, ExecutionSettings(robots=robots, durations=durations))
        # Every one of these block instances finishes with 2 and 3 robots.
        assert result.status is ExecutionStatus.FINISHED, result.message
        assert problems_of(problem, result.schedule) == []
        # Every pick waits its first two ticks, busy: not counted as waiting.
        metrics = measure(result.schedule, durations)
        picks = sum(r.picks for r in metrics.robots)
        assert picks == len(plan.moves) + result.relays
        all_waits = sum(a.kind is ActionKind.WAIT for t in result.schedule.ticks for a in t)
        assert metrics.waiting <= all_waits - 2 * picks


def test_a_schedule_that_breaks_a_rule_is_never_handed_out(monkeypatch):
    # Simulate a scheduler bug in concurrent attempts: the rules' check catches it and
    # the executor falls back to one robot acting at a time.
    problem = make_problem(WIDE)
    plan = moves(problem, ((0, 1), (0, 0)), ((0, 10), (0, 11)))

    class Faulty(descent.Scheduler):
        def run(self):
            scheduling = super().run()
            if self.most_active == 1:
                return scheduling
            broken = (tuple(Action(a.robot, ActionKind.MOVE, (5, 5)) for a in scheduling.ticks[0]),)
            return replace(scheduling, ticks=broken + scheduling.ticks[1:])

    monkeypatch.setattr(descent, "Scheduler", Faulty)
    result = execute_ok(problem, plan, 2)
    assert max(carrying_ticks(result)) == 1


def test_the_speed_up_baseline_is_the_one_robot_run():
    for seed in range(3):
        problem, plan = block_instance(seed)
        several = plan_schedule(problem, plan, ExecutionSettings(robots=3, compare_single=True))
        alone = plan_schedule(problem, plan, ExecutionSettings(robots=1))
        assert several.finished and alone.finished
        assert several.metrics.single_robot_makespan == alone.schedule.makespan
        assert several.metrics.speedup == alone.schedule.makespan / several.schedule.makespan


def test_a_spent_time_budget_stops_the_portfolio_early_but_still_finishes():
    problem, plan = block_instance(2)
    full = execute_ok(problem, plan, 4)
    hurried = execute_ok(problem, plan, 4, time_budget=0.0)
    assert hurried.attempts < full.attempts
    assert hurried.schedule.makespan >= full.schedule.makespan


@dataclass(frozen=True)
class FakeTimeLimit(Termination):
    """A time limit of ``seconds`` on a clock the test moves (``now[0]``)."""

    seconds: float
    now: list[float] = field(compare=False)

    def reason(self, progress: Progress) -> StopReason | None:
        return StopReason.TIME if self.now[0] >= self.seconds else None

    def remaining(self) -> float:
        return max(0.0, self.seconds - self.now[0])


def test_the_budget_starts_no_attempt_that_would_end_past_it(monkeypatch):
    # A fake clock: every schedule takes 400 s. The first finished four-robot schedule ends
    # at 400 f s; with a limit of 400 f + 200 s the clock alone would let another attempt
    # start, but it would end past the limit, so none does (the one-robot schedule, the
    # first of its kind, still runs). The termination is the caller's, on its own clock.
    problem, plan = block_instance(2)
    now = [0.0]
    runs: list[tuple[int, bool]] = []
    original = descent.Scheduler.run

    def slow(self):
        now[0] += 400.0
        result = original(self)
        runs.append((len(self.runners), result.status is SchedulingStatus.FINISHED))
        return result

    monkeypatch.setattr(descent.Scheduler, "run", slow)
    execute_ok(problem, plan, 4)
    first = runs.index((4, True)) + 1
    assert runs.count((4, True)) + runs.count((4, False)) > first  # more attempts without
    runs.clear()
    now[0] = 0.0
    limit = FakeTimeLimit(400.0 * first + 200.0, now)
    result = plan_schedule(problem, plan, ExecutionSettings(robots=4), limit)
    assert result.status is ExecutionStatus.FINISHED
    assert problems_of(problem, result.schedule) == []
    assert [finished for robots, finished in runs if robots == 4] == [False] * (first - 1) + [True]


def test_a_long_plan_stops_the_descent_at_a_schedule_without_a_stall(monkeypatch):
    # descent_moves=0 makes every plan long: the first schedule that finishes without a
    # fallback ends the descent, where the full descent goes on to fewer acting robots.
    original = descent.Scheduler.run
    runs: list[tuple[int, SchedulingStatus, int]] = []

    def logged(self):
        result = original(self)
        if len(self.runners) == 4:  # not the one-robot schedule, for parking
            runs.append((self.most_active, result.status, result.fallbacks))
        return result

    monkeypatch.setattr(descent.Scheduler, "run", logged)
    alone = dict(reorder_moves=0, eager_relay_moves=0, fewer_robots_moves=0, joint_budget=0)
    problem, plan = block_instance(2)
    full = execute_ok(problem, plan, 4, **alone)
    more = list(runs)
    runs.clear()
    short = execute_ok(problem, plan, 4, descent_moves=0, **alone)
    first = next(i for i, r in enumerate(runs) if r[1] is SchedulingStatus.FINISHED)
    assert runs[first][2] == 0 and len(runs) == first + 1 < len(more)
    assert runs == more[: first + 1] and short.schedule.makespan >= full.schedule.makespan
