"""The action log: gathered from a run's events, written whole, read back, and every line
that does not parse refused with one error naming the file and line."""

from __future__ import annotations

import pytest
from tilebots.executor.core.schedule import Schedule
from tilebots.executor.dispatch.actionlog import (
    ActionLog,
    ActionLogError,
    LoggedAction,
    parse_action_log,
    read_action_log,
)
from tilebots.executor.dispatch.dispatcher import dispatch
from tilebots.executor.dispatch.graph import build_graph
from tilebots.executor.dispatch.simulation import SimulatedFleet
from tilebots.robots.model import Action, ActionKind

# Robot 0 walks along a row of tiles; robot 1 steps aside.
ROW = Schedule(
    "row",
    ((0, 0), (0, 3)),
    tuple(
        (Action(0, ActionKind.MOVE, (0, c)), Action(1, ActionKind.MOVE, (0, 4)) if c == 1
         else Action.wait(1))
        for c in (1, 2, 3)
    ),
)  # fmt: skip

GOOD = '{"robot":0,"action":"move","cell":[0,1],"sent":1,"done":3,"sent_at":0,"done_at":1.5}'


def test_the_log_of_a_run_is_one_line_per_action_and_reads_back(tmp_path):
    log = ActionLog()
    dispatch(build_graph(ROW), SimulatedFleet(ROW.starts), [log])
    path = tmp_path / "actions.jsonl"
    log.write(path)
    back = read_action_log(path)
    assert back == log.actions and len(back) == 4
    assert back[0] == LoggedAction(0, "move", (0, 1), 1, 4, 0.0, 1.0, 0, 1)
    assert [a.done for a in back] == sorted(a.done for a in back)


def test_a_line_of_another_tool_without_the_optional_keys_reads():
    assert parse_action_log(GOOD + "\n\n") == [LoggedAction(0, "move", (0, 1), 1, 3, 0.0, 1.5)]


@pytest.mark.parametrize(
    ("line", "says"),
    [
        ("{", "log:2:2: not valid JSON"),
        ("[1]", "log:2: expected a JSON object"),
        (GOOD.replace('"robot":0,', ""), "log:2: robot: missing"),
        (GOOD.replace('"sent":1', '"sent":-1'), "log:2: sent: expected an integer >= 0"),
        (GOOD.replace('"done_at":1.5', '"done_at":"soon"'), "log:2: done_at: expected seconds"),
        (GOOD.replace('"move"', '"jump"'), "log:2: action: expected move, pick or place"),
        (GOOD.replace('[0,1]', '[0]'), "log:2: cell: expected a cell [row, col]"),
        (GOOD.replace('"done":3', '"done":1'), "log:2: done before sent"),
        (GOOD.replace('"sent":1,', '"sent":1,"sent":2,'), "log:2: not valid JSON"),
    ],
)
def test_a_line_that_does_not_parse_is_one_error_naming_its_line(line, says):
    with pytest.raises(ActionLogError) as caught:
        parse_action_log(GOOD + "\n" + line + "\n", "log")
    assert str(caught.value).startswith(says) and "\n" not in str(caught.value)


def test_a_missing_log_file_is_one_line(tmp_path):
    with pytest.raises(ActionLogError, match="no such action log file"):
        read_action_log(tmp_path / "none.jsonl")
