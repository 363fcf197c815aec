"""`tilebots demo` end to end in a temporary folder: exit 0, a recording that `rerun rrd verify`
accepts and that holds the tree, the tiles and the robots, a valid plan and schedule, and no
bridge process left running."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tilebots.executor.core.schedule import read_schedule
from tilebots.maps.mapfile import read_map
from tilebots.planner.plan import read_plan
from tilebots.planner.problem import Problem
from tilebots.planner.validator import validate_document

from tests.bridge.rerun_adapter.recordings import chunks, verify
from tests.executor.checker import problems_of

PAPER = Path(__file__).resolve().parents[2] / "maps" / "paper"


def test_the_demo_plans_executes_over_zenoh_and_records(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "tilebots.bridge.cli", "demo", "--robots", "3", "--improve", "3"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    out = done.stdout
    run_id = next(line.split(": ")[1] for line in out.splitlines() if line.startswith("run id:"))
    for needle in ("lower bound", "total bound", "makespan", "speed-up", "journal ->",
                   "recording ->", "dispatch: adg"):  # fmt: skip
        assert needle in out, needle
    # RRT* and then the improver: cheaper than the 3,000-node tree's own plan (58 on map1);
    # for 3 robots the plan whose schedule is shortest is run, and the output says which.
    planned = out.splitlines()[0]
    assert planned.startswith("rrt*: total ") and int(planned.split()[2]) < 58, planned
    assert "objective makespan, 3 robots: " in out
    recording = tmp_path / f"demo-{run_id}.rrd"
    verify(recording)
    entities = chunks(recording)
    for entity in ("world/tree/nodes", "world/tree/edges", "world/tiles", "world/robots"):
        assert entity in entities, entity
    problem = Problem.from_map(read_map(PAPER / "map1.map"))
    document = read_plan(tmp_path / f"demo-{run_id}.plan.json")
    assert document.run_id == run_id and validate_document(problem, document).valid
    schedule = read_schedule(tmp_path / f"demo-{run_id}.schedule.json")
    assert schedule.run_id == run_id and schedule.robots == 3
    assert problems_of(problem, schedule) == []
    # The bridges were reaped: no process of this run is left.
    left = subprocess.run(["pgrep", "-f", f"bridge --run {run_id}"], capture_output=True)
    assert left.returncode == 1, left.stdout


def test_the_demo_asks_for_the_improver_and_passes_the_objective_on():
    from tilebots.bridge.cli import build_parser
    from tilebots.bridge.cli.demo import demo_argv

    args = build_parser().parse_args(["demo", "--objective", "total", "--out", "."])
    argv = demo_argv(args, "R1")
    assert argv[argv.index("--planner") + 1] == "rrt*" and "--init-solution" in argv
    assert argv[argv.index("--nodes") + 1] == "3000" and argv[argv.index("--improve") + 1] == "10"
    shorter = demo_argv(build_parser().parse_args(["demo", "--improve", "2.5"]), "R1")
    assert shorter[shorter.index("--improve") + 1] == "2.5"
    assert argv[argv.index("--objective") + 1] == "total"
    assert "--objective" not in demo_argv(build_parser().parse_args(["demo"]), "R1")
