"""`tilebots bench bounds`: the makespan lower bound against the schedules, before and after.

For every map (paper maps 1-5, then ``--seeds`` 40x40 maps with n = 150 and 10 % obstacles,
start and goal overlapping, as `tilebots bench executor` makes them) and 1-4 robots: the
makespan of the executor's schedule of the GLC plan (``ExecutionSettings()``: no time budget,
so the makespans depend on the inputs alone), the former bound (work of the plan's own pairs in
``|P - D|_1 - 2`` carries, over ``k``, and the chain of whole moves) and the bound now
(executor/core/bounds.py), each with the gap makespan / bound; then the medians, and the CPU
time the bound takes.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from tilebots.bench.registry import benchmark
from tilebots.executor.core.bounds import makespan_bound, move_work
from tilebots.executor.core.tasks import tasks_of
from tilebots.executor.planning import plan_schedules
from tilebots.executor.settings import ExecutionSettings
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.maps.mapfile import read_map
from tilebots.planner.move import Move
from tilebots.planner.problem import Problem
from tilebots.planner.registry import make_planner
from tilebots.planner.termination import Never
from tilebots.planner.workspace import Workspace
from tilebots.robots.model import Durations

PAPER = Path(__file__).resolve().parent.parent / "maps" / "paper"
ROBOTS = (1, 2, 3, 4)


def former_bound(workspace: Workspace, moves: tuple[Move, ...], robots: int) -> int:
    """The bound as it was before the geodesic, any-pairing one (for the comparison only: the
    joint search beats it on some tiny maps, docs/executor.md, "Lower bound and gap")."""
    works = [move_work(workspace, m, Durations()) for m in moves]
    chains: list[int] = []
    for task in tasks_of(moves):
        before = 0 if task.waits_for is None else chains[task.waits_for]
        chains.append(before + works[task.index])
    return max(-(-sum(works) // robots), max(chains, default=0))


def configure(parser: argparse.ArgumentParser) -> None:
    parser.set_defaults(seeds=3)


@benchmark("bounds", "executor: makespan lower bound and gap, before and after", configure)
def bench_bounds(args: argparse.Namespace) -> int:
    problems = [Problem.from_map(read_map(PAPER / f"map{i}.map")) for i in range(1, 6)]
    large = GeneratorSettings(
        height=40, width=40, n=150, obstacle_density=0.1, overlap="overlapping"
    )
    problems += [Problem.from_map(generate(large, seed)) for seed in range(args.seeds)]
    gaps: dict[tuple[str, int], list[tuple[float, float]]] = {}
    cpu = []
    print("map | moves | k | makespan | former bound (gap) | bound: work walking chain (gap)")
    for problem in problems:
        plan = make_planner("glc").solve(problem, Never()).plan
        assert plan is not None, problem.name
        results = plan_schedules(problem, plan, ROBOTS, ExecutionSettings(robots=max(ROBOTS)))
        family = "paper" if problem.name.startswith("map") else "40x40"
        for robots, result in results.items():
            if result.metrics is None or result.metrics.bound is None:
                print(f"{problem.name} | {len(plan.moves)} | {robots} | {result.status.value}")
                continue
            makespan, bound = result.metrics.makespan, result.metrics.bound
            former = former_bound(problem.workspace, result.executed.moves, robots)
            began = time.process_time()  # what the run spent on its bound, once more
            makespan_bound(problem.workspace, result.executed.moves, robots, Durations(),
                           start_tiles=problem.start.cells, ordered=True)  # fmt: skip
            cpu.append(time.process_time() - began)
            gaps.setdefault((family, robots), []).append(
                (makespan / former, makespan / bound.value)
            )
            print(
                f"{problem.name} | {len(plan.moves)} | {robots} | {makespan} | {former} "
                f"({makespan / former:.2f}) | {bound.value}: {bound.work} {bound.walking} "
                f"{bound.chain} ({makespan / bound.value:.2f})",
                flush=True,
            )
    print("family | k | median gap former | median gap now (makespan / bound)")
    for (family, robots), pairs in sorted(gaps.items()):
        before = statistics.median(p[0] for p in pairs)
        after = statistics.median(p[1] for p in pairs)
        print(f"{family} | {robots} | {before:.2f} | {after:.2f}")
    print(f"bound: median {statistics.median(cpu) * 1e3:.1f} ms CPU, max {max(cpu) * 1e3:.1f} ms")
    return 0
