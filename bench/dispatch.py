"""`tilebots bench dispatch`: the robots at their own pace (ADG dispatch) against lockstep, on
the same seeded delay draws, in the discrete-event simulation (docs/executor.md,
"Asynchronous execution").

For each map (three 40x40 maps, n = 150, 10 % obstacles, overlapping start and goal, and the
paper maps 1-5; GLC plans), 2 to 4 robots and each delay scenario (per-action lognormal
factors, sigma 0.5; Berndt's stops, k = 1, 5, 10, 25; robot 0 twice as slow), ``--runs``
delay seeds: the median and the largest ratio of ADG's time to lockstep's (aimed at: median
at most 0.70, never above 1.0; 0.60 with the slow robot) and the count of runs above 1.0
(lockstep holds back a following move as ADG does, so it has every dependency of ADG and the
ticks besides: the count is 0, and a run above 1.0 is a bug). Then ``--violation-runs``
randomized runs (a random map of those, robot count, scenario and seed), every ADG action log
replayed by executor/check/instants.py, the violations counted (aimed at: none), and the runs
without reordering slower than lockstep (0); the following moves the schedules have
(serialised by the graph in both modes); reordering at run time against plain ADG; the
lost-robot lines (bench/takeover.py); and the time to build the graph of the 1,060-move,
4-robot schedule (bench/executor.py's long plan; aimed at: under 0.2 s).
The shared bench options (``--seeds``, ``--size``, ``--n``, ``--obstacles``) are not used:
``--large-maps`` says how many 40x40 maps.
"""

from __future__ import annotations

import argparse
import random
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path

from tilebots.bench.executor import glc_plan, long_plan
from tilebots.bench.registry import benchmark
from tilebots.bench.takeover import configure_lost, lost_maps, print_lost_robots
from tilebots.executor.check.instants import check_action_log
from tilebots.executor.check.replay import goal_cells
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.actionlog import ActionLog
from tilebots.executor.dispatch.delays import Delays, parse_delays
from tilebots.executor.dispatch.dispatcher import DispatchMode, DispatchSettings, dispatch
from tilebots.executor.dispatch.graph import ActionGraph, build_graph
from tilebots.executor.dispatch.simulation import SimulatedFleet
from tilebots.executor.planning import plan_schedules
from tilebots.executor.settings import ExecutionSettings
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.maps.mapfile import read_map
from tilebots.planner.problem import Problem

PAPER = Path(__file__).resolve().parents[1] / "maps" / "paper"
ROBOTS = (2, 3, 4)
SCENARIOS = ("lognormal:0.5", "stops:1", "stops:5", "stops:10", "stops:25", "slow:0:2")
GOALS = {"slow:0:2": 0.60}
"""The median ratio aimed at per scenario (0.70 for the others)."""
LARGE = GeneratorSettings(height=40, width=40, n=150, obstacle_density=0.1,
                          overlap="overlapping")  # fmt: skip


@dataclass(frozen=True)
class Case:
    """One schedule to dispatch: its map family, robot count, graph and tiles."""

    family: str
    name: str
    robots: int
    schedule: Schedule
    graph: ActionGraph
    tiles: tuple[tuple[int, int], ...]
    goal: frozenset[tuple[int, int]]
    unhanded: Schedule | None = None
    """The schedule without the hand-over stage (``--without following``)."""


@dataclass
class Ratios:
    ratios: list[float] = field(default_factory=list)
    adg: list[float] = field(default_factory=list)
    lockstep: list[float] = field(default_factory=list)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--runs", type=int, default=5, help="delay seeds per case (default 5)")
    parser.add_argument(
        "--violation-runs",
        type=int,
        default=1000,
        help="randomized runs whose action logs are replayed (default 1,000)",
    )
    parser.add_argument("--large-maps", type=int, default=3, help="40x40 maps (default 3)")
    configure_lost(parser)


