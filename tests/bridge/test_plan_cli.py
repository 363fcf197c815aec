"""`tilebots plan` with GLC, MWPMexpand and RRT*: files written, refusals, determinism."""

from __future__ import annotations

import json

import pytest
from tilebots.bridge.cli import main

STUCK = "; name: stuck\nbgb\nbsb\n"
WALL = "; name: wall\nss#..\n...#g\n....g\n"


@pytest.fixture
def maps(tmp_path):
    (tmp_path / "stuck.map").write_text(STUCK)
    (tmp_path / "wall.map").write_text(WALL)
    return tmp_path


def plan(maps, *argv) -> int:
    return main(["plan", *map(str, argv)])


def test_glc_plan_file_validates(maps, capsys):
    out = maps / "glc.json"
    assert plan(maps, maps / "stuck.map", "--planner", "glc", "-o", out) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith("glc: total 7 (pickup 4, carry 3), 3 moves; lower bound 1, gap 6;")
    assert line.endswith(f"-> {out}")
    document = json.loads(out.read_text())
    assert document["planner"]["name"] == "glc" and document["stats"]["status"] == "solved"
    assert main(["validate", str(maps / "stuck.map"), str(out)]) == 0


def test_stuck_mwpm_exits_1_and_writes_nothing(maps, capsys):
    out = maps / "mwpm.json"
    assert plan(maps, maps / "stuck.map", "--planner", "mwpm", "-o", out) == 1
    captured = capsys.readouterr()
    assert captured.out == ""  # a planner failure is a diagnostic: stderr
    assert captured.err.strip() == "tilebots: mwpm: stuck: no valid move after 0 moves"
    assert not out.exists()
    assert sorted(p.name for p in maps.iterdir()) == ["stuck.map", "wall.map"]


def test_rrt_plan_is_reproducible_and_carries_statistics(maps, capsys):
    files = []
    for name in ("a.json", "b.json"):
        out = maps / name
        args = ["--planner", "rrt*", "--nodes", "300", "--seed", "4", "--rad", "2", "-o", out]
        assert plan(maps, maps / "wall.map", *args) == 0
        files.append(json.loads(out.read_text()))
    a, b = files
    assert a["moves"] == b["moves"] and a["cost"] == b["cost"]
    for key in (
        "nodes",
        "iterations",
        "rewires",
        "nodes_to_first_solution",
        "time_to_first_solution",
        "best_cost_history",
    ):
        assert key in a["stats"]
    assert a["planner"]["rad"] == 2 and a["planner"]["seed"] == 4
    assert main(["validate", str(maps / "wall.map"), str(maps / "a.json")]) == 0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--planner", "rrt*", "--rad", "0"],
            "tilebots: error: --rad: expected an integer from 1 to 1,000, found 0",
        ),
        (
            ["--planner", "glc", "--robot-start", "0,4"],
            "tilebots: error: robot_start [0, 4] is not a start tile of map 'wall'",
        ),
        (
            ["--planner", "rrt*", "--bias-max", "2"],
            "tilebots: error: --bias-max: expected a finite number from 0 to 1, found 2.0",
        ),
        (
            ["--planner", "rrt*", "--bias-base", "0.9", "--bias-max", "0.5"],
            "tilebots: error: goal bias needs",
        ),
    ],
)
def test_bad_options_are_one_line_errors(maps, capsys, argv, message):
    out = maps / "x.json"
    assert plan(maps, maps / "wall.map", *argv, "-o", out) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("target", ["missing/x.json", "."])
def test_unwritable_output_is_refused_before_planning(maps, capsys, target, monkeypatch):
    monkeypatch.chdir(maps)
    assert plan(maps, maps / "wall.map", "--planner", "glc", "-o", target) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # refused before the planner ran
    assert captured.err.startswith(f"tilebots: error: -o {target}: ")
    assert captured.err.count("\n") == 1
    assert sorted(p.name for p in maps.iterdir()) == ["stuck.map", "wall.map"]


