"""`plan --robots K` and `run --robots K` with `--objective`: the plan whose schedule is
shortest is written and run, the cheaper plan that takes longer is said, `total` keeps the
planner's plan, and the refusals are one line."""

from __future__ import annotations

import json

import pytest
from tilebots.bridge.cli import main
from tilebots.executor.core.schedule import read_schedule
from tilebots.maps.mapfile import read_map
from tilebots.planner.plan import read_plan
from tilebots.planner.problem import Problem
from tilebots.planner.validator import validate_document

from tests.executor.checker import problems_of

# The optimal plan costs 10 and takes 2 robots 9 ticks; GLC's costs 11 and takes them 7
# (tests/executor/test_objective.py).
MAP = "; name: objective\n...#...#.\n....gg...\n....gbs..\n....sb...\n....s....\n....#....\n"


@pytest.fixture
def map_file(tmp_path):
    path = tmp_path / "objective.map"
    path.write_text(MAP)
    return path


def test_plan_for_two_robots_writes_the_shorter_schedules_plan(map_file, tmp_path, capsys):
    out = tmp_path / "plan.json"
    argv = ["plan", str(map_file), "--planner", "optimal", "--robots", "2", "-o", str(out)]
    assert main(argv) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("optimal: total 10") and lines[0].endswith(f"-> {out}")
    assert lines[1].startswith("objective makespan, 2 robots: glc chosen, 7 ticks, total 11")
    assert lines[2] == (
        "note: optimal is cheaper in total (10 against 11) but its schedule for 2 robots is "
        "longer (9 ticks against 7)"
    )
    document = json.loads(out.read_text())
    assert document["planner"] == {"name": "glc", "objective": "makespan", "robots": 2}
    assert document["cost"]["total"] == 11
    choice = document["stats"]["objective"]
    assert choice["chosen"] == "glc"
    assert {c["planner"]: c["makespan"] for c in choice["candidates"]} == {
        "optimal": 9,
        "glc": 7,
        "mwpm": 10,
        "glc backwards": 11,
    }
    problem = Problem.from_map(read_map(map_file))
    assert validate_document(problem, read_plan(out)).valid


def test_the_total_objective_and_one_robot_keep_the_planners_plan(map_file, tmp_path, capsys):
    for extra in (["--robots", "2", "--objective", "total"], []):
        out = tmp_path / "plan.json"
        argv = ["plan", str(map_file), "--planner", "optimal", *extra, "-o", str(out)]
        assert main(argv) == 0
        assert len(capsys.readouterr().out.strip().splitlines()) == 1
        document = json.loads(out.read_text())
        assert document["planner"]["name"] == "optimal" and document["cost"]["total"] == 10
        out.unlink()


def test_run_for_two_robots_runs_the_chosen_plan(map_file, tmp_path, capsys):
    plan_out, schedule_out = tmp_path / "run-plan.json", tmp_path / "schedule.json"
    argv = ["run", str(map_file), "--planner", "optimal", "--robots", "2", "--plan-out",
            str(plan_out), "--schedule-out", str(schedule_out),
            "--schedule-budget", "none"]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "objective makespan, 2 robots: glc chosen, 7 ticks" in out
    assert "makespan 7 ticks" in out
    assert json.loads(plan_out.read_text())["planner"]["name"] == "glc"
    problem = Problem.from_map(read_map(map_file))
    assert validate_document(problem, read_plan(plan_out)).valid
    schedule = read_schedule(schedule_out)
    assert schedule.makespan == 7 and problems_of(problem, schedule) == []
    argv += ["--json"]
    plan_out.unlink()
    schedule_out.unlink()
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["makespan"] == 7 and report["objective"]["chosen"] == "glc"


def test_refusals_are_one_line(map_file, tmp_path, capsys):
    plan_file = tmp_path / "p.json"
    assert main(["plan", str(map_file), "--planner", "glc", "-o", str(plan_file)]) == 0
    capsys.readouterr()
    cases = [
        (["run", str(map_file), "--plan", str(plan_file), "--robots", "2", "--objective",
          "makespan"], "run: --objective makespan chooses among the planners' plans"),
        (["plan", str(map_file), "--planner", "glc", "--robots", "6", "-o",
          str(tmp_path / "six.json")], "plan: robots: 6 robots are more than"),
        (["plan", str(map_file), "--planner", "glc", "--objective", "fastest"],
         "argument --objective: invalid choice"),
    ]  # fmt: skip
    for argv, needle in cases:
        try:
            status = main(argv)
        except SystemExit as stop:  # argparse's own usage errors
            status = stop.code
        assert status == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err, err
    assert not (tmp_path / "six.json").exists()


def test_the_same_seed_gives_the_same_plan_for_the_robots(map_file, tmp_path, capsys):
    files = []
    for name in ("a.json", "b.json"):
        out = tmp_path / name
        argv = ["plan", str(map_file), "--planner", "rrt*", "--nodes", "200", "--seed", "3",
                "--robots", "2", "--run-id", "R1", "-o", str(out)]  # fmt: skip
        assert main(argv) == 0
        document = json.loads(out.read_text())
        files.append((document["moves"], document["stats"]["objective"]))
    capsys.readouterr()
    assert files[0] == files[1]
    names = [c["planner"] for c in files[0][1]["candidates"]]
    assert names[0] == "rrt*" and len(names) >= 2