def cases(large_maps: int) -> list[Case]:
    problems = [("40x40", Problem.from_map(generate(LARGE, seed))) for seed in range(large_maps)]
    problems += [("paper", Problem.from_map(read_map(PAPER / f"map{i}.map"))) for i in range(1, 6)]
    found = []
    for family, problem in problems:
        plan = glc_plan(problem)
        ws = problem.workspace
        tiles = tuple(ws.cell(i) for i in problem.start.cells)
        results = plan_schedules(problem, plan, ROBOTS, ExecutionSettings())
        plain = ExecutionSettings(without=frozenset({"following"}))
        unhanded = plan_schedules(problem, plan, ROBOTS, plain)
        for k, result in results.items():
            if result.schedule is None:
                continue
            graph = build_graph(result.schedule)
            found.append(Case(family, problem.name, k, result.schedule, graph, tiles,
                              goal_cells(problem), unhanded[k].schedule))  # fmt: skip
    return found


def run_once(
    case: Case,
    spec: str,
    seed: int,
    mode: DispatchMode,
    log: ActionLog | None = None,
    reorder: bool = False,
) -> float:
    delays = Delays(parse_delays(spec), seed, case.robots)
    fleet = SimulatedFleet(case.schedule.starts, delays.seconds)
    settings = DispatchSettings(mode, reorder=reorder)
    result = dispatch(case.graph, fleet, [] if log is None else [log], settings)
    if not result.finished:
        raise RuntimeError(f"{case.name}, {case.robots} robots, {spec}: {result.message}")
    return result.seconds


@benchmark(
    "dispatch",
    "asynchronous dispatch: ADG against lockstep under seeded delays, violations",
    configure,
)
def bench_dispatch(args: argparse.Namespace) -> int:
    began = time.process_time()
    found = cases(args.large_maps)
    print(f"bench dispatch: {args.large_maps} maps 40x40 (n=150, 10% obstacles, overlapping) "
          f"and paper maps 1-5, glc plans, {len(found)} schedules for "
          f"{'/'.join(map(str, ROBOTS))} robots ({time.process_time() - began:.1f} s CPU to "
          f"schedule); {args.runs} delay seeds per case")  # fmt: skip
    print_following(found)
    print_ratios(found, args.runs)
    print_reordering(found, args.runs)
    print_violations(found, args.violation_runs)
    print_lost_robots(lost_maps(args.large_maps), args.lost_runs)
    print_construction()
    return 0


def print_following(found: list[Case]) -> None:
    print("  following moves (a step the schedule starts while one it waits for is under way: "
          "an entry on the tick of the exit; serialised by the graph, held back by lockstep "
          "too), without the hand-over stage -> with it; makespans:")  # fmt: skip
    for family in ("40x40", "paper"):
        for k in ROBOTS:
            mine = [c for c in found if c.family == family and c.robots == k]
            if mine:
                counts = [c.graph.following for c in mine]
                plain = [build_graph(c.unhanded).following if c.unhanded else 0 for c in mine]
                spans = [c.schedule.makespan for c in mine]
                plain_spans = [c.unhanded.makespan if c.unhanded else 0 for c in mine]
                steps = sum(len(c.graph) for c in mine)
                pairs = ", ".join(f"{a}->{b}" for a, b in zip(plain, counts, strict=True))
                print(f"    {family:5s} {k} robots: {sum(plain)} -> {sum(counts)} in {steps} "
                      f"steps (per map {pairs}); "
                      f"makespan {sum(plain_spans)} -> {sum(spans)}")  # fmt: skip
                # Without delays lockstep pays a tick per following move it holds back.
                adg = [run_once(c, "none", 0, DispatchMode.ADG) for c in mine]
                lockstep = [run_once(c, "none", 0, DispatchMode.LOCKSTEP) for c in mine]
                exact = sum(abs(t - (c.schedule.makespan + c.graph.following)) < 1e-9
                            for c, t in zip(mine, lockstep, strict=True))  # fmt: skip
                print(f"      no delays: ADG {sum(adg):.0f} s, lockstep {sum(lockstep):.0f} s "
                      f"(makespan + following moves in {exact} of {len(mine)})")  # fmt: skip


