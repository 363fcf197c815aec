"""The tilebots-plan/1 reader and writer: round trip and one test per malformed document."""

from __future__ import annotations

import json

import pytest
from tilebots.planner.move import Move
from tilebots.planner.plan import (
    Plan,
    PlanDocument,
    PlanFormatError,
    parse_plan,
    read_plan,
    write_plan,
)
from tilebots.planner.validator import ValidationStatus, validate_document

from tests.conftest import make_problem

GOOD = {
    "format": "tilebots-plan/1",
    "map": "row",
    "robot_start": None,
    "moves": [{"pickup": [0, 0], "dropoff": [0, 3]}, {"pickup": [0, 1], "dropoff": [0, 4]}],
    "cost": {"total": 8, "pickup": 2, "carry": 6, "moves": 2, "lower_bound": 6},
    "planner": {"name": "hand"},
    "stats": {},
}


def test_write_read_round_trip(tmp_path):
    p = make_problem("ssbgg", name="row")
    plan = Plan((Move(0, 3), Move(1, 4)))
    doc = PlanDocument.from_plan(p, plan, {"name": "hand"}, {"nodes": 3})
    assert doc.cost == GOOD["cost"]
    path = tmp_path / "p.json"
    write_plan(doc, path)
    again = read_plan(path)
    assert again == doc
    assert json.loads(path.read_text())["format"] == "tilebots-plan/1"
    assert validate_document(p, again).valid


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (
            lambda d: d.update(format="tilebots-plan/2"),
            "x.json: format: expected 'tilebots-plan/1', found 'tilebots-plan/2'",
        ),
        (lambda d: d.pop("format"), "x.json: format: expected 'tilebots-plan/1', found None"),
        (lambda d: d.update(moves={"a": 1}), "x.json: moves: expected a list"),
        (lambda d: d["moves"].append({"pickup": [0, 1]}), "x.json: moves[2]: expected"),
        (lambda d: d["moves"][0].update(pickup=[0]), "x.json: moves[0].pickup: expected a cell"),
        (
            lambda d: d["moves"][1].update(dropoff=[0, "4"]),
            "x.json: moves[1].dropoff: expected a cell",
        ),
        (
            lambda d: d["moves"][1].update(dropoff=[True, 4]),
            "x.json: moves[1].dropoff: expected a cell",
        ),
        (lambda d: d.update(robot_start=[1, 2, 3]), "x.json: robot_start: expected a cell"),
        (lambda d: d.update(map=3), "x.json: map: expected a string"),
        (lambda d: d["cost"].update(total=1.5), "x.json: cost.total: expected an integer"),
        (lambda d: d.update(stats=[1]), "x.json: stats: expected an object"),
    ],
)
def test_malformed_documents(mutate, message):
    data = json.loads(json.dumps(GOOD))
    mutate(data)
    with pytest.raises(PlanFormatError) as caught:
        parse_plan(json.dumps(data), source="x.json")
    assert str(caught.value).startswith(message)


def test_not_json_names_line_and_column():
    with pytest.raises(PlanFormatError, match=r"x.json:2:1: not valid JSON"):
        parse_plan('{"format":\n}', source="x.json")


def test_nan_is_rejected():
    with pytest.raises(PlanFormatError, match="NaN is not allowed"):
        parse_plan('{"format": NaN}', source="x.json")


def test_top_level_must_be_an_object():
    with pytest.raises(PlanFormatError, match="expected a JSON object, found list"):
        parse_plan("[]", source="x.json")


def test_validator_flags_moves_outside_and_wrong_costs():
    p = make_problem("ssbgg", name="row")
    data = json.loads(json.dumps(GOOD))
    data["moves"][1]["dropoff"] = [0, 9]
    result = validate_document(p, parse_plan(json.dumps(data)))
    assert result.status is ValidationStatus.INVALID_MOVE and result.move_index == 1
    assert "rule 2: the dropoff cell lies outside the workspace" in result.message

    data = json.loads(json.dumps(GOOD))
    data["cost"]["total"] = 7
    result = validate_document(p, parse_plan(json.dumps(data)))
    assert result.status is ValidationStatus.COST_MISMATCH
    assert result.message == "cost.total: the plan claims 7, the model gives 8"

    data = json.loads(json.dumps(GOOD))
    data["robot_start"] = [0, 4]
    result = validate_document(p, parse_plan(json.dumps(data)))
    assert result.status is ValidationStatus.BAD_ROBOT_START


def test_deep_nesting_is_a_one_line_error():
    with pytest.raises(PlanFormatError, match=r"x.json: not valid JSON \(nested deeper than 64"):
        parse_plan("[" * 100_000, source="x.json")


def test_long_values_are_cut_in_messages():
    data = json.loads(json.dumps(GOOD))
    data["moves"][0]["pickup"] = list(range(500))
    with pytest.raises(PlanFormatError) as caught:
        parse_plan(json.dumps(data), source="x.json")
    message = str(caught.value)
    assert len(message) < 160 and message.endswith("...")


def test_planner_block_must_be_an_object():
    data = json.loads(json.dumps(GOOD))
    data["planner"] = False
    with pytest.raises(PlanFormatError, match=r"x\.json: planner: expected an object, found False"):
        parse_plan(json.dumps(data), source="x.json")


def test_a_run_id_round_trips_and_a_bad_one_is_refused():
    text = (
        '{"format": "tilebots-plan/1", "map": "m", "robot_start": null, "moves": [], '
        '"run_id": "20261216T110512-3fa2c1"}'
    )
    document = parse_plan(text, "p.json")
    assert document.run_id == "20261216T110512-3fa2c1"
    assert parse_plan(document.dumps()).run_id == document.run_id
    assert (
        "run_id"
        not in parse_plan(text.replace(', "run_id": "20261216T110512-3fa2c1"', "")).to_json()
    )
    for bad in ('"a/b"', '"*"', "7", '""'):
        with pytest.raises(PlanFormatError, match=r"^p\.json: run_id: expected 1-64 letters"):
            parse_plan(text.replace('"20261216T110512-3fa2c1"', bad), "p.json")
