"""`tilebots bench rrt`: RRT* time and peak memory for a node budget, median over seeds.

Each seed is one generated map and one RRT* run with that seed. The timed run has no memory
tracing; a second run of the same seed under ``tracemalloc`` gives the peak of the planner's
allocations (Python objects and numpy buffers), which is what the tree costs in memory.

:func:`scale_rows` adds RRT*'s lines to `tilebots bench scale` (the CLI as subprocesses).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
import tracemalloc
from pathlib import Path

from tilebots.bench.registry import benchmark, instances
from tilebots.bench.scale import SCALE_ROWS, Measured, measure
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.maps.mapfile import write_map
from tilebots.planner.iterated import glc_planner
from tilebots.planner.registry import local_planner_names
from tilebots.planner.rrt import RRTParameters, RRTStar


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--nodes", type=int, default=10_000, help="RRT* node budget")
    parser.add_argument("--rad", type=int, default=1, help="dropoffs per edge")
    parser.add_argument("--local", choices=local_planner_names(), default="glc")
    parser.add_argument("--bias-max", type=float, default=0.75)
    parser.add_argument("--init-solution", action="store_true")
    parser.add_argument("--no-memory", action="store_true", help="skip the tracemalloc pass")


@benchmark("rrt", "RRT*: median time and peak memory to grow the tree", configure)
def bench_rrt(args: argparse.Namespace) -> int:
    problems = instances(args)
    print(
        f"bench rrt: {len(problems)} maps {args.size}x{args.size}, n={args.n}, obstacles "
        f"{args.obstacles:.0%}; {args.nodes} nodes, rad {args.rad}, local {args.local}, "
        f"bias_max {args.bias_max}, init_solution {args.init_solution}"
    )
    print(
        f"  {'seed':>4s} {'seconds':>8s} {'us/node':>8s} {'peak MiB':>9s} {'nodes':>6s} "
        f"{'rewires':>7s} {'cost':>6s} {'glc':>6s} {'first@':>7s}"
    )
    seconds, peaks, ratios = [], [], []
    for seed, problem in enumerate(problems):
        problem.workspace.geodesic_row(0)  # the per-map geodesic table is not the tree's cost

        def run(seed=seed, problem=problem):
            params = RRTParameters(
                max_nodes=args.nodes,
                rad=args.rad,
                local=args.local,
                bias_max=args.bias_max,
                init_solution=args.init_solution,
                seed=seed,
            )
            return RRTStar(params).solve(problem)

        began = time.perf_counter()
        result = run()
        elapsed = time.perf_counter() - began
        peak = float("nan")
        if not args.no_memory:
            tracemalloc.start()
            run()
            peak = tracemalloc.get_traced_memory()[1] / 2**20
            tracemalloc.stop()
            peaks.append(peak)
        seconds.append(elapsed)
        glc = glc_planner().solve(problem).cost.total
        cost = result.cost.total if result.cost else None
        if cost:
            ratios.append(cost / glc)
        stats = result.stats
        print(
            f"  {seed:4d} {elapsed:8.2f} {elapsed / stats['nodes'] * 1e6:8.0f} {peak:9.1f} "
            f"{stats['nodes']:6d} {stats['rewires']:7d} {cost or '-':>6} {glc:6d} "
            f"{stats.get('nodes_to_first_solution', '-'):>7}"
        )
    line = f"  median: {statistics.median(seconds):.2f} s"
    if peaks:
        line += f", peak {statistics.median(peaks):.1f} MiB"
    if ratios:
        line += f", cost / GLC cost {statistics.median(ratios):.3f}"
    print(line)
    return 0


# The RRT* rows of `tilebots bench scale` (bench/scale.py calls scale_rows): what the CLI
# costs at 10,000 nodes on 30x30 with n = 15, with and without --save, and one RRT* and
# improver iteration at 200x200 with n = 1,000 under a time limit.
RRT_TARGETS = "planner <= 1.5 s, CLI <= 2 s; --save <= +5 % beyond the rerun import"
LARGE = (200, 1_000)


def scale_rows(args: argparse.Namespace, folder: Path, repeat: int = 3) -> list[str]:
    """Lines for `bench scale`: medians of ``repeat`` CLI runs (CPU: user + system)."""
    small = folder / "rrt-30x30-n15.map"
    write_map(generate(GeneratorSettings(30, 30, 15, obstacle_density=0.3), 0), small)
    plan, recording = folder / "rrt.json", folder / "rrt.rrd"
    argv = ["plan", str(small), "--planner", "rrt*", "--nodes", "10000", "--seed", "0"]
    plain, saved, planner, empty = [], [], [], []
    for _ in range(repeat):
        plain.append(measure([*argv, "-o", str(plan)], 600))
        planner.append(json.loads(plan.read_text())["stats"]["seconds"])
        saved.append(measure([*argv, "-o", str(plan), "--save", str(recording)], 600))
        # the same command at 10 nodes: start-up, the rerun import and the session
        tiny = ["plan", str(small), "--planner", "rrt*", "--nodes", "10", "--seed", "0"]
        without = measure([*tiny, "-o", str(plan)], 600)
        empty.append((without, measure([*tiny, "--save", str(folder / "tiny.rrd")], 600)))
    cpu = statistics.median(found.cpu for found in plain)
    cpu_saved = statistics.median(found.cpu for found in saved)
    fixed = statistics.median(with_save.cpu - without.cpu for without, with_save in empty)
    lines = [
        f"  rrt* 10,000 nodes, 30x30 n=15 (targets: {RRT_TARGETS}), median of {repeat}:",
        f"    planner {statistics.median(planner):.2f} s; CLI {_figures(plain)}",
        f"    --save: CLI {_figures(saved)}; rerun import and session {fixed:.2f} s CPU; "
        f"beyond them {(cpu_saved - cpu - fixed) / cpu:+.1%} of the run's CPU; "
        f".rrd {recording.stat().st_size / 2**20:.1f} MiB",
    ]
    if LARGE in args.sizes:
        lines += _large_rows(folder)
    return lines


SCALE_ROWS.append(scale_rows)


def _figures(found: list[Measured]) -> str:
    return (
        f"{statistics.median(m.seconds for m in found):.2f} s wall, "
        f"{statistics.median(m.cpu for m in found):.2f} s CPU, "
        f"{statistics.median(m.megabytes for m in found):.0f} MB peak"
    )


def _large_rows(folder: Path) -> list[str]:
    """RRT* and `best` at 200x200, n = 1,000, 20 % obstacles (bench scale's map): the time
    per iteration and how closely the time limit is kept."""
    side, n = LARGE
    path = folder / f"rrt-{side}x{side}-n{n}.map"
    write_map(generate(GeneratorSettings(side, side, n, obstacle_density=0.2), 0), path)
    plan = folder / "rrt-large.json"
    lines = [f"  {side}x{side} n={n} (target: one iteration <= 50 ms, the time limit +5 %):"]
    # Seeded: from random samples alone RRT* rarely reaches a plan of 1,000 tiles in
    # seconds; the iterations after the seed are what is timed.
    argv = ["plan", str(path), "--planner", "rrt*", "--init-solution", "--time-limit", "30"]
    found = measure([*argv, "-o", str(plan)], 600)
    if found.status == 0:
        stats = json.loads(plan.read_text())["stats"]
        after = stats["seconds"] - stats["time_to_first_solution"]
        lines.append(
            f"    rrt* seeded --time-limit 30: {_figures([found])}; {stats['iterations']} "
            f"iterations after the seed, {after / max(1, stats['iterations']) * 1000:.0f} ms "
            f"each; planner {stats['seconds']:.1f} s ({stats['seconds'] / 30 - 1:+.1%})"
        )
    glc = folder / "glc-large.json"
    measure(["plan", str(path), "--planner", "glc", "-o", str(glc)], 600)
    argv = ["plan", str(path), "--planner", "best", "--time-limit", "60", "-o", str(plan)]
    found = measure(argv, 900)
    if found.status == 0:
        document = json.loads(plan.read_text())
        total, glc_total = document["cost"]["total"], json.loads(glc.read_text())["cost"]["total"]
        stats = document["stats"]
        lines.append(
            f"    best --time-limit 60: {_figures([found])}; planner {stats['seconds']:.1f} s "
            f"({stats['seconds'] / 60 - 1:+.1%}); total {total} against GLC's {glc_total} "
            f"({total / glc_total - 1:+.2%}); winner {stats.get('winner')}"
        )
    return lines
