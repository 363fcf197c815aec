"""`tilebots bench zenoh`: command-to-acknowledgement round trips on loopback, lockstep ticks
per second with 1 and 4 robots, and the run journal's cost per tick.

The bridges are reference bridges in their own processes (as in the embedded default), with
no simulated latency, so the figures are the protocol's and Zenoh's own cost.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

from tilebots.bench.registry import benchmark
from tilebots.bridge.cli.spawning import bridge_command
from tilebots.bridge.zenoh_adapter.fleet import FleetSettings, ZenohFleet
from tilebots.bridge.zenoh_adapter.protocol import (
    SessionSettings,
    free_loopback_port,
    loopback_endpoint,
    open_session,
)
from tilebots.executor.core.events import RunStarted, TickEnded
from tilebots.executor.core.journal import Journal
from tilebots.robots.model import Action


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--ticks", type=int, default=500, help="ticks per lockstep run")


def idle_run(run: str, robots: int, ticks: int) -> RunStarted:
    """A run whose robots wait ``ticks`` times on a 1 x (robots + 1) line of tiles."""
    cells = tuple((0, c) for c in range(robots + 1))
    waits = tuple(tuple(Action.wait(r) for r in range(robots)) for _ in range(ticks))
    return RunStarted(
        run, "line", 1, robots + 1, (), cells, cells, cells[:robots], (), (1, 1, 1), waits
    )


def lockstep(robots: int, ticks: int) -> list[float]:
    """Seconds per tick of a lockstep run with ``robots`` bridge processes."""
    run = f"bench-{robots}-{os.getpid()}"
    endpoint = loopback_endpoint(free_loopback_port())
    session = open_session(SessionSettings("peer", listen=(endpoint,)))
    bridges = [
        subprocess.Popen(
            bridge_command(run, (r,), endpoint, "--idle-timeout", "5"), stdin=subprocess.DEVNULL
        )
        for r in range(robots)
    ]
    try:
        started = idle_run(run, robots, ticks)
        with ZenohFleet(session, started, FleetSettings(presence_timeout=60)) as fleet:
            fleet.wait_for_bridges()
            fleet.states()
            samples = []
            for index, actions in enumerate(started.ticks):
                began = time.perf_counter()
                fleet.perform(actions, index + 1)
                samples.append(time.perf_counter() - began)
            return samples
    finally:
        for bridge in bridges:
            bridge.terminate()
        for bridge in bridges:
            bridge.wait(timeout=10)
        session.close()


def journal_costs(ticks: int, sync: bool) -> list[float]:
    with tempfile.TemporaryDirectory() as folder:
        journal = Journal(os.path.join(folder, "bench.journal"), {"run_id": "bench"}, sync)
        samples = []
        for tick in range(1, ticks + 1):
            began = time.perf_counter()
            journal(TickEnded(tick))
            samples.append(time.perf_counter() - began)
        journal.close()
    return samples


def quantile(samples: list[float], q: float) -> float:
    ordered = sorted(samples)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


@benchmark(
    "zenoh", "Zenoh: command round trip p50/p99, lockstep ticks/s (1, 4 robots), journal", configure
)
def bench_zenoh(args: argparse.Namespace) -> int:
    if args.ticks < 10:
        print("tilebots: error: bench zenoh: --ticks: expected at least 10", file=sys.stderr)
        return 2
    print(f"bench zenoh: loopback, reference bridges as processes, {args.ticks} ticks each")
    one = lockstep(1, args.ticks)[5:]  # the first ticks warm the routes up
    print(
        f"  round trip, 1 robot        p50 {quantile(one, 0.5) * 1e3:7.3f} ms   "
        f"p99 {quantile(one, 0.99) * 1e3:7.3f} ms   {1 / statistics.mean(one):8.0f} ticks/s"
    )
    four = lockstep(4, args.ticks)[5:]
    print(
        f"  lockstep tick, 4 robots    p50 {quantile(four, 0.5) * 1e3:7.3f} ms   "
        f"p99 {quantile(four, 0.99) * 1e3:7.3f} ms   {1 / statistics.mean(four):8.0f} ticks/s"
    )
    ratio = statistics.median(four) / statistics.median(one)
    print(f"  tick with 4 robots / tick with 1 (medians): {ratio:.2f}")
    for sync in (False, True):
        cost = statistics.median(journal_costs(args.ticks, sync)) * 1e3
        print(
            f"  journal per tick, {'write + flush + fsync' if sync else 'write + flush':22s}"
            f"median {cost:.3f} ms"
        )
    return 0
