"""`tilebots bench ...`: the benchmarks behind every speed and memory figure we report.

Each benchmark prints medians over repeats with the settings that produced them; none is a
test, and none asserts a time.
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import time
from collections.abc import Callable

from maps.generator import GeneratorSettings, generate
from planner.bounds import carry_lower_bound
from planner.configuration import Configuration, articulation_points, tile_distances
from planner.move import Move, check_move
from planner.problem import Problem

Configure = Callable[[argparse.ArgumentParser], None]
BENCHMARKS: dict[str, tuple[str, Callable[[argparse.Namespace], int], Configure | None]] = {}


def benchmark(name: str, help_text: str, configure: Configure | None = None):
    """Register a benchmark; ``configure`` adds its own options to its sub-command."""

    def register(function: Callable[[argparse.Namespace], int]):
        BENCHMARKS[name] = (help_text, function, configure)
        return function

    return register


# Modules that add benchmarks with @benchmark; imported when the parser is built.
BENCHMARK_MODULES: tuple[str, ...] = (
    "bridge.cli.bench_planners",
    "bridge.cli.bench_rrt",
    "bridge.cli.bench_paper",
    "bridge.cli.bench_optimality",
    "bridge.cli.bench_executor",
)


def register(commands: argparse._SubParsersAction) -> None:
    for module in BENCHMARK_MODULES:
        importlib.import_module(module)
    bench = commands.add_parser("bench", help="run a benchmark and print median figures")
    which = bench.add_subparsers(dest="benchmark", required=True, metavar="BENCHMARK")
    for name, (help_text, function, configure) in BENCHMARKS.items():
        sub = which.add_parser(name, help=help_text)
        sub.add_argument("--seeds", type=int, default=5, help="instances (seeds 0..N-1)")
        sub.add_argument("--size", type=int, default=30, help="grid side")
        sub.add_argument("--n", type=int, default=15, help="tiles")
        sub.add_argument("--obstacles", type=float, default=0.3, help="obstacle density")
        if configure is not None:
            configure(sub)
        sub.set_defaults(run=function)


def median_seconds(function: Callable[[], object], repeat: int = 7, number: int = 0) -> float:
    """Median seconds per call over ``repeat`` batches (batch size picked to last ~20 ms)."""
    if number <= 0:
        number = 1
        while True:
            began = time.perf_counter()
            for _ in range(number):
                function()
            if time.perf_counter() - began > 0.02 or number >= 1 << 20:
                break
            number *= 4
    samples = []
    for _ in range(repeat):
        began = time.perf_counter()
        for _ in range(number):
            function()
        samples.append((time.perf_counter() - began) / number)
    return statistics.median(samples)


def instances(args: argparse.Namespace, **overrides) -> list[Problem]:
    settings = GeneratorSettings(
        height=args.size, width=args.size, n=args.n, obstacle_density=args.obstacles, **overrides
    )
    return [Problem.from_map(generate(settings, seed)) for seed in range(args.seeds)]


def microseconds(seconds: float) -> str:
    return f"{seconds * 1e6:9.1f} us"


@benchmark("model", "core model: leaf detection, tile BFS, move validation, MWPM bound")
def bench_model(args: argparse.Namespace) -> int:
    rows: dict[str, list[float]] = {"leaves": [], "bfs": [], "move": [], "mwpm": []}
    for problem in instances(args):
        start, goal, workspace = problem.start, problem.goal, problem.workspace
        leaf = start.leaves()[0]
        drop = next(c for c in start.boundary() if check_move(start, Move(leaf, c)) is None)
        move = Move(leaf, drop)
        workspace.geodesic_row(0)  # the geodesic table is built once per map, not per call
        rows["leaves"].append(
            median_seconds(lambda s=start, w=workspace: articulation_points(w, s.bits, s.cells))
        )
        rows["bfs"].append(
            median_seconds(lambda s=start, w=workspace: tile_distances(w, s.bits, s.cells[0]))
        )
        rows["move"].append(
            median_seconds(
                lambda s=start, m=move, w=workspace: check_move(
                    Configuration(w, s.bits, s.cells), m
                )
            )
        )
        rows["mwpm"].append(median_seconds(lambda s=start, g=goal: carry_lower_bound(s, g)))
    print(
        f"bench model: {args.seeds} maps {args.size}x{args.size}, n={args.n}, "
        f"obstacles {args.obstacles:.0%}; median time per call"
    )
    labels = {
        "leaves": "leaf detection (articulation points)",
        "bfs": "one BFS over the tiles",
        "move": "one move validation (cold configuration)",
        "mwpm": "MWPM lower bound (geodesic, scipy)",
    }
    for key, label in labels.items():
        print(f"  {label:44s} {microseconds(statistics.median(rows[key]))}")
    return 0
