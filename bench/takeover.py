"""The lost-robot case of `tilebots bench dispatch` (bench/dispatch.py): on the 4-robot
schedules, a robot killed at a random moment while carrying nothing (a random robot and time
of the run without the loss, on the same delay draws, outside its picks, carries and places;
lost mid-move it holds both cells), the run under ADG dispatch with the delays of
``lognormal:0.5``, and how often the survivors reach the goal (aimed at: at least 90 %), how
often among the runs whose lost robot stood on goal tiles only (off them the plan's goal
cannot be reached: its tile stays), how often they reach the goal with its tile kept
instead, and why the others stopped. Every run's action log is replayed by
executor/check/instants.py to the goal it reports.
"""

from __future__ import annotations

import argparse
import random
import statistics
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from tilebots.bench.executor import glc_plan
from tilebots.executor.check.instants import check_action_log
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.actionlog import ActionLog
from tilebots.executor.dispatch.delays import Delays, parse_delays
from tilebots.executor.dispatch.dispatcher import DispatchMode, DispatchSettings, dispatch
from tilebots.executor.dispatch.graph import ActionGraph, build_graph
from tilebots.executor.dispatch.simulation import SimulatedFleet
from tilebots.executor.planning import plan_schedules
from tilebots.executor.settings import ExecutionSettings
from tilebots.executor.takeover import TakeoverSettings
from tilebots.executor.takeover_run import RunOutcome, dispatch_taking_over
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.maps.mapfile import read_map
from tilebots.planner.move import Move
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem

PAPER = Path(__file__).resolve().parents[1] / "maps" / "paper"
LARGE = GeneratorSettings(height=40, width=40, n=150, obstacle_density=0.1,
                          overlap="overlapping")  # fmt: skip
"""The maps of bench/dispatch.py (named here too: that module imports this one)."""
LOST_ROBOTS = 4
DELAYS = "lognormal:0.5"
GOAL_SHARE = 0.90


def configure_lost(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--lost-runs",
        type=int,
        default=200,
        help="4-robot runs with a robot killed at a random point (default 200)",
    )


@dataclass(frozen=True)
class LostCase:
    """A 4-robot schedule of a bench map, with the order its moves are picked in."""

    family: str
    problem: Problem
    schedule: Schedule
    moves: tuple[Move, ...]
    graph: ActionGraph

    @property
    def robots(self) -> int:
        return self.schedule.robots


def lost_cases(maps: Sequence[tuple[str, Problem, Plan]]) -> list[LostCase]:
    """The 4-robot schedules of ``maps`` (family, problem, plan) that finish."""
    found = []
    for family, problem, plan in maps:
        result = plan_schedules(problem, plan, (LOST_ROBOTS,), ExecutionSettings())[LOST_ROBOTS]
        if result.schedule is not None and result.executed is not None:
            found.append(LostCase(family, problem, result.schedule, result.executed.moves,
                                  build_graph(result.schedule)))  # fmt: skip
    return found


def lost_maps(large_maps: int) -> list[tuple[str, Problem, Plan]]:
    """The bench's maps (bench/dispatch.py: 40x40, n = 150, and the paper maps) with their
    GLC plans."""
    problems = [("40x40", Problem.from_map(generate(LARGE, seed))) for seed in range(large_maps)]
    problems += [("paper", Problem.from_map(read_map(PAPER / f"map{i}.map"))) for i in range(1, 6)]
    return [(family, problem, glc_plan(problem)) for family, problem in problems]


def empty_handed_instant(case: LostCase, delays: Delays, rng: random.Random):
    """A robot and a moment of its run (without the loss, on the same draws: the run with it
    is the same up to then) at which it carries nothing and is not picking or placing; or
    ``None`` after 100 tries."""
    fleet = SimulatedFleet(case.schedule.starts, delays.seconds)
    log = ActionLog()
    ended = dispatch(case.graph, fleet, [log], DispatchSettings(DispatchMode.ADG))
    busy: list[list[tuple[float, float]]] = [[] for _ in range(case.robots)]
    begun = [0.0] * case.robots
    held: list[float | None] = [None] * case.robots
    for entry in sorted(log.actions, key=lambda e: e.done):
        robot = entry.robot
        start = max(entry.sent_at, begun[robot])
        begun[robot] = entry.done_at
        if entry.action == "pick":
            held[robot] = start
        elif entry.action == "place":
            busy[robot].append((held[robot] or start, entry.done_at))
    for _ in range(100):
        robot, at = rng.randrange(case.robots), rng.uniform(0.0, ended.seconds)
        if not any(first <= at <= last for first, last in busy[robot]):
            return robot, at
    return None


