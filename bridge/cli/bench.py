"""`tilebots bench ...`: wires the benchmarks of :mod:`tilebots.bench` into the command line."""

from __future__ import annotations

import argparse
import importlib

# Modules that add benchmarks with @benchmark; imported when the parser is built.
BENCHMARK_MODULES: tuple[str, ...] = (
    "tilebots.bench.model",
    "tilebots.bench.planners",
    "tilebots.bench.rrt",
    "tilebots.bench.paper",
    "tilebots.bench.optimality",
    "tilebots.bench.quality",
    "tilebots.bench.executor",
    "tilebots.bench.rerun",
    "tilebots.bench.scale",
    "tilebots.bench.zenoh",
    "tilebots.bench.dispatch",
)


def register(commands: argparse._SubParsersAction, benchmarks: bool = True) -> None:
    """The `bench` command; its benchmarks (and their imports) only when ``benchmarks``."""
    bench = commands.add_parser("bench", help="run a benchmark and print median figures")
    which = bench.add_subparsers(dest="benchmark", required=True, metavar="BENCHMARK")
    if not benchmarks:
        return
    for module in BENCHMARK_MODULES:
        importlib.import_module(module)
    from tilebots.bench.registry import BENCHMARKS

    for name, (help_text, function, configure) in BENCHMARKS.items():
        sub = which.add_parser(name, help=help_text)
        sub.add_argument("--seeds", type=int, default=5, help="instances (seeds 0..N-1)")
        sub.add_argument("--size", type=int, default=30, help="grid side")
        sub.add_argument("--n", type=int, default=15, help="tiles")
        sub.add_argument("--obstacles", type=float, default=0.3, help="obstacle density")
        if configure is not None:
            configure(sub)
        sub.set_defaults(run=function)
