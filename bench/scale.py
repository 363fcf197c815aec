"""`tilebots bench scale`: the command line at scale - CPU time, wall time and peak memory of
each command as a subprocess, on maps of growing size, against the targets.

Two kinds of map per size, so that no figure is tuned to one generator: the project's
generator (maps/generator.py, uniform obstacles, seed 0) and :func:`two_blobs`, made here
independently of it (start and goal as two compact blobs in opposite corners). Targets, on CPU
time (user + system: what sharing the machine does not inflate) and peak resident memory:

* 200x200, n = 1,000: `plan --planner glc` 10 s and 500 MB, `show` and `validate` 5 s,
  `run --robots 4` 60 s;
* 400x400, n = 4,000: `show` and `validate` 10 s, `plan --planner glc` 30 s, all under 1 GB;
  `run --robots 4` 5 minutes and 2 GB;
* seeded RRT* with `--time-limit 30` no worse than its seed; `tilebots --help` under 0.3 s.

A command is a :class:`Case` in :data:`CASES`; a new one (another planner, the improver) is
one more entry there and, where it has one, a target in :data:`TARGETS`. Peak memory is the
child's maximum resident set (``wait4``).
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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tilebots.bench.registry import benchmark
from tilebots.maps.generator import GeneratorSettings, generate
from tilebots.maps.mapfile import write_map
from tilebots.maps.tilemap import Cell, TileMap

SIZES = ((100, 200), (200, 1_000), (400, 4_000))
"""(side, n): below, at and above the first reference size."""

TARGETS: dict[tuple[int, int], dict[str, tuple[float | None, float | None]]] = {
    (200, 1_000): {
        "show": (5.0, None),
        "validate": (5.0, None),
        "plan glc": (10.0, 500.0),
        "run --robots 4": (60.0, None),
    },
    (400, 4_000): {
        "show": (10.0, 1_000.0),
        "validate": (10.0, 1_000.0),
        "plan glc": (30.0, 1_000.0),
        "run --robots 4": (300.0, 2_000.0),
    },
}
"""(side, n) -> command -> (CPU seconds, MB); ``None``: no target."""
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


@dataclass(frozen=True)
class Files:
    """The files of one map: the map, the GLC plan the later cases read, a scratch output."""

    map: Path
    plan: Path
    scratch: Path


@dataclass(frozen=True)
class Case:
    """One command of the bench: ``argv`` from the map's files; ``seconds`` added to the
    timeout (a time limit of its own); ``needs_plan``: run only once GLC wrote its plan;
    ``remark`` a note on the row from the finished command (its output files)."""

    label: str
    argv: Callable[[Files, argparse.Namespace], list[str]]
    needs_plan: bool = True
    seconds: Callable[[argparse.Namespace], float] = lambda args: 0.0
    remark: Callable[[Files, Measured], str] = lambda files, found: ""


def seeded_remark(files: Files, found: Measured) -> str:
    """A seeded RRT* plan against its seed (the GLC plan it starts from)."""
    if found.status == 1:
        return "MISS: no plan within the limit"
    if found.status != 0:
        return ""
    document = json.loads(files.scratch.read_text())
    total, seed = document["cost"]["total"], document["stats"].get("seed_cost")
    verdict = "ok" if seed is None or total <= seed else "MISS worse than its seed"
    return f"total {total}, seed {seed}: {verdict}"


ROBOTS = ("--robots", "4")

CASES: list[Case] = [
    Case("show", lambda f, a: ["show", str(f.map), "--json"], needs_plan=False),
    Case(
        "plan glc",
        lambda f, a: ["plan", str(f.map), "--planner", "glc", "-o", str(f.plan)],
        needs_plan=False,
    ),
    Case("validate", lambda f, a: ["validate", str(f.map), str(f.plan)]),
    Case("run --robots 4", lambda f, a: ["run", str(f.map), "--plan", str(f.plan), *ROBOTS]),
    Case(
        "rrt* seeded",
        lambda f, a: [
            *("plan", str(f.map), "--planner", "rrt*", "--init-solution"),
            *("--time-limit", str(a.rrt_seconds), "-o", str(f.scratch)),
        ],
        seconds=lambda a: a.rrt_seconds,
        remark=seeded_remark,
    ),
]
"""The commands, in order (plan glc before the cases that read its plan)."""


def two_blobs(side: int, n: int, density: float, seed: int) -> TileMap:
    """A map made without maps/generator.py: uniform obstacles, then the start and the goal
    as breadth-first blobs of ``n`` free cells (shuffled within each ring) around the free
    cells nearest two points in opposite quarters, in the start's free component."""
    # Not numpy's default generator: seeded alike, the generator would draw the same obstacles.
    rng = np.random.Generator(np.random.MT19937(seed))
    blocked = rng.random((side, side)) < density
    free = ~blocked

    def blob(centre: tuple[int, int], reach: np.ndarray | None, taken: set[Cell]) -> list[Cell]:
        rows, cols = np.nonzero(free if reach is None else reach)
        nearest = int(np.argmin(np.abs(rows - centre[0]) + np.abs(cols - centre[1])))
        ring = [(int(rows[nearest]), int(cols[nearest]))]
        seen = {ring[0], *taken}
        found: list[Cell] = []
        while ring and len(found) < n:
            order = rng.permutation(len(ring))
            found.extend(ring[i] for i in order[: n - len(found)])
            following = []
            for r, c in ring:
                for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
                    near = (nr, nc)
                    if 0 <= nr < side and 0 <= nc < side and free[near] and near not in seen:
                        seen.add(near)
                        following.append(near)
            ring = following
        return found

    start = blob((side // 4, side // 4), None, set())
    component = _component(free, start[0])
    goal = blob((3 * side // 4, 3 * side // 4), component, set(start))
    if len(start) < n or len(goal) < n:
        raise ValueError(f"two blobs of {n} tiles do not fit a {side}x{side} map")
    obstacles = frozenset((int(r), int(c)) for r, c in zip(*np.nonzero(blocked), strict=True))
    name = f"blobs-{side}x{side}-n{n}-p{round(density * 100)}-s{seed}"
    return TileMap(name, side, side, obstacles, frozenset(start), frozenset(goal), ())


def _component(free: np.ndarray, cell: Cell) -> np.ndarray:
    """The free cells 4-connected to ``cell``."""
    from scipy.ndimage import label

    labels, _ = label(free)
    return labels == labels[cell]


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
    parser.set_defaults(obstacles=0.05)
    parser.add_argument(
        "--sizes",
        type=sizes_argument,
        default=SIZES,
        help="SIDE:N[,SIDE:N...] (default: 100:200,200:1000,400:4000)",
    )
    parser.add_argument(
        "--maps",
        type=maps_argument,
        default=tuple(MAKERS),
        help="generator, blobs or both, comma-separated (default: generator,blobs)",
    )
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per command")
    parser.add_argument("--rrt-seconds", type=float, default=30.0, help="RRT* --time-limit")


MAKERS: dict[str, Callable[[int, int, float], TileMap]] = {
    "generator": lambda side, n, density: generate(
        GeneratorSettings(side, side, n, obstacle_density=density), 0
    ),
    "blobs": lambda side, n, density: two_blobs(side, n, density, 0),
}
"""The map kinds: the project's generator and :func:`two_blobs`, both with seed 0."""


def sizes_argument(text: str) -> tuple[tuple[int, int], ...]:
    """``SIDE:N[,SIDE:N...]``, each side 2 to 4,096 and each n at least 2."""
    try:
        sizes = tuple((int(a), int(b)) for a, b in (part.split(":") for part in text.split(",")))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected SIDE:N[,...], found {text[:40]!r}") from None
    if not all(2 <= side <= 4_096 and n >= 2 for side, n in sizes):
        raise argparse.ArgumentTypeError("expected sides from 2 to 4,096 and n of at least 2")
    return sizes


def maps_argument(text: str) -> tuple[str, ...]:
    kinds = tuple(text.split(","))
    unknown = [kind for kind in kinds if kind not in MAKERS]
    if unknown or not kinds:
        raise argparse.ArgumentTypeError(
            f"expected {' or '.join(MAKERS)}, comma-separated, found {text[:40]!r}"
        )
    return kinds


def verdict(label: str, side: int, n: int, found: Measured) -> str:
    """``ok``, the targets missed, or nothing where the size has no target for ``label``."""
    seconds, megabytes = TARGETS.get((side, n), {}).get(label, (None, None))
    if found.status is None:
        return "MISS timed out" if seconds is not None else ""
    misses = []
    if seconds is not None and found.cpu > seconds:
        misses.append(f"> {seconds:g} s CPU")
    if megabytes is not None and found.megabytes > megabytes:
        misses.append(f"> {megabytes:g} MB")
    if seconds is None and megabytes is None:
        return ""
    return "MISS " + ", ".join(misses) if misses else "ok"


def row(kind: str, label: str, side: int, n: int, found: Measured, extra: str = "") -> str:
    """A markdown table row: the figures, the exit status, the verdict and ``extra``."""
    status = "timeout" if found.status is None else f"exit {found.status}"
    notes = "; ".join(part for part in (status, verdict(label, side, n, found), extra) if part)
    return (
        f"| {side} | {n:,} | {kind} | `{label}` | {found.cpu:.2f} s | {found.seconds:.2f} s "
        f"| {found.megabytes:.0f} MB | {notes} |"
    )


@benchmark("scale", "the CLI at 100x100 to 400x400 (n to 4,000): time and peak memory", configure)
def bench_scale(args: argparse.Namespace) -> int:
    startups = [measure(["--help"], 60) for _ in range(5)]
    print(
        f"bench scale: obstacles {args.obstacles:.0%}, seed 0; timeout {args.timeout:g} s; "
        f"rrt* seeded: --init-solution --time-limit {args.rrt_seconds:g}"
    )
    wall = statistics.median(found.seconds for found in startups)
    cpu = statistics.median(found.cpu for found in startups)
    print(f"tilebots --help: median {wall:.3f} s wall, {cpu:.3f} s CPU (target 0.3 s)")
    print("| side | n | map | command | CPU | wall | peak | notes |")
    print("| ---: | ---: | --- | --- | ---: | ---: | ---: | --- |")
    with tempfile.TemporaryDirectory() as folder:
        for side, n in args.sizes:
            for kind in args.maps:
                stem = Path(folder) / f"{kind}-s{side}-n{n}"
                files = Files(stem.with_suffix(".map"), stem.with_suffix(".json"),
                              stem.with_suffix(".out.json"))  # fmt: skip
                write_map(MAKERS[kind](side, n, args.obstacles), files.map)
                for case in CASES:
                    if case.needs_plan and not files.plan.exists():
                        continue
                    found = measure(case.argv(files, args), args.timeout + case.seconds(args))
                    remark = case.remark(files, found)
                    print(row(kind, case.label, side, n, found, remark), flush=True)
        for rows in SCALE_ROWS:
            print("\n".join(rows(args, Path(folder))), flush=True)
    return 0