def print_lost_robots(maps: Sequence[tuple[str, Problem, Plan]], runs: int) -> None:
    """The lost-robot lines of the bench: ``runs`` runs over the 4-robot schedules of
    ``maps`` (family, problem, plan)."""
    if runs <= 0:
        return
    mine = lost_cases(maps)
    if not mine:
        return
    rng = random.Random(27)
    outcomes: Counter[str] = Counter()
    families: dict[str, Counter[str]] = {}
    violations = 0
    spent: list[float] = []
    """The processor time of every takeover that went on."""
    on_goal = [0, 0]
    """Runs whose lost robot held goal cells only: [goal not reached, goal reached]."""
    began = time.process_time()
    for _ in range(runs):
        case = rng.choice(mine)
        seed = rng.randrange(2**31)
        delays = Delays(parse_delays(DELAYS), seed, case.robots)
        chosen = empty_handed_instant(case, delays, rng)
        if chosen is None:
            continue
        robot, at = chosen
        fleet = SimulatedFleet(case.schedule.starts, delays.seconds, lose_at={robot: at})
        log = ActionLog()
        outcome = dispatch_taking_over(
            case.problem,
            case.schedule,
            case.moves,
            fleet,
            [log],
            takeover=TakeoverSettings(execution=ExecutionSettings(robots=case.robots)),
        )
        spent += [t.cpu_seconds for t in outcome.takeovers if t.status.goes_on]
        kind = outcome.outcome.value
        if outcome.outcome is RunOutcome.STOPPED:
            kind = f"stopped: {_why(outcome.message)}"
        outcomes[kind] += 1
        families.setdefault(case.family, Counter())[outcome.outcome.value] += 1
        ws = case.problem.workspace
        holds = outcome.takeovers[0].holds if outcome.takeovers else ()
        if all(ws.index(c) in case.problem.goal for c in holds):
            on_goal[outcome.outcome is RunOutcome.FINISHED] += 1
        if outcome.outcome in (RunOutcome.FINISHED, RunOutcome.GOAL_CHANGED):
            ws = case.problem.workspace
            tiles = [ws.cell(c) for c in case.problem.start.cells]
            problems_found = check_action_log(log.text(), case.schedule.starts, tiles, outcome.goal)
            if problems_found:
                violations += 1
                print(f"    VIOLATION {case.problem.name} robot {robot} lost at {at:.2f} s seed "
                      f"{seed}: {problems_found[0]}")  # fmt: skip
    reached = outcomes[RunOutcome.FINISHED.value]
    print(f"  a robot lost at a random moment carrying nothing (not picking or placing either), "
          f"{LOST_ROBOTS} robots, {DELAYS}, {runs} runs: the goal reached in "
          f"{reached} ({reached / runs:.0%}; goal: at least {GOAL_SHARE:.0%}); "
          f"{time.process_time() - began:.1f} s CPU")  # fmt: skip
    held = sum(on_goal)
    print(f"    lost on goal tiles (or with no step left): {held} runs, the goal reached in "
          f"{on_goal[1]} ({on_goal[1] / max(held, 1):.0%}); off the goal the plan's goal "
          "cannot be reached (its tile stays)")  # fmt: skip
    for family, counts in sorted(families.items()):
        total = sum(counts.values())
        shares = ", ".join(f"{k} {v}" for k, v in counts.most_common())
        print(f"    {family:5s}: {total} runs: {shares}")
    for kind, count in outcomes.most_common():
        print(f"    {count:4d}  {kind}")
    print(f"    action logs replayed: {violations} with a violation (goal: 0)")
    if spent:
        print(f"    a takeover that went on took {statistics.median(spent):.3f} s CPU (median of "
              f"{len(spent)}; the longest {max(spent):.3f} s)")  # fmt: skip


def _why(message: str) -> str:
    """A stopped run's reason, without the robot and its cell."""
    reason = message.split(": ", 1)[-1]
    return reason.split(" (", 1)[0].split("; resume", 1)[0]
