"""Many seeded runs at the robots' own pace: random tiny maps, 1 to 4 robots, random delay
specs, with and without reordering at run time; every action log replayed by rules written
apart from the dispatcher (executor/check/instants.py), and ADG never slower than lockstep on
the same draws."""

from __future__ import annotations

import random

import pytest
from tilebots.executor.check.instants import check_action_log
from tilebots.executor.check.replay import goal_cells
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.actionlog import ActionLog
from tilebots.executor.dispatch.delays import Delays, parse_delays
from tilebots.executor.dispatch.dispatcher import DispatchMode, DispatchSettings, dispatch
from tilebots.executor.dispatch.graph import build_graph
from tilebots.executor.dispatch.simulation import SimulatedFleet
from tilebots.executor.planning import plan_schedule
from tilebots.executor.settings import ExecutionSettings
from tilebots.robots.model import Action, ActionKind

from tests.executor.instances import random_instance

SPECS = ("none", "lognormal:0.5", "lognormal:1", "stops:1", "stops:3", "slow:0:2",
         "lognormal:0.3,stops:2", "slow:0:3,lognormal:0.5")  # fmt: skip


def run_logged(graph, schedule, delays, mode, reorder=False):
    log = ActionLog()
    fleet = SimulatedFleet(schedule.starts, delays.seconds)
    result = dispatch(graph, fleet, [log], DispatchSettings(mode=mode, reorder=reorder))
    assert result.finished, result.message
    return result, log.text()


@pytest.mark.slow
def test_every_dispatched_run_keeps_every_rule_at_every_instant():
    rng = random.Random(27)
    runs = 0
    for seed in range(60):
        problem, plan = random_instance(seed, moves=rng.randint(2, 6))
        robots = rng.randint(1, 4)
        planned = plan_schedule(problem, plan, ExecutionSettings(robots=robots, time_budget=None))
        if not planned.finished:
            continue
        schedule = planned.schedule
        assert schedule is not None
        graph = build_graph(schedule)
        ws = problem.workspace
        tiles = [ws.cell(i) for i in problem.start.cells]
        goal = goal_cells(problem)
        for _ in range(3):
            spec = rng.choice(SPECS)
            delays = Delays(parse_delays(spec), rng.randrange(1000), schedule.robots)
            adg, text = run_logged(graph, schedule, delays, DispatchMode.ADG)
            assert check_action_log(text, schedule.starts, tiles, goal) == [], (seed, spec)
            assert len(text.splitlines()) == len(graph)
            _, text = run_logged(graph, schedule, delays, DispatchMode.ADG, reorder=True)
            assert check_action_log(text, schedule.starts, tiles, goal) == [], (seed, spec)
            lockstep, text = run_logged(graph, schedule, delays, DispatchMode.LOCKSTEP)
            # Lockstep too waits for a step under way that a step of the tick depends on (a
            # following move): it keeps the rules, and ADG has no dependency it lacks.
            assert check_action_log(text, schedule.starts, tiles, goal) == [], (seed, spec)
            assert adg.seconds <= lockstep.seconds + 1e-9, (seed, spec)
            runs += 1
    assert runs >= 100


def test_a_following_move_is_serialised_in_both_modes():
    # Robot 0 enters (0,1) on the tick robot 1 leaves it: physical robots cannot share the
    # cell, so both modes send robot 0's move once robot 1's is done (two action times).
    ticks = ((Action(0, ActionKind.MOVE, (0, 1)), Action(1, ActionKind.MOVE, (0, 2))),)
    schedule = Schedule("row", ((0, 0), (0, 1)), ticks)
    graph = build_graph(schedule)
    assert graph.following == 1
    delays = Delays(parse_delays("none"), 0, 2)
    tiles = [(0, 0), (0, 1), (0, 2)]
    for mode in DispatchMode:
        result, text = run_logged(graph, schedule, delays, mode)
        assert check_action_log(text, schedule.starts, tiles) == [], mode
        assert result.seconds == 2.0, mode
