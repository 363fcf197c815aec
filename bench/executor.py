"""`tilebots bench executor`: makespan for 1 to 4 robots on large maps, the ratio to one robot
(beside it the ratio aimed at: at most 0.60, 0.45 and 0.35 for 2, 3 and 4 robots; 0.70 for 2
on the small maps), the gap to the lower bound, how many runs were slower than one robot, on
the paper maps and small 30x30 maps too, and the time to schedule a plan of 1,000 moves for 4
robots (aimed at: under 2 s).

Plans come from the GLC planner (``planner.registry``). With the shared options left at their
defaults the benchmark uses its own large instances (40x40, n = 150, 10% obstacles,
overlapping start and goal, 3 seeds); ``--size``, ``--n``, ``--obstacles`` and ``--seeds``
override them.

Then the families of ``maps/bench/multi`` (bench/families.py), on the best plans stored beside
their maps: per family K/1 for K = 2, 3, 4 (median and worst), the makespan over its lower
bound (median), the runs slower than with fewer robots, and where the 4 robots' ticks went
(bench/waits.py), beside the goals (K = 4 at most 0.40 on families of 100 tiles and more,
0.35 on the open and far-apart ones; K = 2 at most 0.60). ``--families-only`` runs only them;
``--without`` switches executor strategies off (``executor/strategies.py``) to measure what
they buy; ``--per-map`` adds each map's makespans, ``--reasons`` what held the 4 robots where
they waited (the scheduler's account, ``scheduler/loop.py`` ``Hold``); ``--write-maps DIR``
writes the families' maps.
"""

from __future__ import annotations

import argparse
import random
import resource
import statistics
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from tilebots.bench.families import FAMILIES, MULTI, Family, family_instances, write_maps
from tilebots.bench.registry import benchmark
from tilebots.bench.waits import KINDS, NO_WAITS, Waits, waits_of
from tilebots.bridge.cli.running import strategies_argument
from tilebots.executor.core.tasks import tasks_of
from tilebots.executor.planning import plan_schedule, plan_schedules
from tilebots.executor.scheduler.loop import Hold, Scheduler
from tilebots.executor.search.walks import COMPILED
from tilebots.executor.settings import ExecutionSettings
from tilebots.executor.starts import choose_starts
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.maps.mapfile import read_map
from tilebots.planner.move import Move, check_move
from tilebots.planner.plan import Plan
from tilebots.planner.problem import Problem
from tilebots.planner.registry import make_planner
from tilebots.planner.termination import Never

SHARED_DEFAULTS = (5, 30, 15, 0.3)
"""The shared bench options' defaults (seeds, size, n, obstacles): left alone, they mean
"use this benchmark's own instances"."""

OWN_INSTANCES = (3, 40, 150, 0.1)
LONG_PLAN_MOVES = 1_000
ROBOTS = (1, 2, 3, 4)
SMALL_SEEDS = 10


def glc_plan(problem: Problem) -> Plan:
    """The GLC plan of ``problem``; GLC is complete, so a failure is a planner bug."""
    result = make_planner("glc").solve(problem, Never())
    if not result.status.solved or result.plan is None:
        raise RuntimeError(f"glc failed on {problem.name}: {result.message}")
    return result.plan


def random_walk_plan(problem: Problem, moves: int, seed: int) -> Plan:
    """A fallback plan generator: ``moves`` seeded random valid moves (its goal is wherever
    they lead); used only when the GLC planner is not installed."""
    rng = random.Random(seed)
    config, chosen = problem.start, []
    while len(chosen) < moves:
        options = [
            Move(p, d)
            for p in config.leaves()
            for d in config.boundary()
            if check_move(config, Move(p, d)) is None
        ]
        move = rng.choice(options)
        chosen.append(move)
        config = config.moved(move.pickup, move.dropoff)
    return Plan(tuple(chosen))


def plan_for(problem: Problem, seed: int) -> tuple[Problem, Plan, str]:
    try:
        return problem, glc_plan(problem), "glc"
    except ImportError:
        plan = random_walk_plan(problem, 100, seed)
        end = problem.start
        for move in plan.moves:
            end = end.moved(move.pickup, move.dropoff)
        return Problem(problem.name, problem.workspace, problem.start, end), plan, "random walk"


