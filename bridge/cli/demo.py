"""`tilebots demo`: the main job on embedded defaults, in under a minute.

A bundled paper map is planned with seeded RRT* (its tree streamed to the recording) and
improved, the plan with the shortest schedule for the robots taken (--objective makespan),
executed by several robots through reference hardware bridges over Zenoh on 127.0.0.1, each
robot at its own pace on the schedule's dependency graph (60 ms a tick under seeded lognormal
delays; tiles and robots streamed), and recorded to a Rerun ``.rrd`` file in the current
folder, beside the plan, the schedule and the run journal. Nothing to install: the Zenoh peer
runs in this process, the bridges are subprocesses (reaped on every way out), and Rerun writes
a file (``--spawn`` also opens a viewer on 127.0.0.1).
"""

from __future__ import annotations

import argparse
from importlib import resources
from pathlib import Path

from tilebots.bridge.cli.choosing import add_objective_argument
from tilebots.bridge.cli.errors import CommandError
from tilebots.bridge.cli.runs import new_run_id

DEMO_MAPS = ("map1", "map2", "map3", "map4", "map5")
DEMO_NODES = 3_000
"""RRT*'s node budget: a tree that shows its shape in a few seconds."""
DEMO_IMPROVE = 10
"""Seconds of the improver after RRT* (on map1 it reaches 44, the optimum being 43)."""
DEMO_TIME_LIMIT = 12
"""RRT*'s time limit; the objective's seeded RRT* candidates get a quarter of it each."""


def bundled_map(name: str) -> Path:
    return Path(str(resources.files("tilebots.maps") / "paper" / f"{name}.map"))


def register(commands: argparse._SubParsersAction) -> None:
    demo = commands.add_parser(
        "demo", help="plan, execute with robots over Zenoh and record in Rerun, on a paper map"
    )
    demo.add_argument("--robots", type=int, default=3, help="robots (default 3)")
    demo.add_argument("--map", choices=DEMO_MAPS, default="map1", help="bundled paper map")
    demo.add_argument("--out", default=".", help="folder for the recording and files")
    demo.add_argument("--spawn", action="store_true", help="also open a Rerun viewer")
    demo.add_argument("--quiet", action="store_true", help="no progress on the terminal")
    demo.add_argument(
        "--improve",
        type=float,
        default=DEMO_IMPROVE,
        metavar="SECONDS",
        help=f"seconds of the improver after RRT* (default {DEMO_IMPROVE})",
    )
    add_objective_argument(demo)
    demo.set_defaults(run=run_demo)


def demo_argv(args: argparse.Namespace, run_id: str) -> list[str]:
    """The `tilebots run` command line the demo is."""
    folder = Path(args.out)
    if not folder.is_dir():
        raise CommandError(f"demo: {folder}: not a folder")
    stem = folder / f"demo-{run_id}"
    # The best the project plans in the demo's time, with the paper's tree in the recording:
    # seeded RRT* (GLC as the local planner) and then the improver, which is `best`'s chain
    # without the exact solver (for n <= 8; the paper maps are larger), its RRT* given a
    # tree's worth of nodes rather than a share of the time (`best` may give RRT* too little
    # time for a tree worth showing). With several robots `run` then takes, among it and the
    # other planners' plans, the one whose schedule is shortest (--objective makespan).
    argv = [
        "run", str(bundled_map(args.map)), "--robots", str(args.robots), "--zenoh",
        "--dispatch", "adg", "--bridge-latency", "60", "--bridge-jitter", "20",
        "--delays", "lognormal:0.4",
        "--planner", "rrt*", "--init-solution", "--nodes", str(DEMO_NODES),
        "--improve", f"{args.improve:g}", "--time-limit", str(DEMO_TIME_LIMIT),
        "--run-id", run_id, "--plan-out", f"{stem}.plan.json",
        "--schedule-out", f"{stem}.schedule.json", "--journal", f"{stem}.journal",
        "--save", f"{stem}.rrd",
    ]  # fmt: skip
    if args.spawn:
        argv.append("--spawn")
    if args.quiet:
        argv.append("--quiet")
    if args.objective is not None:
        argv += ["--objective", args.objective]
    return argv


def run_demo(args: argparse.Namespace) -> int:
    from tilebots.bridge.cli import build_parser

    if not 1 <= args.robots <= 8:
        raise CommandError("demo: --robots: expected 1 to 8")
    run_args = build_parser().parse_args(demo_argv(args, new_run_id()))
    return int(run_args.run(run_args) or 0)
