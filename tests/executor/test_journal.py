"""The run journal: header and acknowledged ticks written as they end, read back; a line cut
short by a crash is ignored; anything else malformed is an error saying where."""

from __future__ import annotations

import json

import pytest
from tilebots.executor.core.events import Finished, RunStatus, TickEnded
from tilebots.executor.core.journal import Journal, JournalError, journal_header, read_journal
from tilebots.executor.core.schedule import Schedule
from tilebots.robots.model import Action, ActionKind

SCHEDULE = Schedule("m", ((0, 0),), tuple((Action(0, ActionKind.WAIT),) for _ in range(4)), "run-1")


def header() -> dict:
    return journal_header("run-1", "sg\n", "m", {"format": "tilebots-plan/1"}, SCHEDULE,
                          (1, 2, 3), "tcp/127.0.0.1:7447")  # fmt: skip


def write(path, ticks, finished=None) -> None:
    journal = Journal(path, header())
    for tick in ticks:
        journal(TickEnded(tick))
    if finished is not None:
        journal(Finished(ticks[-1] if ticks else 0, finished, "why"))
    journal.close()


def test_a_journal_reads_back_its_header_and_last_tick(tmp_path):
    path = tmp_path / "j"
    write(path, [1, 2], RunStatus.ROBOT_FAILED)
    record = read_journal(path)
    assert (record.run_id, record.map_text, record.map_name) == ("run-1", "sg\n", "m")
    assert record.schedule == SCHEDULE and record.durations == (1, 2, 3)
    assert record.endpoint == "tcp/127.0.0.1:7447"
    assert (record.last_tick, record.finished) == (2, "robot failed")
    resumed = Journal(path)  # a resumed run appends
    resumed(TickEnded(3))
    resumed.close()
    assert (read_journal(path).last_tick, read_journal(path).finished) == (3, None)


def test_an_existing_journal_is_never_overwritten(tmp_path):
    write(tmp_path / "j", [1])
    with pytest.raises(FileExistsError):
        Journal(tmp_path / "j", header())


def test_a_last_line_cut_short_is_ignored(tmp_path):
    path = tmp_path / "j"
    write(path, [1, 2])
    with open(path, "a") as file:
        file.write('{"tic')
    assert read_journal(path).last_tick == 2


@pytest.mark.parametrize(
    "lines,message",
    [
        (['{"tick": 1}', "garbage", '{"tick": 2}'], r":3: not JSON"),
        (['{"tick": 1}', '{"tick": 3}'], r":3: tick 3 after tick 1"),
        (['{"tick": 9}'], r":2: expected \{'tick': t\} with t a tick"),
    ],
)
def test_malformed_lines_are_named(tmp_path, lines, message):
    path = tmp_path / "j"
    write(path, [])
    with open(path, "a") as file:
        file.write("\n".join(lines) + "\n")
    with pytest.raises(JournalError, match=message):
        read_journal(path)


def test_a_file_that_is_no_journal_is_refused(tmp_path):
    path = tmp_path / "j"
    path.write_text(json.dumps({"format": "tilebots-plan/1"}) + "\n")
    with pytest.raises(JournalError, match=r":1: not a tilebots-journal/1 file"):
        read_journal(path)
    path.write_bytes(b"\xff\xfe")
    with pytest.raises(JournalError, match="not UTF-8"):
        read_journal(path)