def print_ratios(found: list[Case], runs: int) -> None:
    """The ratio table, one row per family, robot count and scenario, and the count of runs in
    which ADG took longer than lockstep (lockstep holds every dependency of ADG, so: none)."""
    print("  family  robots  delays          ADG/lockstep median   max  goal   ADG s  lockstep s"
          "  >1.0")  # fmt: skip
    above = total = 0
    for family in ("40x40", "paper"):
        for k in ROBOTS:
            mine = [c for c in found if c.family == family and c.robots == k]
            for spec in SCENARIOS:
                figures = Ratios()
                for case in mine:
                    for seed in range(runs):
                        adg = run_once(case, spec, seed, DispatchMode.ADG)
                        lockstep = run_once(case, spec, seed, DispatchMode.LOCKSTEP)
                        figures.ratios.append(adg / lockstep)
                        figures.adg.append(adg)
                        figures.lockstep.append(lockstep)
                if not figures.ratios:
                    continue
                slower = sum(ratio > 1 + 1e-9 for ratio in figures.ratios)
                above += slower
                total += len(figures.ratios)
                print(f"  {family:6s}  {k:6d}  {spec:14s}  "
                      f"{statistics.median(figures.ratios):19.3f}  {max(figures.ratios):5.3f}  "
                      f"{GOALS.get(spec, 0.70):.2f}  {statistics.median(figures.adg):6.0f}  "
                      f"{statistics.median(figures.lockstep):10.0f}  {slower:4d}")  # fmt: skip
    print(f"  ADG slower than lockstep in {above} of {total} runs of the table (goal: 0)")


def print_reordering(found: list[Case], runs: int) -> None:
    """Reordering at run time against plain ADG on the same draws (aimed at: 10 % below at
    k >= 10)."""
    for spec in ("stops:10", "stops:25", "lognormal:0.5"):
        ratios = [
            run_once(case, spec, seed, DispatchMode.ADG, reorder=True)
            / run_once(case, spec, seed, DispatchMode.ADG)
            for case in found
            for seed in range(runs)
        ]
        print(f"  reordering at run time, {spec}: time / plain ADG median "
              f"{statistics.median(ratios):.3f}, best {min(ratios):.3f}, worst {max(ratios):.3f} "
              f"over {len(ratios)} runs (aimed at: <= 0.90 at k >= 10)")  # fmt: skip


def print_violations(found: list[Case], runs: int) -> None:
    rng = random.Random(1)
    violations = 0
    slower = 0
    began = time.process_time()
    for _ in range(runs):
        case = rng.choice(found)
        parts = rng.sample(["lognormal:0.5", "lognormal:1", f"stops:{rng.choice((1, 5, 10, 25))}",
                            f"slow:{rng.randrange(case.robots)}:{rng.choice((1.5, 2, 4))}"],
                           rng.randint(1, 3))  # fmt: skip
        spec, seed = ",".join(parts), rng.randrange(2**31)
        log = ActionLog()
        reorder = rng.random() < 0.5
        adg = run_once(case, spec, seed, DispatchMode.ADG, log, reorder)
        problems = check_action_log(log.text(), case.schedule.starts, case.tiles, case.goal)
        if problems:
            violations += 1
            print(f"    VIOLATION {case.name} {case.robots} robots {spec} seed {seed}: "
                  f"{problems[0]}")  # fmt: skip
        if not reorder and adg > run_once(case, spec, seed, DispatchMode.LOCKSTEP) + 1e-9:
            slower += 1
    print(f"  {runs} randomized runs (random schedule of those, delay mix, seed, reordering on "
          f"or off), every ADG "
          f"action log replayed: {violations} with a violation (goal: 0); plain ADG slower "
          f"than lockstep in {slower}; {time.process_time() - began:.1f} s CPU")  # fmt: skip


def print_construction() -> None:
    problem, plan = long_plan(Problem.from_map(generate(LARGE, 0)))
    results = plan_schedules(problem, plan, (4,), ExecutionSettings())
    schedule = results[4].schedule
    if schedule is None:
        print(f"  long plan: {results[4].message}")
        return
    samples = []
    for _ in range(7):
        began = time.process_time()
        graph = build_graph(schedule)
        samples.append(time.process_time() - began)
    print(f"  graph of the long plan ({len(plan.moves)} moves, 4 robots, makespan "
          f"{schedule.makespan}, {len(graph)} steps, {graph.dependencies()} dependencies, "
          f"{graph.following} following moves): built in {statistics.median(samples):.4f} s "
          f"CPU, median of 7 (goal: under 0.2 s)")  # fmt: skip