def long_plan(problem: Problem) -> tuple[Problem, Plan]:
    """At least 1,000 moves: GLC from start to goal, then back, and so on."""
    moves: list[Move] = []
    there, back = problem, Problem(problem.name, problem.workspace, problem.goal, problem.start)
    leg = 0
    while len(moves) < LONG_PLAN_MOVES:
        moves.extend(glc_plan(there if leg % 2 == 0 else back).moves)
        leg += 1
    goal = problem.goal if leg % 2 else problem.start
    return Problem(problem.name, problem.workspace, problem.start, goal), Plan(tuple(moves))


@dataclass
class Runs:
    """Figures of the runs for one robot count."""

    makespans: list[int] = field(default_factory=list)
    ratios: list[float] = field(default_factory=list)
    """Makespan over the one-robot makespan of the same plan."""
    gaps: list[float] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)
    blocked: int = 0

    @property
    def slower(self) -> int:
        return sum(r > 1 for r in self.ratios)


def run_counts(problem: Problem, plan: Plan, figures: dict[int, Runs]) -> None:
    """Schedule ``plan`` for every robot count of ``figures`` (that fits) and record them."""
    counts = [k for k in figures if k <= max(problem.n - 1, 1)]
    results = plan_schedules(problem, plan, counts, ExecutionSettings())
    one = results[1].schedule
    for k, result in results.items():
        runs = figures[k]
        runs.seconds.append(result.seconds)
        if result.schedule is None or one is None or result.metrics is None:
            runs.blocked += 1
            continue
        runs.makespans.append(result.schedule.makespan)
        runs.ratios.append(result.schedule.makespan / one.makespan)
        runs.gaps.append(result.metrics.gap or 0.0)


def print_table(figures: dict[int, Runs], goals: dict[int, float]) -> None:
    print("  robots  makespan  ratio K/1 (median, max)  goal   gap to bound  slower  scheduling")
    for k, runs in figures.items():
        if not runs.makespans:
            print(f"  {k:6d}  blocked on every map")
            continue
        goal = f"{goals[k]:.2f}" if k in goals else "  - "
        note = f"  ({runs.blocked} blocked)" if runs.blocked else ""
        print(
            f"  {k:6d}  {statistics.median(runs.makespans):8.0f}  "
            f"{statistics.median(runs.ratios):12.2f} {max(runs.ratios):5.2f}       "
            f"<= {goal}  {statistics.median(runs.gaps):11.0%}  {runs.slower:6d}  "
            f"{statistics.median(runs.seconds):8.2f} s{note}"
        )


LARGE_GOALS = {2: 0.60, 3: 0.45, 4: 0.35}
SMALL_GOALS = {2: 0.70}
PAPER = Path(__file__).resolve().parents[1] / "maps" / "paper"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--long-only",
        action="store_true",
        help="only the scheduling time of the long plan (1,000 moves) for 1 and 4 robots",
    )
    parser.add_argument(
        "--families-only",
        action="store_true",
        help="only the map families of maps/bench/multi",
    )
    parser.add_argument(
        "--per-map",
        action="store_true",
        help="with the families: every map's makespans for 1 to 4 robots",
    )
    parser.add_argument(
        "--reasons",
        action="store_true",
        help="with the families: what held the 4 robots where they waited, per family",
    )
    parser.add_argument(
        "--write-maps",
        type=Path,
        metavar="DIR",
        help="write the maps of the families (committed as maps/bench/multi), stop",
    )
    parser.add_argument(
        "--without",
        type=strategies_argument,
        default=frozenset(),
        metavar="STRATEGY,...",
        help="executor strategies switched off for the families (executor/strategies.py)",
    )


