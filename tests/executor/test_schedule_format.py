"""The ``tilebots-schedule/1`` format: round trips, and one-line errors naming what and where."""

from __future__ import annotations

import json

import pytest
from tilebots.executor.core.schedule import (
    Schedule,
    ScheduleFormatError,
    parse_schedule,
    read_schedule,
    write_schedule,
)
from tilebots.robots.model import Action, ActionKind

SCHEDULE = Schedule(
    "row",
    ((0, 2), (0, 0)),
    (
        (Action(0, ActionKind.MOVE, (0, 1)), Action.wait(1)),
        (Action(0, ActionKind.WAIT), Action(1, ActionKind.PICK, (1, 0))),
    ),
)


def test_round_trip_through_a_file(tmp_path):
    path = tmp_path / "schedule.json"
    write_schedule(SCHEDULE, path)
    assert read_schedule(path) == SCHEDULE
    data = json.loads(path.read_text())
    assert data["format"] == "tilebots-schedule/1" and data["makespan"] == 2
    assert data["robots"] == [{"id": 0, "start": [0, 2]}, {"id": 1, "start": [0, 0]}]
    assert data["ticks"][1] == [
        {"robot": 0, "action": "wait"},
        {"robot": 1, "action": "pick", "cell": [1, 0]},
    ]


def test_a_robot_missing_from_a_tick_waits():
    text = json.dumps(
        {
            "format": "tilebots-schedule/1",
            "map": "row",
            "robots": [{"id": 0, "start": [0, 2]}, {"id": 1, "start": [0, 0]}],
            "ticks": [[{"robot": 0, "action": "move", "cell": [0, 1]}]],
        }
    )
    schedule = parse_schedule(text)
    assert schedule.ticks == ((Action(0, ActionKind.MOVE, (0, 1)), Action.wait(1)),)


GOOD = {
    "format": "tilebots-schedule/1",
    "map": "row",
    "robots": [{"id": 0, "start": [0, 2]}],
    "ticks": [[{"robot": 0, "action": "move", "cell": [0, 1]}]],
    "makespan": 1,
}


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"format": "tilebots-schedule/2"}, "s.json: format: expected 'tilebots-schedule/1'"),
        ({"robots": []}, "s.json: robots: expected a non-empty list"),
        ({"robots": [{"id": 1, "start": [0, 2]}]}, "s.json: robots[0]: expected {'id': 0"),
        ({"robots": [{"id": 0, "start": [0]}]}, "s.json: robots[0].start: expected a cell"),
        ({"ticks": {}}, "s.json: ticks: expected a list"),
        ({"ticks": [[{"robot": 0, "action": "fly"}]]}, "s.json: ticks[0][0].action: expected"),
        ({"ticks": [[{"robot": 3, "action": "wait"}]]}, "s.json: ticks[0][0].robot: expected"),
        ({"ticks": [[{"robot": 0, "action": "pick"}]]}, "s.json: ticks[0][0].cell: a pick needs"),
        (
            {"ticks": [[{"robot": 0, "action": "wait"}, {"robot": 0, "action": "wait"}]]},
            "s.json: ticks[0][1]: robot 0 acts twice",
        ),
        ({"makespan": 4}, "s.json: makespan: expected 1 (the number of ticks), found 4"),
    ],
)
def test_malformed_schedules_give_one_line_errors(change, expected):
    with pytest.raises(ScheduleFormatError) as error:
        parse_schedule(json.dumps(GOOD | change), source="s.json")
    message = str(error.value)
    assert message.startswith(expected) and "\n" not in message


def test_not_json_and_missing_files(tmp_path):
    with pytest.raises(ScheduleFormatError, match=r"^s.json:1:2: not valid JSON"):
        parse_schedule("{oops", source="s.json")
    with pytest.raises(ScheduleFormatError, match="no such schedule file"):
        read_schedule(tmp_path / "absent.json")
    with pytest.raises(ScheduleFormatError, match="NaN is not allowed"):
        parse_schedule('{"format": NaN}', source="s.json")


def test_an_empty_schedule_round_trips():
    empty = Schedule("bb", ((0, 0),), ())
    assert parse_schedule(empty.dumps()) == empty
    assert json.loads(empty.dumps())["makespan"] == 0


def test_a_schedule_keeps_its_run_id():
    schedule = Schedule("m", ((0, 0),), ((Action(0, ActionKind.MOVE, (0, 1)),),), "run-7")
    assert parse_schedule(schedule.dumps()) == schedule
    assert json.loads(schedule.dumps())["run_id"] == "run-7"
    document = json.loads(schedule.dumps()) | {"run_id": "no/slashes"}
    with pytest.raises(ScheduleFormatError, match=r"^s: run_id: expected 1-64"):
        parse_schedule(json.dumps(document), "s")


def test_the_file_is_one_json_dumps_line_per_tick():
    ticks = (
        (Action(0, ActionKind.MOVE, (0, 1)), Action(1, ActionKind.PLACE, (12, 3))),
        (Action(0, ActionKind.PICK, (1, 1)), Action.wait(1)),
        (Action.wait(0), Action(1, ActionKind.MOVE, (0, 10))),
    )
    schedule = Schedule("row", ((0, 2), (0, 0)), ticks, run_id="r1")
    rows = [
        json.dumps([{"robot": a.robot, "action": a.kind.value} | (
            {} if a.cell is None else {"cell": list(a.cell)}) for a in tick])
        for tick in ticks
    ]  # fmt: skip
    head = '{"format": "tilebots-schedule/1", "map": "row", "robots": [{"id": 0, "start": '
    head += '[0, 2]}, {"id": 1, "start": [0, 0]}], "makespan": 3, "run_id": "r1", '
    assert schedule.dumps() == head + '"ticks": [\n  ' + ",\n  ".join(rows) + "\n]}\n"
    assert (
        rows[1]
        == '[{"robot": 0, "action": "pick", "cell": [1, 1]}, {"robot": 1, "action": "wait"}]'
    )
    assert list(schedule.to_json()) == ["format", "map", "robots", "ticks", "makespan", "run_id"]
