"""The run-id rule of docs/formats.md (1-64 characters of A-Z a-z 0-9 _ . -, starting with a
letter or digit), one check wherever a run id enters: the options of `run`, `plan`, `watch`
and `bridge`, the `run_id` of plan and schedule files (journals: tests/executor/
test_journal.py). Each refusal is one line naming the option or the file; a valid id that
looks like a key word (`robot`) is taken."""

from __future__ import annotations

import json

import pytest
from tilebots.bridge.cli import main
from tilebots.executor.core.schedule import Schedule, ScheduleFormatError, parse_schedule
from tilebots.maps.documents import is_run_id
from tilebots.planner.plan import PlanFormatError, parse_plan
from tilebots.robots.model import Action, ActionKind

BAD = ["", "*", "**", "a/b", "x" * 65, "-lead", "sp ace", "tab\t", "é", "r$", "a\n"]
GOOD = ["robot", "a", "x" * 64, "0", "R_1.2-3", "20261216T110512-3fa2c1"]


def test_the_rule_itself():
    assert all(is_run_id(value) for value in GOOD)
    assert not any(is_run_id(value) for value in BAD)
    assert not any(is_run_id(value) for value in (None, 7, ["a"], b"a"))


@pytest.mark.parametrize("run_id", BAD)
@pytest.mark.parametrize(
    "command",
    [
        ["run", "m.map", "--run-id"],
        ["plan", "m.map", "--run-id"],
        ["watch", "--run"],
        ["bridge", "--robots", "0", "--run"],
    ],
    ids=["run", "plan", "watch", "bridge"],
)
def test_a_bad_run_id_option_is_one_line(command, run_id, capsys):
    with pytest.raises(SystemExit) as exit_:  # argparse refuses it before anything is read
        main([*command[:-1], f"{command[-1]}={run_id}"])  # "=": "-lead" is no option
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "a run id is 1-64 letters" in err and command[-1] in err
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("run_id", [*BAD, 7, True])
def test_a_bad_run_id_in_a_plan_or_schedule_file_is_one_line(run_id):
    plan = {"format": "tilebots-plan/1", "map": "m", "robot_start": None, "moves": [],
            "run_id": run_id}  # fmt: skip
    with pytest.raises(PlanFormatError, match=r"^p\.json: run_id: expected 1-64 letters"):
        parse_plan(json.dumps(plan), "p.json")
    schedule = Schedule("m", ((0, 0),), ((Action(0, ActionKind.WAIT),),)).to_json()
    with pytest.raises(ScheduleFormatError, match=r"^s\.json: run_id: expected 1-64 letters"):
        parse_schedule(json.dumps(schedule | {"run_id": run_id}), "s.json")


def test_a_run_id_that_looks_like_a_key_word_is_taken():
    plan = {"format": "tilebots-plan/1", "map": "m", "robot_start": None, "moves": [],
            "run_id": "robot"}  # fmt: skip
    assert parse_plan(json.dumps(plan)).run_id == "robot"