@benchmark("executor", "executor: makespan for 1-4 robots, speed-up, scheduling time", configure)
def bench_executor(args: argparse.Namespace) -> int:
    given = (args.seeds, args.size, args.n, args.obstacles)
    seeds, size, n, obstacles = OWN_INSTANCES if given == SHARED_DEFAULTS else given
    settings = GeneratorSettings(
        height=size, width=size, n=n, obstacle_density=obstacles, overlap="overlapping"
    )
    if args.write_maps is not None:
        written = write_maps(args.write_maps)
        print(f"wrote {len(written)} maps to {args.write_maps}")
        return 0
    if args.long_only:
        long_plan_lines(Problem.from_map(generate(settings, 0)))
        return 0
    if args.families_only:
        families_table(ExecutionSettings(without=args.without), args.per_map)
        if args.reasons:
            reasons_table()
        return 0
    figures = {k: Runs() for k in ROBOTS}
    sizes, source = [], ""
    first: Problem | None = None
    for seed in range(seeds):
        problem, plan, source = plan_for(Problem.from_map(generate(settings, seed)), seed)
        first = first or problem
        sizes.append(len(plan.moves))
        run_counts(problem, plan, figures)
    print(
        f"bench executor: {seeds} maps {size}x{size}, n={n}, obstacles {obstacles:.0%}, "
        f"overlapping start and goal; {source} plans of {', '.join(map(str, sizes))} moves"
    )
    print_table(figures, LARGE_GOALS if given == SHARED_DEFAULTS else {})
    if given == SHARED_DEFAULTS and source == "glc":
        small = {k: Runs() for k in ROBOTS}
        maps = [Problem.from_map(read_map(PAPER / f"map{i}.map")) for i in range(1, 6)]
        thirty = GeneratorSettings(height=30, width=30, n=15, obstacle_density=0.3)
        maps += [Problem.from_map(generate(thirty, seed)) for seed in range(SMALL_SEEDS)]
        for problem in maps:
            run_counts(problem, glc_plan(problem), small)
        print(f"  paper maps 1-5 and {SMALL_SEEDS} maps 30x30, n=15, obstacles 30%, glc plans:")
        print_table(small, SMALL_GOALS)
    if first is not None and source == "glc":
        long_plan_lines(first)
    if given == SHARED_DEFAULTS:
        families_table(ExecutionSettings(without=args.without), args.per_map)
        if args.reasons:
            reasons_table()
    return 0


FAMILY_GOALS = {2: 0.60, 4: 0.40}
OPEN_OR_APART_GOAL = 0.35
GOAL_TILES = 100
"""The 4-robot goal holds for the families' maps of at least this many tiles."""


@dataclass
class FamilyRuns:
    """One family's figures: per robot count the K/1 ratios and the makespans over their
    lower bounds, the runs slower than with fewer robots, and the 4 robots' waits."""

    ratios: dict[int, list[float]] = field(default_factory=lambda: {k: [] for k in ROBOTS})
    bounds: dict[int, list[float]] = field(default_factory=lambda: {k: [] for k in ROBOTS})
    slower: int = 0
    blocked: int = 0
    waits: Waits = NO_WAITS
    seconds: float = 0.0
    tiles: list[int] = field(default_factory=list)
    """The tile count of each map with a 4-robot ratio, in the order of the ratios."""
    makespans: list[tuple[str, int, dict[int, int]]] = field(default_factory=list)
    """Per map: its name, its plan's moves and the makespan by robot count."""


def family_runs(family: Family, settings: ExecutionSettings, folder: Path = MULTI) -> FamilyRuns:
    """Schedule every map of ``family`` (in ``folder``) on its stored plan for 1 to 4
    robots."""
    runs = FamilyRuns()
    for problem, plan in family_instances(family, folder):
        results = plan_schedules(problem, plan, ROBOTS, settings)
        runs.seconds += sum(result.seconds for result in results.values())
        makespans = {k: r.schedule.makespan for k, r in results.items() if r.schedule is not None}
        runs.blocked += len(ROBOTS) - len(makespans)
        runs.makespans.append((problem.name, len(plan.moves), makespans))
        if 1 not in makespans:
            continue
        for k, makespan in makespans.items():
            runs.ratios[k].append(makespan / makespans[1])
            bound = results[k].metrics.bound if results[k].metrics else None
            if bound is not None and bound.value:
                runs.bounds[k].append(makespan / bound.value)
        runs.slower += sum(
            any(makespans[j] < makespan for j in makespans if j < k)
            for k, makespan in makespans.items()
        )
        if 4 in makespans:
            runs.tiles.append(problem.n)
        four = results[max(makespans)].schedule
        if four is not None:
            workspace = problem.workspace
            tiles = [workspace.cell(cell) for cell in problem.start]
            runs.waits += waits_of(
                four, tiles, settings.durations, results[max(makespans)].assignments
            )
    return runs


