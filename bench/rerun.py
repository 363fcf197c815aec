"""`tilebots bench rerun`: what the Rerun recording costs a run, and how big its file is.

Two runs, each timed without logging and with ``--save`` (the CLI's recording session with a
file sink, closed and renamed, so the flush to disk is counted), alternately, median of
``--repeat``:

- RRT* growing ``--nodes`` nodes (default 10,000) on the first generated map of the shared
  options (30x30, n = 15, 30% obstacles), the planning logger attached;
- a ``--robots`` (default 4) robot execution of a plan of at least 1,000 moves (GLC there and
  back on the executor benchmark's 40x40, n = 150 map), the execution logger attached. The
  schedule is built once (it is the same with and without logging); the overhead is given
  against the whole execution (scheduling and driving) and against driving alone, where every
  event is logged;
- the same schedule dispatched at the robots' own pace (ADG on simulated robots, per-action
  lognormal factors of sigma 0.5, seed 0), drawn on the ``time`` timeline as well: the
  overhead against the dispatch alone.

The target is an overhead of at most 10 %.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from tilebots.bench.executor import OWN_INSTANCES, long_plan
from tilebots.bench.registry import benchmark, instances
from tilebots.executor.dispatch.delays import Delays, parse_delays
from tilebots.executor.dispatch.dispatcher import dispatch
from tilebots.executor.dispatch.graph import build_graph
from tilebots.executor.dispatch.simulation import SimulatedFleet
from tilebots.executor.driving import drive, run_started
from tilebots.executor.planning import plan_schedule
from tilebots.executor.settings import ExecutionSettings
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.planner.problem import Problem
from tilebots.planner.rrt import RRTParameters, RRTStar


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--nodes", type=int, default=10_000, help="RRT* node budget")
    parser.add_argument("--robots", type=int, default=4, help="robots of the execution")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs of each kind")


def _silent(_: str) -> None:
    """The bench prints its own lines; a session's notes would interleave."""


def timed(function: Callable[[], object]) -> tuple[float, float]:
    """Wall seconds and CPU seconds of the whole process (every thread: Rerun encodes and
    writes on threads of its own), so the CPU figure holds on a machine others share."""
    wall, cpu = time.perf_counter(), time.process_time()
    function()
    return time.perf_counter() - wall, time.process_time() - cpu


def compare(
    repeat: int, plain: Callable[[], object], saved: Callable[[Path], object], folder: Path
) -> tuple[tuple[float, float], tuple[float, float], int]:
    """Median (wall, CPU) seconds without and with ``--save`` (runs alternate, so a busy
    machine slows both alike) and the size of the last file written."""
    without, with_save = [], []
    path = folder / "bench.rrd"
    for _ in range(repeat):
        without.append(timed(plain))
        with_save.append(timed(lambda: saved(path)))

    def median(runs: list[tuple[float, float]]) -> tuple[float, float]:
        return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)

    return median(without), median(with_save), path.stat().st_size


def report(
    what: str,
    without: tuple[float, float],
    with_save: tuple[float, float],
    size: int,
    base: float = 0.0,
) -> None:
    figures = []
    for kind, plain, saved in (("wall", without[0], with_save[0]), ("CPU", without[1],
                                                                     with_save[1])):  # fmt: skip
        overhead = (saved - plain) / (plain + base)
        figures.append(f"{kind} {plain + base:.2f} s -> {saved + base:.2f} s ({overhead:+.1%})")
    print(f"  {what}: without logging -> with --save: {'; '.join(figures)}; "
          f".rrd {size / 2**20:.1f} MiB")  # fmt: skip


@benchmark("rerun", "Rerun logging overhead (--save) on RRT* and on a long execution", configure)
def bench_rerun(args: argparse.Namespace) -> int:
    # Imported here: every `tilebots` command imports the benchmark modules, and rerun is slow
    # to import.
    from tilebots.bridge.rerun_adapter.session import RecordingSession, SinkOptions

    problem = instances(args)[0]
    params = RRTParameters(max_nodes=args.nodes, seed=0)
    problem.workspace.geodesic_row(0)  # the per-map geodesic table is not what is compared

    def plan_plain() -> None:
        RRTStar(params).solve(problem)

    def plan_saved(path: Path) -> None:
        planner = RRTStar(params)
        with RecordingSession(SinkOptions(save=str(path)), _silent, _silent) as session:
            planner.solve(problem, progress=session.planning_progress("bench", problem, planner))

    _, size, n, obstacles = OWN_INSTANCES
    settings = GeneratorSettings(
        height=size, width=size, n=n, obstacle_density=obstacles, overlap="overlapping"
    )
    big = Problem.from_map(generate(settings, 0))
    long_problem, plan = long_plan(big)
    execution = ExecutionSettings(robots=args.robots)
    began = time.process_time()
    scheduled = plan_schedule(long_problem, plan, execution)
    scheduling = time.process_time() - began  # CPU: the wall clock of a shared machine varies
    if scheduled.schedule is None:
        print(f"bench rerun: the long plan cannot be scheduled: {scheduled.message}")
        return 1

    def run_plain() -> None:
        drive(long_problem, plan, scheduled, execution.durations, run_id="bench")

    def run_saved(path: Path) -> None:
        with RecordingSession(SinkOptions(save=str(path)), _silent, _silent) as session:
            observer = session.execution_observer("bench")
            drive(long_problem, plan, scheduled, execution.durations, [observer], run_id="bench")

    schedule = scheduled.schedule
    graph = build_graph(schedule, execution.durations)
    delays = Delays(parse_delays("lognormal:0.5"), 0, schedule.robots)
    started = run_started(long_problem, plan, schedule, execution.durations, "bench")

    def dispatched(observers: list) -> None:
        for observer in observers:
            observer(started)
        fleet = SimulatedFleet(schedule.starts, delays.seconds)
        dispatch(graph, fleet, observers, assignments=scheduled.assignments)

    def dispatch_saved(path: Path) -> None:
        with RecordingSession(SinkOptions(save=str(path)), _silent, _silent) as session:
            dispatched([session.execution_observer("bench")])

    print(
        f"bench rerun: RRT* {args.nodes} nodes on {problem.name} ({args.size}x{args.size}, "
        f"n={args.n}); {args.robots} robots, {len(plan.moves)} moves on {size}x{size}, n={n}, "
        f"makespan {scheduled.schedule.makespan}; median of {args.repeat}"
    )
    with tempfile.TemporaryDirectory() as folder:
        report("RRT*", *compare(args.repeat, plan_plain, plan_saved, Path(folder)))
        without, with_save, rrd = compare(args.repeat, run_plain, run_saved, Path(folder))
        report(f"execution (scheduling {scheduling:.2f} s + driving)", without, with_save, rrd,
               scheduling)  # fmt: skip
        report("  driving alone", without, with_save, rrd)
        paced = compare(args.repeat, lambda: dispatched([]), dispatch_saved, Path(folder))
        report("ADG dispatch (lognormal 0.5), the time timeline too", *paced)
    return 0
