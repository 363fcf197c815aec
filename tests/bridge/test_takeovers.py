"""`tilebots run ... --lose ROBOT:STEP` on simulated robots: the other robot takes the lost
one's work over and the run finishes (the report says how, the action log replays to the
goal); a robot lost carrying stops the run with one line, exit 1, the actions done logged;
a bad --lose one line, exit 2, no action log."""

from __future__ import annotations

import json

import pytest
from tilebots.bridge.cli import main
from tilebots.executor.check.instants import check_action_log

ROW_MAP = "; name: row\nsss....ggg\nbbbbbbbbbb\nbbbbbbbbbb\n"
ROW_TILES = [(0, c) for c in range(3)] + [(r, c) for r in (1, 2) for c in range(10)]
ROW_GOAL = [(0, c) for c in range(7, 10)] + [(r, c) for r in (1, 2) for c in range(10)]


@pytest.fixture
def row(tmp_path):
    (tmp_path / "row.map").write_text(ROW_MAP)
    return tmp_path


def run(folder, *options):
    """The exit status of `tilebots run` on the row map, GLC's plan (``--objective total``:
    not the plan of the shortest schedule), robots on given starts."""
    try:
        return main(["run", str(folder / "row.map"), "--planner", "glc", "--robots", "2",
                     "--objective", "total", "--start", "1,2", "--start", "1,1", "--quiet",
                     *options])  # fmt: skip
    except SystemExit as usage:
        return usage.code


def test_the_other_robot_takes_the_lost_ones_work_over_and_the_run_finishes(row, capsys):
    log = row / "actions.jsonl"
    code = run(row, "--lose", "0:9", "--dispatch", "adg", "--action-log", str(log), "--json")
    assert code == 0
    report = json.loads(capsys.readouterr().out.splitlines()[-1])
    dispatched = report["dispatch"]
    assert dispatched["outcome"] == "finished" and dispatched["lost"] == [0]
    (takeover,) = dispatched["takeovers"]
    assert takeover["status"] == "rescheduled" and takeover["cell"] == [1, 5]
    text = log.read_text()
    assert len(text.splitlines()) == dispatched["actions"]
    assert check_action_log(text, [(1, 2), (1, 1)], ROW_TILES, ROW_GOAL) == []


def test_the_report_tells_the_takeover_in_a_line(row, capsys):
    assert run(row, "--lose", "0:9") == 0
    (line,) = [x for x in capsys.readouterr().out.splitlines() if x.startswith("takeover: ")]
    assert line.startswith(
        "takeover: robot 0 lost at [1, 5] (or [1, 4], where it was moving): the 1 move left "
        "rescheduled for the other robot"
    )


def test_a_robot_lost_carrying_stops_the_run_with_one_line_and_the_actions_logged(row, capsys):
    log = row / "actions.jsonl"
    assert run(row, "--lose", "0:3", "--action-log", str(log)) == 1
    err = capsys.readouterr().err
    assert err.strip() == (
        "tilebots: robot failed: robot 0 lost at [1, 4] (or [1, 5], where it was moving): it "
        "carries a tile; no way on without it"
    )
    done = [json.loads(line) for line in log.read_text().splitlines()]
    assert [(e["robot"], e["sequence"]) for e in done if e["robot"] == 0] == [
        (0, 0),
        (0, 1),
        (0, 2),
    ]


@pytest.mark.parametrize(
    ("lose", "says"),
    [
        ("x", "argument --lose: 'x': expected ROBOT:STEP, two whole numbers >= 0"),
        ("1:-2", "argument --lose: '1:-2': expected ROBOT:STEP"),
        ("0:1,0:2", "argument --lose: '0:2': robot 0 twice"),
        ("5:3", "--lose: no robot 5 (the run has 2 robots: 0 to 1)"),
        ("1:999", "--lose 1:999: robot 1 has "),
    ],
)
def test_a_bad_lose_is_one_line_and_no_log(row, capsys, lose, says):
    log, schedule = row / "actions.jsonl", row / "schedule.json"
    code = run(row, "--lose", lose, "--action-log", str(log), "--schedule-out", str(schedule))
    err = capsys.readouterr().err
    assert code == 2 and says in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err and not log.exists() and not schedule.exists()


def test_lose_with_robots_over_zenoh_is_refused_before_any_work(row, capsys):
    schedule = row / "schedule.json"
    code = run(row, "--lose", "0:3", "--zenoh", "--schedule-out", str(schedule))
    err = capsys.readouterr().err
    assert code == 2 and err.strip() == (
        "tilebots: error: --lose: simulated robots only (not with --zenoh, --journal or --resume)"
    )
    assert not schedule.exists()


def test_reorder_with_lockstep_dispatch_is_refused_in_one_line(row, capsys):
    code = run(row, "--dispatch", "lockstep", "--reorder")
    err = capsys.readouterr().err
    assert code == 2 and err.strip() == (
        "tilebots: error: --reorder: it reorders ADG dispatch only, not --dispatch lockstep"
    )


def test_the_executed_plan_is_written_only_when_the_schedule_was_carried_out(row, capsys):
    executed = row / "executed.json"
    assert run(row, "--lose", "0:9", "--executed-plan-out", str(executed)) == 0
    err = capsys.readouterr().err
    assert not executed.exists() and err.strip() == (
        f"tilebots: {executed} not written: the run did not carry the schedule out as planned"
    )
    assert run(row, "--dispatch", "adg", "--executed-plan-out", str(executed)) == 0
    assert main(["validate", str(row / "row.map"), str(executed)]) == 0


def test_bridge_jitter_above_the_latency_is_refused_before_any_work(row, capsys):
    schedule = row / "schedule.json"
    code = run(row, "--zenoh", "--bridge-latency", "5", "--bridge-jitter", "20",
               "--schedule-out", str(schedule))  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.strip() == (
        "tilebots: error: --bridge-jitter 20: at most the --bridge-latency (5 ms)"
    )
    assert not schedule.exists()