def families_table(settings: ExecutionSettings, per_map: bool = False) -> None:
    """The families' table (module docstring); ``per_map``: each map's makespans too."""
    off = f", without {','.join(sorted(settings.without))}" if settings.without else ""
    print(
        f"  families of maps/bench/multi, best plans stored beside the maps{off}: "
        "K/1 median (worst), makespan over its lower bound (median), runs slower than with "
        "fewer robots, and where the 4 robots' ticks went (share of robot-ticks; narrow: "
        "waits on a tile with at most 2 tile neighbours)"
    )
    print(
        "  family     tiles    K=2          K=3          K=4          K=4 n>=100  goal 2/4     "
        "x bound 2/3/4    slower  scheduling  4 robots: "
        + " ".join(f"{kind:>9}" for kind in KINDS)
        + "    narrow"
    )
    for family in FAMILIES:
        runs = family_runs(family, settings)
        tiles = [n for n, _ in family.sizes]
        four = OPEN_OR_APART_GOAL if family.open_or_apart else FAMILY_GOALS[4]
        cells = "  ".join(
            f"{statistics.median(runs.ratios[k]):.2f} ({max(runs.ratios[k]):.2f})"
            if runs.ratios[k]
            else "   blocked  "
            for k in (2, 3, 4)
        )
        large = [
            ratio for ratio, n in zip(runs.ratios[4], runs.tiles, strict=False) if n >= GOAL_TILES
        ]
        large_cell = f"{statistics.median(large):.2f}" if large else "-"
        against = "/".join(
            f"{statistics.median(runs.bounds[k]):.1f}" if runs.bounds[k] else "-" for k in (2, 3, 4)
        )
        note = f"  ({runs.blocked} blocked)" if runs.blocked else ""
        print(
            f"  {family.name:<10} {min(tiles):3d}-{max(tiles):<3d}  {cells}  {large_cell:>10}  "
            f"{FAMILY_GOALS[2]:.2f}/{four:.2f}  {against:>14}  {runs.slower:7d}  "
            f"{runs.seconds:8.1f} s            "
            + " ".join(f"{runs.waits.share(kind):9.0%}" for kind in KINDS)
            + f"  {runs.waits.narrow_share:8.0%}{note}"
        )
        for name, moves, makespans in runs.makespans if per_map else ():
            figures = " / ".join(str(makespans.get(k, "blocked")) for k in ROBOTS)
            print(f"    {name}: {moves} moves, makespan for 1 / 2 / 3 / 4 robots {figures}")
    print(
        f"  (the 4-robot goal holds for maps of at least {GOAL_TILES} tiles; the worst run's K/1 "
        "is over all the family's maps)"
    )


def _children_cpu() -> float:
    """CPU seconds of the finished child processes (the segments' workers)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def long_plan_lines(first: Problem) -> None:
    """Schedule the long plan on ``first`` for 1 and 4 robots and print the times (wall and
    CPU: the machine may be shared)."""
    problem, plan = long_plan(first)
    searches = "compiled (executor/search/c/)" if COMPILED else "Python (the C part not built)"
    print(f"  long plan: the scheduler's searches {searches}")
    for k in (1, 4):
        began, cpu, workers = time.perf_counter(), time.process_time(), _children_cpu()
        result = plan_schedule(problem, plan, ExecutionSettings(robots=k))
        elapsed, cpu = time.perf_counter() - began, time.process_time() - cpu
        workers = _children_cpu() - workers
        figures_ = f"makespan {result.schedule.makespan}" if result.schedule else result.message
        # Segments scheduled side by side (executor/segments.py): their workers' CPU too.
        side = (
            f" + {workers:.2f} s in workers, {result.segments} segments side by side"
            if result.segments > 1
            else ""
        )
        print(
            f"  long plan: {len(plan.moves)} moves (glc there and back on {problem.name}), "
            f"{k} robot{'s' if k > 1 else ''}: scheduling {elapsed:.2f} s, CPU {cpu:.2f} s{side} "
            f"({result.attempts} attempt{'s' if result.attempts > 1 else ''}), {figures_}"
            + ("  (goal: under 2 s)" if k == 4 else "")
        )


def held_waits(problem: Problem, plan: Plan, robots: int) -> Counter[Hold]:
    """What held the robots where they stood waiting, in robot-ticks, in the first attempt
    of the front door (every robot acting, plan order, the starts it would choose), up to
    its end or its first stall: the scheduler's own account (``Scheduler.held``)."""
    starts = choose_starts(problem, robots, tasks_of(plan.moves))
    scheduler = Scheduler(problem, plan.moves, starts)
    scheduler.run()
    return scheduler.held


def reasons_table() -> None:
    """Per family, the shares of the 4 robots' waits by what held them (``held_waits``)."""
    print(
        "  what held the 4 robots where they waited (share of the waits, first attempt: "
        "every robot acting, plan order; scheduler/loop.py, Hold):"
    )
    for family in FAMILIES:
        held: Counter[Hold] = Counter()
        for problem, plan in family_instances(family):
            held += held_waits(problem, plan, 4)
        total = sum(held.values()) or 1
        ranked = sorted(held.items(), key=lambda item: (-item[1], item[0].name))
        print(
            f"  {family.name:<10} "
            + ", ".join(f"{hold.name.lower()} {count / total:.0%}" for hold, count in ranked[:5])
        )
