"""`tilebots run`: execute a plan file (or plan first), print metrics, write the schedule;
every bad input is one line on stderr, a non-zero exit and no schedule file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from tilebots.bridge.cli import build_parser, main
from tilebots.executor.core.schedule import read_schedule
from tilebots.maps.mapfile import read_map
from tilebots.planner.plan import PlanDocument, write_plan
from tilebots.planner.problem import Problem
from tilebots.planner.registry import make_planner
from tilebots.planner.termination import Never

from tests.bridge.helpers import PLAN, ROW_MAP
from tests.conftest import make_problem
from tests.executor.checker import problems_of
from tests.executor.instances import block_instance, map_text

LINE_MAP = "; name: line\nsbbbbg\n"
WIDE_MAP = "; name: wide\ngsbbsg\nbbbbbb\n"


@pytest.fixture
def inputs(tmp_path):
    """The map and plan of the `validate` tests, and maps for more robots."""
    (tmp_path / "row.map").write_text(ROW_MAP)
    (tmp_path / "plan.json").write_text(json.dumps(PLAN))
    (tmp_path / "line.map").write_text(LINE_MAP)
    line_plan = dict(PLAN, map="line", moves=[{"pickup": [0, 0], "dropoff": [0, 5]}])
    (tmp_path / "line.json").write_text(json.dumps(line_plan))
    (tmp_path / "wide.map").write_text(WIDE_MAP)
    wide = [{"pickup": [0, 1], "dropoff": [0, 0]}, {"pickup": [0, 4], "dropoff": [0, 5]}]
    (tmp_path / "wide.json").write_text(json.dumps(dict(PLAN, map="wide", moves=wide)))
    return tmp_path


def test_run_a_plan_file_prints_metrics_and_writes_the_schedule(inputs, capsys):
    out_file = inputs / "sched.json"
    args = ["run", str(inputs / "row.map"), "--plan", str(inputs / "plan.json"), "--robots", "1"]
    assert main([*args, "--schedule-out", str(out_file)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(
        "run: 2 moves, 1 robot; makespan 7 ticks (lower bound 6, gap 17%); utilisation 100%"
    )
    assert lines[1].startswith("  robot 0 (start [0, 2], chosen): 3 steps (2 carrying), 2 picks")
    assert lines[-1] == f"schedule -> {out_file}"
    schedule = read_schedule(out_file)
    assert problems_of(make_problem(ROW_MAP), schedule) == []


def test_run_with_two_robots_reports_the_speed_up_as_json(inputs, capsys):
    args = ["run", str(inputs / "wide.map"), "--plan", str(inputs / "wide.json"), "--robots", "2"]
    assert main([*args, "--json", "--start", "1,1", "--start", "1,4"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["status"] == "finished" and report["starts"] == [[1, 1], [1, 4]]
    # Each robot picks next to where it starts and places one step away: 3 ticks.
    assert report["starts_chosen"] is False and report["makespan"] == 3
    assert report["single_robot_makespan"] == 3 + 7  # the second move first walks 4 steps
    assert report["speedup"] == round(report["single_robot_makespan"] / report["makespan"], 4)
    assert len(report["robots"]) == 2


def test_an_unknown_strategy_is_one_line_exit_2(inputs, capsys):
    args = ["run", str(inputs / "row.map"), "--plan", str(inputs / "plan.json")]
    with pytest.raises(SystemExit) as stop:
        main([*args, "--without", "joint,nope"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and err.count("\n") == 1
    assert "argument --without: unknown strategy 'nope' (known: segments, descent" in err


def test_no_schedule_budget_gives_the_schedule_of_the_inputs_alone(inputs, capsys):
    args = ["run", str(inputs / "wide.map"), "--plan", str(inputs / "wide.json"), "--robots", "2"]
    schedules = []
    for budget in ("none", "NONE", "86400"):
        out_file = inputs / f"sched-{budget}.json"
        assert main([*args, "--schedule-budget", budget, "--schedule-out", str(out_file)]) == 0
        schedule = read_schedule(out_file)
        schedules.append((schedule.starts, schedule.ticks))
    assert schedules[0] == schedules[1] == schedules[2]
    assert problems_of(make_problem(WIDE_MAP), schedule) == []
    parsed = build_parser().parse_args([*args, "--schedule-budget", "none"])
    assert parsed.schedule_budget is None  # no limit, not the default's 5 s
    assert build_parser().parse_args(args).schedule_budget == 5.0
    with pytest.raises(SystemExit) as stop:
        main([*args, "--schedule-budget", "soon"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "expected seconds or none, found 'soon'" in err


def test_run_without_strategies_still_writes_a_checked_schedule(inputs, capsys):
    args = ["run", str(inputs / "wide.map"), "--plan", str(inputs / "wide.json"), "--robots", "2"]
    out_file = inputs / "sched.json"
    without = "descent,reorder,parking,retiming,joint"
    assert main([*args, "--without", without, "--json", "--schedule-out", str(out_file)]) == 0
    report = json.loads(capsys.readouterr().out.splitlines()[0])
    assert report["status"] == "finished" and report["makespan"] >= 3
    assert problems_of(make_problem(WIDE_MAP), read_schedule(out_file)) == []


def test_run_plans_first_with_a_planner(inputs, capsys):
    out_file = inputs / "sched.json"
    args = ["run", str(inputs / "row.map"), "--planner", "glc", "--schedule-out", str(out_file)]
    assert main(args) == 0
    first, second = capsys.readouterr().out.splitlines()[:2]
    assert first.startswith("glc: total 8 (pickup 2, carry 6), 2 moves; lower bound 6, gap 2;")
    assert second.startswith("run: 2 moves, 1 robot")
    assert problems_of(make_problem(ROW_MAP), read_schedule(out_file)) == []


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["--plan", "PLAN", "--planner", "glc"], "run: give at most one of --plan"),
        (["--plan", "PLAN", "--robots", "3"], "run: robots: 3 robots are more than"),
        (["--plan", "PLAN", "--start", "0,4"], "run: robot 0: start [0, 4] is not a start tile"),
        (["--plan", "PLAN", "--move-ticks", "0"], "--move-ticks: expected an integer from 1 to"),
        (["--plan", "BAD"], "bad.json: invalid plan: move 0 (pickup [0, 1], dropoff [0, 3])"),
        (["--plan", "MISSING"], "missing.json: no such plan file"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_no_schedule(inputs, capsys, extra, expected):
    bad = dict(PLAN, moves=[{"pickup": [0, 1], "dropoff": [0, 3]}])
    (inputs / "bad.json").write_text(json.dumps(bad))
    names = {"PLAN": "plan.json", "BAD": "bad.json", "MISSING": "missing.json"}
    extra = [str(inputs / names[a]) if a in names else a for a in extra]
    out_file = inputs / "sched.json"
    code = main(["run", str(inputs / "row.map"), *extra, "--schedule-out", str(out_file)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("tilebots: error: ") and expected in err
    assert not out_file.exists()


def test_a_long_plan_runs_in_segments_side_by_side(tmp_path, capsys):
    problem, plan = block_instance(3, moves=24)
    (tmp_path / "block.map").write_text(map_text(problem))
    document = PlanDocument.from_plan(problem, plan, {"name": "random walk"})
    write_plan(document, tmp_path / "plan.json", [])
    out_file = tmp_path / "sched.json"
    args = ["run", str(tmp_path / "block.map"), "--plan", str(tmp_path / "plan.json")]
    args += ["--robots", "3", "--segment-moves", "8", "--workers", "2"]
    assert main([*args, "--schedule-out", str(out_file)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("run: 24 moves, 3 robots; makespan ")
    assert first.endswith(" s (3 segments side by side)")
    assert problems_of(problem, read_schedule(out_file)) == []
    assert main([*args, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["segments"] == 3


def test_blocked_robots_exit_1_without_a_schedule(inputs, capsys):
    out_file = inputs / "sched.json"
    args = ["run", str(inputs / "line.map"), "--plan", str(inputs / "line.json"), "--robots", "2"]
    assert main([*args, "--schedule-out", str(out_file)]) == 1
    captured = capsys.readouterr()
    # a diagnostic, not a result: stderr
    assert captured.out == ""
    assert captured.err.startswith("tilebots: blocked: 2 robots cannot carry out move 0")
    assert not out_file.exists()


def test_two_robots_on_a_paper_map_finish_with_relays(tmp_path, capsys):
    # GLC builds one-tile-wide bridges on map 4: two robots get past each other by relays.
    out_file = tmp_path / "sched.json"
    paper = Path(__file__).resolve().parents[2] / "maps" / "paper" / "map4.map"
    args = ["run", str(paper), "--planner", "glc", "--robots", "2", "--json"]
    assert main([*args, "--schedule-out", str(out_file)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["status"] == "finished" and report["relays"] > 0
    places = sum(robot["places"] for robot in report["robots"])
    assert places == report["moves"] + report["relays"]
    problem = Problem.from_map(read_map(paper))
    assert problems_of(problem, read_schedule(out_file)) == []


def test_blocked_with_json_prints_json(inputs, capsys):
    args = ["run", str(inputs / "line.map"), "--plan", str(inputs / "line.json"), "--robots", "2"]
    assert main([*args, "--json", "--schedule-out", str(inputs / "s.json")]) == 1
    verdict = json.loads(capsys.readouterr().out)
    assert verdict["status"] == "blocked" and verdict["message"].startswith("2 robots cannot")
    assert not (inputs / "s.json").exists()


# Found by an independent review: two robots held on one cell used to stop each other
# without end (RecursionError) inside the scheduler.
WALLED = """
    ..#ggg##....###
    ....#g##.....#.
    ..#.#gggg#...#.
    .##..#.#g....##
    #.##...........
    .....#....###..
    ##........##..#
    ...##.##.sss#..
    #.......#sss###
    .#..##...sss...
    ........#.#####
    """


def test_four_robots_on_a_walled_in_map_end_cleanly(tmp_path, capsys):
    path = tmp_path / "walled.map"
    path.write_text("\n".join(line.strip() for line in WALLED.strip().splitlines()) + "\n")
    out = tmp_path / "s.json"
    code = main(
        ["run", str(path), "--planner", "mwpm", "--robots", "4", "--schedule-out", str(out)]
    )
    captured = capsys.readouterr()
    assert code in (0, 1) and "Traceback" not in captured.err
    if code == 0:
        problem = Problem.from_map(read_map(path))
        assert problems_of(problem, read_schedule(out)) == []
    else:
        (summary,), (verdict,) = captured.out.splitlines(), captured.err.splitlines()
        assert summary.startswith("mwpm: total ")
        assert verdict.startswith("tilebots: blocked: ") and not out.exists()


def test_bad_durations_are_refused_before_planning(inputs, capsys):
    args = ["run", str(inputs / "row.map"), "--planner", "glc", "--pick-ticks", "0"]
    assert main(args) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # no planner summary: nothing was planned
    assert captured.err == (
        "tilebots: error: --pick-ticks: expected an integer from 1 to 100, found 0\n"
    )


def test_run_with_no_planner_flags_plans_no_worse_than_glc(tmp_path, capsys):
    paper = Path(__file__).resolve().parents[2] / "maps" / "paper" / "map2.map"
    schedule = tmp_path / "s.json"
    assert main(["run", str(paper), "--robots", "2", "--schedule-out", str(schedule)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    problem = Problem.from_map(read_map(paper))
    glc = make_planner("glc").solve(problem, Never()).plan.cost(problem).total
    name, total = first.split(": total ")[0], int(first.split(": total ")[1].split()[0])
    assert name in ("best", "rrt*") and total <= glc
    assert problems_of(problem, read_schedule(schedule)) == []


def test_the_executed_order_is_written_as_a_plan_that_validates(inputs, capsys):
    executed = inputs / "executed.json"
    args = ["run", str(inputs / "wide.map"), "--plan", str(inputs / "wide.json"), "--robots", "2"]
    assert main([*args, "--executed-plan-out", str(executed)]) == 0
    capsys.readouterr()
    document = json.loads(executed.read_text())
    assert document["planner"] == {"name": "executor", "robots": 2}
    assert sorted(m["pickup"] for m in document["moves"]) == [[0, 1], [0, 4]]
    assert main(["validate", str(inputs / "wide.map"), str(executed)]) == 0
