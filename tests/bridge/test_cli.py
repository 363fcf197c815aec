"""The command line: validate and show, and one-line errors with no traceback."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from tilebots.bridge.cli import main

from tests.bridge.helpers import PLAN, ROW_MAP


@pytest.fixture
def files(tmp_path):
    (tmp_path / "row.map").write_text(ROW_MAP)
    (tmp_path / "plan.json").write_text(json.dumps(PLAN))
    return tmp_path


def test_validate_prints_costs(files, capsys):
    assert main(["validate", str(files / "row.map"), str(files / "plan.json")]) == 0
    out = capsys.readouterr().out
    assert out == (
        "valid: total 8 (pickup 2, carry 6), 2 moves; lower bound 6, gap 2, 1.333x the bound; "
        "total bound 8, gap 0, 1.000x\n"
    )


def test_validate_json(files, capsys):
    assert main(["validate", str(files / "row.map"), str(files / "plan.json"), "--json"]) == 0
    verdict = json.loads(capsys.readouterr().out)
    assert verdict["valid"] is True
    assert verdict["cost"] == {
        "total": 8,
        "pickup": 2,
        "carry": 6,
        "moves": 2,
        "lower_bound": 6,
        "total_lower_bound": 8,
    }
    assert (verdict["gap"], verdict["total_gap"]) == (2, 0)


def test_validate_invalid_move_exit_1(files, capsys):
    bad = dict(PLAN, moves=[{"pickup": [0, 1], "dropoff": [0, 3]}])
    (files / "bad.json").write_text(json.dumps(bad))
    assert main(["validate", str(files / "row.map"), str(files / "bad.json")]) == 1
    out = capsys.readouterr().out
    assert out.strip() == (
        "invalid: move 0 (pickup [0, 1], dropoff [0, 3]): rule 1: picking up this tile "
        "disconnects the structure (not a leaf)"
    )
    assert main(["validate", str(files / "row.map"), str(files / "bad.json"), "--json"]) == 1
    verdict = json.loads(capsys.readouterr().out)
    assert verdict["move_index"] == 0 and verdict["rule"] == "PICKUP_DISCONNECTS"


def test_show(files, capsys):
    assert main(["show", str(files / "row.map")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "ssbgg"
    assert out[1] == (
        "row: 1x5, n=3, free cells 5, overlap 1, lower bound 6 (carry, geodesic MWPM), "
        "total bound 8"
    )


@pytest.mark.parametrize(
    ("map_text", "plan_text", "expected"),
    [
        ("ss\nsg\n", None, "row.map:1:1: expected as many goal tiles as start tiles"),
        (ROW_MAP, "{not json", "plan.json:1:2: not valid JSON"),
        (ROW_MAP, '{"format": "other"}', "plan.json: format: expected 'tilebots-plan/1'"),
    ],
)
def test_errors_are_one_line_exit_2(files, capsys, map_text, plan_text, expected):
    (files / "row.map").write_text(map_text)
    if plan_text is not None:
        (files / "plan.json").write_text(plan_text)
    assert main(["validate", str(files / "row.map"), str(files / "plan.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("tilebots: error: ") and expected in err


def test_console_script_has_no_traceback(tmp_path):
    missing = tmp_path / "nope.map"
    done = subprocess.run(
        [sys.executable, "-m", "tilebots.bridge.cli", "show", str(missing)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    assert done.stderr.strip() == f"tilebots: error: {missing}: no such map file"


def test_a_plan_for_another_map_is_replayed_with_a_warning(files, capsys):
    (files / "plan.json").write_text(json.dumps(dict(PLAN, map="elsewhere")))
    assert main(["validate", str(files / "row.map"), str(files / "plan.json")]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("valid: ")
    assert captured.err == (
        f"tilebots: warning: {files / 'plan.json'} is a plan for map 'elsewhere', "
        "replayed on 'row'\n"
    )


class ClosedReader:
    """Standard output whose reader went away, as with `tilebots ... | head -1`."""

    def __init__(self, fd: int) -> None:
        self.fd = fd

    def write(self, text: str) -> int:
        raise BrokenPipeError(32, "Broken pipe")

    def flush(self) -> None:
        raise BrokenPipeError(32, "Broken pipe")

    def fileno(self) -> int:
        return self.fd


def test_a_closed_pipe_is_not_reported_as_an_error(files, monkeypatch, capsys):
    read_end, write_end = os.pipe()
    try:
        monkeypatch.setattr("sys.stdout", ClosedReader(write_end))
        assert main(["show", str(files / "row.map")]) == 1
    finally:
        os.close(read_end)
        os.close(write_end)
    assert capsys.readouterr().err == ""
