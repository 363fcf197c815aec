"""`tilebots bench scale`: the command line at scale - wall time and peak memory of each
command as a subprocess, on generated maps of growing size, against the targets.

Targets at 200x200, n = 1,000, 20 % obstacles: `plan --planner glc` under 10 s and 500 MB,
`show` and `validate` under 5 s, `run --robots 4` under 60 s, seeded RRT* with
`--time-limit 30` no worse than its seed; `tilebots --help` under 0.3 s. The other sizes show
how time and memory grow. Peak memory is the child's maximum resident set (``wait4``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from tilebots.bench.registry import benchmark
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.maps.mapfile import write_map

# (side, n): below, at and above the reference size.
SIZES = ((100, 200), (200, 1_000), (400, 4_000))
# command -> (seconds, MB) targets at the reference size (None: no target)
TARGETS = {
    "show": (5.0, None),
    "validate": (5.0, None),
    "plan glc": (10.0, 500.0),
    "run --robots 4": (60.0, None),
    "rrt* seeded 30 s": (None, None),
}
REFERENCE = (200, 1_000)
# More rows from other benchmark modules: (args, folder) -> lines, printed after the table.
SCALE_ROWS: list = []


@dataclass(frozen=True)
class Measured:
    """One subprocess: exit status, wall seconds, CPU seconds (user + system: what contention
    for the CPU does not inflate), peak resident MB, its stdout."""

    status: int | None
    seconds: float
    cpu: float
    megabytes: float
    stdout: str


def measure(argv: list[str], timeout: float) -> Measured:
    """Run ``tilebots ARGV`` and measure it; ``status`` is ``None`` when it timed out."""
    command = [sys.executable, "-m", "tilebots.bridge.cli", *argv]
    with tempfile.TemporaryFile() as out:
        began = time.perf_counter()
        child = subprocess.Popen(command, stdout=out, stderr=subprocess.DEVNULL)
        timer = threading.Timer(timeout, child.kill)
        timer.start()
        try:
            # wait4, not wait: it also returns the child's own peak resident set.
            _, status, usage = os.wait4(child.pid, 0)
        finally:
            timer.cancel()
        child.returncode = os.waitstatus_to_exitcode(status)
        seconds = time.perf_counter() - began
        out.seek(0)
        text = out.read().decode(errors="replace")
    timed_out = seconds >= timeout
    # Linux reports ru_maxrss in KiB.
    cpu = usage.ru_utime + usage.ru_stime
    status = None if timed_out else child.returncode
    return Measured(status, seconds, cpu, usage.ru_maxrss / 1024, text)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.set_defaults(obstacles=0.2)
    parser.add_argument(
        "--sizes",
        type=sizes_argument,
        default=SIZES,
        help="SIDE:N[,SIDE:N...] (default: 100:200,200:1000,400:4000)",
    )
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per command")
    parser.add_argument("--rrt-seconds", type=float, default=30.0, help="RRT* --time-limit")


def sizes_argument(text: str) -> tuple[tuple[int, int], ...]:
    """``SIDE:N[,SIDE:N...]``, each side 2 to 4,096 and each n at least 2."""
    try:
        sizes = tuple((int(a), int(b)) for a, b in (part.split(":") for part in text.split(",")))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected SIDE:N[,...], found {text[:40]!r}") from None
    if not all(2 <= side <= 4_096 and n >= 2 for side, n in sizes):
        raise argparse.ArgumentTypeError("expected sides from 2 to 4,096 and n of at least 2")
    return sizes


def row(label: str, side: int, n: int, found: Measured, extra: str = "") -> str:
    seconds, megabytes = TARGETS.get(label, (None, None))
    verdict = ""
    if (side, n) == REFERENCE and found.status is not None:
        misses = []
        if seconds is not None and found.seconds > seconds:
            misses.append(f"> {seconds:g} s wall")
        if megabytes is not None and found.megabytes > megabytes:
            misses.append(f"> {megabytes:g} MB")
        verdict = "MISS " + ", ".join(misses) if misses else "ok"
    status = "timeout" if found.status is None else f"exit {found.status}"
    return (
        f"  {side:>4d} {n:>5d}  {label:<18s} {found.seconds:8.2f} s {found.cpu:8.2f} s "
        f"{found.megabytes:8.0f} MB"
        f"  {status:<8s} {verdict}{extra}"
    )


@benchmark("scale", "the CLI at 100x100 to 400x400 (n to 4,000): time and peak memory", configure)
def bench_scale(args: argparse.Namespace) -> int:
    startups = [measure(["--help"], 60) for _ in range(5)]
    print(f"bench scale: obstacles {args.obstacles:.0%}, seed 0; timeout {args.timeout:g} s")
    wall = statistics.median(found.seconds for found in startups)
    cpu = statistics.median(found.cpu for found in startups)
    print(f"  tilebots --help: median {wall:.3f} s wall, {cpu:.3f} s cpu (target 0.3 s)")
    print(f"  {'side':>4s} {'n':>5s}  {'command':<18s} {'wall':>10s} {'cpu':>10s} {'peak':>11s}")
    with tempfile.TemporaryDirectory() as folder:
        for side, n in args.sizes:
            settings = GeneratorSettings(side, side, n, obstacle_density=args.obstacles)
            path = Path(folder) / f"s{side}-n{n}.map"
            write_map(generate(settings, 0), path)
            plan = Path(folder) / f"s{side}-n{n}.json"
            found = measure(["show", str(path), "--json"], args.timeout)
            print(row("show", side, n, found), flush=True)
            found = measure(["plan", str(path), "--planner", "glc", "-o", str(plan)], args.timeout)
            print(row("plan glc", side, n, found), flush=True)
            if found.status != 0:
                continue
            found = measure(["validate", str(path), str(plan)], args.timeout)
            print(row("validate", side, n, found), flush=True)
            found = measure(["run", str(path), "--plan", str(plan), "--robots", "4"], args.timeout)
            print(row("run --robots 4", side, n, found), flush=True)
            rrt = Path(folder) / f"s{side}-n{n}-rrt.json"
            argv = ["plan", str(path), "--planner", "rrt*", "--init-solution"]
            argv += ["--time-limit", str(args.rrt_seconds), "-o", str(rrt)]
            found = measure(argv, args.timeout + args.rrt_seconds)
            extra = "  MISS: no plan within the limit" if found.status == 1 else ""
            if found.status == 0:
                document = json.loads(rrt.read_text())
                total, seed = document["cost"]["total"], document["stats"].get("seed_cost")
                extra = f"  total {total}, seed {seed}: " + (
                    "ok" if seed is None or total <= seed else "MISS worse than its seed"
                )
            print(row("rrt* seeded 30 s", side, n, found, extra), flush=True)
        for rows in SCALE_ROWS:
            print("\n".join(rows(args, Path(folder))), flush=True)
    return 0
