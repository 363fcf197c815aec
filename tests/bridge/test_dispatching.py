"""`tilebots run --dispatch/--delays/--delay-seed/--action-log` on simulated robots: the
report, the action log (replayed by the independent rules), the same draws in both modes,
and every bad input one line on stderr, exit 2 and no action log."""

from __future__ import annotations

import json

import pytest
import tilebots.executor.planning as planning
from tilebots.bridge.cli import main
from tilebots.executor.check.instants import check_action_log
from tilebots.executor.core.schedule import Schedule, read_schedule
from tilebots.executor.results import ExecutionResult, ExecutionStatus
from tilebots.robots.model import Action, ActionKind

from tests.bridge.helpers import PLAN

WIDE_MAP = "; name: wide\ngsbbsg\nbbbbbb\n"
WIDE_MOVES = [{"pickup": [0, 1], "dropoff": [0, 0]}, {"pickup": [0, 4], "dropoff": [0, 5]}]
WIDE_TILES = [(0, c) for c in range(1, 5)] + [(1, c) for c in range(6)]
WIDE_GOAL = [(0, 0), (0, 2), (0, 3), (0, 5)] + [(1, c) for c in range(6)]


@pytest.fixture
def wide(tmp_path):
    (tmp_path / "wide.map").write_text(WIDE_MAP)
    (tmp_path / "wide.json").write_text(json.dumps(dict(PLAN, map="wide", moves=WIDE_MOVES)))
    return tmp_path


def run(folder, *options):
    """The exit status of `tilebots run` on the wide map (a usage error exits 2)."""
    try:
        return main(["run", str(folder / "wide.map"), "--plan", str(folder / "wide.json"),
                     "--robots", "2", "--quiet", *options])  # fmt: skip
    except SystemExit as usage:
        return usage.code


def durations(text):
    """Every action's own duration by (robot, sequence): from its start to its end."""
    found, last = {}, {}
    for entry in map(json.loads, text.splitlines()):
        robot = entry["robot"]
        begin = max(entry["sent_at"], last.get(robot, 0.0))
        found[(robot, entry["sequence"])] = round(entry["done_at"] - begin, 9)
        last[robot] = entry["done_at"]
    return found


def test_a_dispatched_run_reports_its_clock_and_logs_every_action(wide, capsys):
    log, schedule_file = wide / "actions.jsonl", wide / "schedule.json"
    assert run(wide, "--dispatch", "adg", "--delays", "slow:1:2", "--action-log", str(log),
               "--schedule-out", str(schedule_file)) == 0  # fmt: skip
    out = capsys.readouterr().out
    schedule = read_schedule(schedule_file)
    steps = sum(a.kind is not ActionKind.WAIT for tick in schedule.ticks for a in tick)
    text = log.read_text()
    assert len(text.splitlines()) == steps
    assert check_action_log(text, schedule.starts, WIDE_TILES, WIDE_GOAL) == []
    (line,) = [line for line in out.splitlines() if line.startswith("dispatch: ")]
    assert line.startswith("dispatch: adg, delays slow:1:2 (seed 0): ")
    # The two robots' jobs are apart: the run lasts as long as the slow robot's actions.
    slow = sum(1 for tick in schedule.ticks if tick[1].kind is not ActionKind.WAIT)
    assert f": {2 * slow:.2f} s on the virtual clock for {schedule.makespan} s planned" in line


def test_the_same_seed_gives_the_same_draws_in_both_modes(wide, capsys):
    figures = {}
    texts = {}
    for mode in ("adg", "lockstep"):
        log = wide / f"{mode}.jsonl"
        assert run(wide, "--dispatch", mode, "--delays", "lognormal:0.5,stops:2",
                   "--delay-seed", "11", "--action-log", str(log), "--json") == 0  # fmt: skip
        figures[mode] = json.loads(capsys.readouterr().out)["dispatch"]
        texts[mode] = log.read_text()
    assert durations(texts["adg"]) == durations(texts["lockstep"])
    assert figures["adg"]["seconds"] <= figures["lockstep"]["seconds"]
    assert figures["adg"]["status"] == figures["lockstep"]["status"] == "finished"
    log = wide / "other.jsonl"
    assert run(wide, "--dispatch", "adg", "--delays", "lognormal:0.5,stops:2",
               "--delay-seed", "12", "--action-log", str(log)) == 0  # fmt: skip
    assert durations(log.read_text()) != durations(texts["adg"])


@pytest.mark.parametrize(
    ("options", "says"),
    [
        (["--delays", "lognormal:x"], "argument --delays: 'lognormal:x': SIGMA must be a number"),
        (["--delays", "slow:5:2"], "--delays: slow:5: no robot 5 (the run has 2 robots"),
        (["--delay-seed", "-1"], "--delay-seed: expected an integer from 0 to"),
        (["--dispatch", "fast"], "argument --dispatch: invalid choice: 'fast'"),
    ],
)
def test_a_bad_dispatch_option_is_one_line_and_no_log(wide, capsys, options, says):
    log = wide / "actions.jsonl"
    code = run(wide, *options, "--action-log", str(log))
    err = capsys.readouterr().err
    assert code == 2 and says in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err and not log.exists()


def test_a_schedule_whose_graph_cycles_is_one_line_naming_the_robots_and_no_log(
    tmp_path, capsys, monkeypatch
):
    # Four robots rotating on a square of tiles in one tick: no order carries it out.
    (tmp_path / "wide.map").write_text("; name: square\nsbg\nbb.\n")
    plan = dict(PLAN, map="square", moves=[{"pickup": [0, 0], "dropoff": [0, 2]}])
    (tmp_path / "wide.json").write_text(json.dumps(plan))
    ring = ((0, 0), (0, 1), (1, 1), (1, 0))
    ticks = (tuple(Action(r, ActionKind.MOVE, ring[(r + 1) % 4]) for r in range(4)),)
    schedule = Schedule("square", ring, ticks)
    finished = ExecutionResult(ExecutionStatus.FINISHED, "", schedule, starts=ring)
    monkeypatch.setattr(planning, "plan_schedule", lambda *args, **kw: finished)
    log = tmp_path / "actions.jsonl"
    code = main(["run", str(tmp_path / "wide.map"), "--plan", str(tmp_path / "wide.json"),
                 "--robots", "4", "--dispatch", "adg", "--action-log", str(log)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and not log.exists()
    assert "the schedule cannot run at the robots' own pace: tick 1: the robots rotate" in err
    assert "robot 0 from [0, 0] to [0, 1]" in err


def test_reordering_at_run_time_keeps_every_rule(wide, capsys):
    log, schedule_file = wide / "actions.jsonl", wide / "schedule.json"
    assert run(wide, "--dispatch", "adg", "--reorder", "--delays", "slow:0:5,stops:1",
               "--action-log", str(log), "--schedule-out", str(schedule_file),
               "--json") == 0  # fmt: skip
    figures = json.loads(capsys.readouterr().out)["dispatch"]
    assert figures["status"] == "finished" and isinstance(figures["switches"], int)
    starts = read_schedule(schedule_file).starts
    assert check_action_log(log.read_text(), starts, WIDE_TILES, WIDE_GOAL) == []
