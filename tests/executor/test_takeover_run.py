"""Runs that go on when a robot is lost, on the simulated fleet: dispatch, the lost robot's
work taken over, the survivors' schedule dispatched with the same fleet; every run's actions,
in the order they were done, replayed by the tick rules to the goal it reports, and its action
log by the rules at every instant; one numbering of the orders and events over the whole run;
one line where there is no way on."""

from __future__ import annotations

from tilebots.executor.check.instants import check_action_log
from tilebots.executor.check.replay import replay, world_of
from tilebots.executor.core.events import ActionDone, ActionSent, Finished, RunStatus
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.actionlog import ActionLog
from tilebots.executor.dispatch.delays import Delays, parse_delays
from tilebots.executor.dispatch.simulation import SimulatedFleet
from tilebots.executor.takeover_run import RunOutcome, dispatch_taking_over
from tilebots.robots.model import Action, ActionKind

from tests.executor.lost_robots import ROW, ROW_MOVES, ROW_STARTS, scheduled, settings_for


def run(lose_on=None, lose_at=None, seconds=None, robots=2):
    """A run of the ROW plan on the simulated fleet, a robot lost as given: the outcome,
    the events, the problem."""
    problem, schedule, order = scheduled(ROW, ROW_MOVES, (*ROW_STARTS, (2, 6))[:robots])
    extra = {} if seconds is None else {"seconds": seconds}
    fleet = SimulatedFleet(schedule.starts, lose_on=lose_on, lose_at=lose_at, **extra)
    events: list = []
    outcome = dispatch_taking_over(
        problem, schedule, order, fleet, [events.append], takeover=settings_for(robots)
    )
    return outcome, events, problem, schedule


def actions_done(events, robots: int) -> Schedule:
    """The actions in the order they were acknowledged done, one a tick: the run as the
    fleet carried it out, sequentially."""
    ticks = []
    for event in events:
        if isinstance(event, ActionDone):
            action = Action(event.robot, ActionKind(event.action), event.cell)
            ticks.append(
                tuple(action if r == event.robot else Action.wait(r) for r in range(robots))
            )
    return tuple(ticks)


def check_run(outcome, events, problem, schedule) -> None:
    """The actions done, in their order, replayed by the tick rules from the run's start to
    the goal the run reports; orders of every robot numbered 0, 1, 2, ... over the whole run,
    and the events numbered by one counter; no order to a lost robot after it was lost."""
    done = Schedule(problem.name, schedule.starts, actions_done(events, schedule.robots))
    replay(world_of(problem, schedule.starts), done, outcome.goal)
    # The action log of the whole run, at every instant, by the rules apart from the dispatcher.
    log = ActionLog()
    for event in events:
        log(event)
    tiles = [problem.workspace.cell(c) for c in problem.start.cells]
    assert check_action_log(log.text(), schedule.starts, tiles, outcome.goal) == []
    numbers = [e.number for e in events if isinstance(e, (ActionSent, ActionDone))]
    assert numbers == list(range(1, len(numbers) + 1))
    for robot in range(schedule.robots):
        sent = [e.sequence for e in events if isinstance(e, ActionSent) and e.robot == robot]
        assert sent == list(range(len(sent)))
    last = outcome.takeovers[-1].schedule if outcome.takeovers else None
    for lost in outcome.lost if last is not None else ():
        assert all(tick[lost].kind is ActionKind.WAIT for tick in last.ticks)
    finished = [e for e in events if isinstance(e, Finished)]
    assert len(finished) == 1 and finished[0].message == outcome.message


def test_the_other_robot_finishes_a_lost_robots_work():
    # Robot 0 lost on its way back from its first place, carrying nothing.
    outcome, events, problem, schedule = run(lose_on={0: 9})
    assert outcome.outcome is RunOutcome.FINISHED and outcome.lost == (0,)
    assert outcome.goal == {problem.workspace.cell(c) for c in problem.goal.cells}
    assert outcome.message.startswith("the goal configuration is reached (robot 0 lost at [1, 5]")
    assert "the 1 move left rescheduled for the other robot" in outcome.message
    # Robot 1 carried a tile when it took over: the dispatcher expected it to.
    (takeover,) = outcome.takeovers
    assert takeover.start is not None and takeover.start.carrying == (False, True)
    check_run(outcome, events, problem, schedule)


def test_a_lost_robot_off_the_goal_ends_the_run_on_another_goal_and_says_so():
    outcome, events, problem, schedule = run(lose_on={1: 0})
    assert outcome.outcome is RunOutcome.GOAL_CHANGED and not outcome.finished
    assert outcome.message.startswith(
        "the goal with the lost robot's tile kept is reached, not the plan's (robot 1 lost"
    )
    assert outcome.dropped == ((0, 8),)
    assert (0, 8) not in outcome.goal
    check_run(outcome, events, problem, schedule)


def test_a_robot_lost_carrying_stops_the_run_with_one_line_and_the_steps_done():
    outcome, events, _, _ = run(lose_on={0: 3})
    assert outcome.outcome is RunOutcome.STOPPED
    assert outcome.message == (
        "robot 0 lost at [1, 4] (or [1, 5], where it was moving): it carries a tile; no way "
        "on without it"
    )
    finished = [e for e in events if isinstance(e, Finished)]
    assert [(f.status, f.message) for f in finished] == [(RunStatus.ROBOT_FAILED, outcome.message)]
    # Robot 0 did its pick and two moves; the steps done are those acknowledged, no more.
    done = [e for e in events if isinstance(e, ActionDone)]
    assert [e.sequence for e in done if e.robot == 0] == [0, 1, 2]
    assert len(outcome.dispatched.done) == len(done)


def test_two_robots_lost_one_after_the_other_are_both_taken_over():
    delays = Delays(parse_delays("lognormal:0.5"), seed=3, robots=3)
    outcome, events, problem, schedule = run(
        lose_at={1: 2.5, 2: 8.5}, seconds=delays.seconds, robots=3
    )
    assert outcome.outcome in (RunOutcome.FINISHED, RunOutcome.GOAL_CHANGED), outcome.message
    assert [t.lost for t in outcome.takeovers] == [1, 2]
    check_run(outcome, events, problem, schedule)


def test_the_same_losses_and_delays_give_the_same_run():
    delays = Delays(parse_delays("lognormal:0.5,stops:5"), seed=7, robots=2)
    first, second = (run(lose_on={0: 9}, seconds=delays.seconds)[:2] for _ in range(2))
    assert first[0].message == second[0].message and first[0].goal == second[0].goal
    assert [t.schedule for t in first[0].takeovers] == [t.schedule for t in second[0].takeovers]
    assert first[1] == second[1]


def test_a_robot_lost_while_the_others_orders_finish_stands_fixed_too():
    # Robot 2 is lost while the dispatcher lets the orders in flight finish after robot 1.
    delays = Delays(parse_delays("lognormal:0.5"), seed=3, robots=3)
    outcome, events, problem, schedule = run(
        lose_at={1: 4.5, 2: 5.5}, seconds=delays.seconds, robots=3
    )
    assert outcome.lost == (1, 2) and [t.lost for t in outcome.takeovers] == [1]
    assert "robot 1 lost at [0, 1] (also lost: robot 2 at [2, 2])" in outcome.message
    check_run(outcome, events, problem, schedule)