def test_usage_errors_are_one_line(capsys):
    with pytest.raises(SystemExit) as caught:
        main(["plan", "x.map", "--planner", "foo"])
    assert caught.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("tilebots: error: tilebots plan: argument --planner: invalid choice")


def test_planner_options_come_from_the_registry(monkeypatch):
    from tilebots.bridge.cli import build_parser
    from tilebots.bridge.cli.planning import options_from
    from tilebots.planner import registry

    args = build_parser().parse_args(["plan", "any.map", "--planner", "glc"])
    assert options_from(args) == registry.PlannerOptions()
    monkeypatch.setitem(registry.LOCAL_PLANNERS, "ring", "tilebots.planner.glc:Nothing")
    monkeypatch.setitem(registry.PLANNERS, "ring", "tilebots.planner.glc:nothing")
    # the choices are read when the parser is built, from the registry as it is then
    parser = build_parser()
    argv = ["plan", "m.map", "--planner", "ring", "--local", "ring", "--time-limit", "2"]
    args = parser.parse_args(argv)
    assert (args.planner, args.local, args.time_limit) == ("ring", "ring", 2.0)
    fields = {field.name: field for field in registry.option_fields()}
    assert set(vars(args)) >= set(fields)
    assert all(field.metadata["help"] for field in fields.values())


ROW = "; name: row\nssbgg\n"
DETOUR_PLAN = {
    "format": "tilebots-plan/1",
    "map": "row",
    "robot_start": None,
    # (0,1) -> (0,3) -> back onto (0,1)... a detour, then the real plan: (0,0)->(0,3),
    # (0,1)->(0,4)
    "moves": [
        {"pickup": [0, 0], "dropoff": [0, 3]},
        {"pickup": [0, 3], "dropoff": [0, 0]},
        {"pickup": [0, 0], "dropoff": [0, 3]},
        {"pickup": [0, 1], "dropoff": [0, 4]},
    ],
}


def test_improve_writes_a_cheaper_valid_plan(tmp_path, capsys):
    (tmp_path / "row.map").write_text(ROW)
    source, out = tmp_path / "detour.json", tmp_path / "better.json"
    source.write_text(json.dumps(DETOUR_PLAN))
    argv = ["improve", str(tmp_path / "row.map"), str(source), "-o", str(out)]
    assert main([*argv, "--time-limit", "5"]) == 0
    line = capsys.readouterr().out.strip()
    # the detour costs 3 + (0 + 3) + (0 + 3) + (2 + 3) = 14; the optimum is 8, the total bound
    assert line.startswith("improve: total 8 (pickup 2, carry 6), 2 moves;")
    assert line.endswith(f"(from 14) -> {out}")
    document = json.loads(out.read_text())
    assert document["stats"]["status"] == "optimal" and document["stats"]["stop"] == "bound_met"
    assert main(["validate", str(tmp_path / "row.map"), str(out)]) == 0


def test_improve_refuses_an_invalid_plan(tmp_path, capsys):
    (tmp_path / "row.map").write_text(ROW)
    bad = dict(DETOUR_PLAN, moves=[{"pickup": [0, 1], "dropoff": [0, 3]}])
    source, out = tmp_path / "bad.json", tmp_path / "out.json"
    source.write_text(json.dumps(bad))
    assert main(["improve", str(tmp_path / "row.map"), str(source), "-o", str(out)]) == 2
    assert "invalid plan" in capsys.readouterr().err and not out.exists()


def test_plan_with_improve_and_best(maps, capsys):
    assert plan(maps, maps / "wall.map", "--planner", "glc", "--improve", "1") == 0
    assert capsys.readouterr().out.startswith("glc: total ")
    out = maps / "best.json"
    assert plan(maps, maps / "stuck.map", "--planner", "best", "--time-limit", "20", "-o", out) == 0
    document = json.loads(out.read_text())
    assert document["cost"]["total"] == 7 and document["stats"]["status"] == "optimal"
