"""The run journal, a checked record: header and acknowledged ticks written as they end, read
back; every line's chained checksum, the header's fields and the order of the lines checked;
a last line cut short by a crash reported and truncated away before anything is appended;
anything else malformed, edited or forged an error saying where, never a traceback."""

from __future__ import annotations

import json
import os
import threading
import time

import pytest
from tilebots.executor.core import journal as journal_module
from tilebots.executor.core.events import Finished, RunStatus, TickEnded
from tilebots.executor.core.journal import (
    Journal,
    JournalError,
    JournalInUse,
    journal_header,
    read_journal,
    seal,
)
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


def write_sealed(path, head: dict, lines: list[dict]) -> None:
    """A journal of ``head`` and ``lines`` with correct checksums: what a careful forger or a
    buggy writer makes, so that the field checks behind the checksums are what is tested."""
    previous, out = "", []
    for line in [{"format": "tilebots-journal/2"} | head, *lines]:
        text, previous = seal(json.dumps(line, separators=(",", ":")), previous)
        out.append(text + "\n")
    path.write_text("".join(out))


def test_a_journal_reads_back_its_header_and_last_tick(tmp_path):
    path = tmp_path / "j"
    write(path, [1, 2], RunStatus.ROBOT_FAILED)
    record = read_journal(path)
    assert (record.run_id, record.map_text, record.map_name) == ("run-1", "sg\n", "m")
    assert record.schedule == SCHEDULE and record.durations == (1, 2, 3)
    assert record.endpoint == "tcp/127.0.0.1:7447"
    assert (record.last_tick, record.finished, record.cut) == (2, "robot failed", None)
    resumed = Journal(path)  # a resumed run appends, chained to the last line
    resumed(TickEnded(3))
    resumed.close()
    assert (read_journal(path).last_tick, read_journal(path).finished) == (3, None)


def test_every_line_carries_a_checksum_chained_to_the_one_before(tmp_path):
    path = tmp_path / "j"
    write(path, [1, 2])
    lines = path.read_text().splitlines()
    assert all(json.loads(line)["sum"] for line in lines)  # plain JSON lines for other tools
    assert len({json.loads(line)["sum"] for line in lines}) == 3


def test_an_existing_journal_is_never_overwritten(tmp_path):
    write(tmp_path / "j", [1])
    with pytest.raises(FileExistsError):
        Journal(tmp_path / "j", header())


def test_a_last_line_cut_short_is_reported_and_truncated_before_appending(tmp_path):
    path = tmp_path / "j"
    write(path, [1, 2])
    with open(path, "a") as file:
        file.write('{"tick":3')  # the crash came mid-write
    record = read_journal(path)
    assert record.last_tick == 2
    assert record.cut is not None and ":4: a line cut short, 9 bytes" in record.cut
    resumed = Journal(path, record=record)
    resumed(TickEnded(3))
    resumed.close()
    assert '{"tick":3{"tick"' not in path.read_text()  # never appended to
    again = read_journal(path)
    assert (again.last_tick, again.cut) == (3, None)


def test_a_whole_line_without_its_newline_counts_as_cut(tmp_path):
    path = tmp_path / "j"
    write(path, [1, 2])
    path.write_bytes(path.read_bytes()[:-1])
    record = read_journal(path)
    assert record.last_tick == 1 and record.cut is not None and ":3:" in record.cut


@pytest.mark.parametrize(
    "edit,message",
    [
        (lambda lines: lines[:2] + lines[3:], r":3: checksum mismatch"),  # a tick dropped
        (lambda lines: [lines[0], lines[2], lines[1], lines[3]], r":2: checksum mismatch"),
        (lambda lines: [lines[0], lines[1].replace(":1,", ":2,"), *lines[2:]], r":2: checksum"),
        (lambda lines: [lines[0].replace('"wait"', '"move"', 1), *lines[1:]], r":1: checksum"),
        (
            lambda lines: [*lines, '{"finished":"finished","tick":4,"message":"x"}'],
            r":5: a line without its checksum",
        ),
        (lambda lines: [*lines, "garbage"], r":5: a line without its checksum"),
    ],
    ids=["dropped", "reordered", "edited-tick", "edited-schedule", "forged-end", "garbage"],
)
def test_an_edited_dropped_reordered_or_forged_line_is_found(tmp_path, edit, message):
    path = tmp_path / "j"
    write(path, [1, 2, 3])
    lines = edit(path.read_text().splitlines())
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(JournalError, match=message):
        read_journal(path)


@pytest.mark.parametrize(
    "lines,message",
    [
        ([{"tick": 1}, {"tick": 3}], r":3: tick 3 after tick 1"),
        ([{"tick": 9}], r":2: expected \{'tick': t\} with t a tick"),
        ([{"tick": True}], r":2: expected \{'tick': t\}"),
        (
            [{"tick": 1}, {"finished": "finished", "tick": 1, "message": "x"}],
            r":3: finished at tick 1 of a schedule of 4 ticks",
        ),
        (
            [{"tick": 1}, {"finished": "robot failed", "tick": 3, "message": "x"}],
            r":3: a run's end at tick 3 after tick 1",
        ),
        ([{"finished": "won", "tick": 0, "message": "x"}], r":2: finished: expected one of"),
        (
            [
                {"tick": 1},
                {"tick": 2},
                {"tick": 3},
                {"tick": 4},
                {"finished": "finished", "tick": 4, "message": "x"},
                {"tick": 4},
            ],
            r":7: a line after the run finished",
        ),
        (
            [{"tick": 1, "x": json.loads("[" * 65 + "]" * 65)}],
            r":2: not valid JSON \(nested deeper than 64 levels\)",
        ),
    ],
)
def test_malformed_lines_with_good_checksums_are_named(tmp_path, lines, message):
    path = tmp_path / "j"
    write_sealed(path, header(), lines)
    with pytest.raises(JournalError, match=message):
        read_journal(path)


@pytest.mark.parametrize(
    "change,message",
    [
        ({"run_id": ""}, r":1: run_id: expected 1-64 letters, digits"),
        ({"run_id": "*"}, r":1: run_id: expected 1-64"),
        ({"run_id": "**"}, r":1: run_id: expected 1-64"),
        ({"run_id": "a/b"}, r":1: run_id: expected 1-64"),
        ({"run_id": 7}, r":1: run_id: expected 1-64"),
        ({"durations": [True, 1, 1]}, r":1: durations: expected \[move, pick, place\] ticks"),
        ({"durations": [1, 1]}, r":1: durations: expected"),
        ({"durations": [1, 1, 101]}, r":1: durations: expected"),
        ({"endpoint": 5}, r":1: endpoint: expected null or an endpoint string"),
        ({"endpoint": ""}, r":1: endpoint: expected null"),
        ({"map_text": None}, r":1: map_text: expected a string"),
        ({"plan": []}, r":1: plan: expected an object"),
        ({"plan": {"run_id": "other"}}, r":1: plan: run_id 'other' is not the journal's"),
        ({"schedule": {"format": "x"}}, r":1: schedule: format: expected"),
        ({"schedule": SCHEDULE.to_json() | {"run_id": "other"}}, r"schedule: run_id 'other'"),
        ({"plan": {"stats": json.loads("[" * 70 + "]" * 70)}}, r":1: not valid JSON \(nested"),
    ],
)
def test_a_bad_header_field_is_one_error_naming_it(tmp_path, change, message):
    path = tmp_path / "j"
    write_sealed(path, header() | change, [{"tick": 1}])
    with pytest.raises(JournalError, match=message):
        read_journal(path)


def test_a_header_without_a_field_or_with_a_repeated_key_is_refused(tmp_path):
    path = tmp_path / "j"
    head = header()
    del head["durations"]
    write_sealed(path, head, [])
    with pytest.raises(JournalError, match=r":1: the header has no durations"):
        read_journal(path)
    body = json.dumps({"format": "tilebots-journal/2"} | header(), separators=(",", ":"))
    body = body[:-1] + ',"run_id":"run-2"}'  # run_id twice
    path.write_text(seal(body, "")[0] + "\n")
    with pytest.raises(JournalError, match=r":1: not valid JSON \(duplicate key 'run_id'"):
        read_journal(path)


def test_a_file_that_is_no_journal_is_refused(tmp_path):
    path = tmp_path / "j"
    path.write_text(json.dumps({"format": "tilebots-plan/1"}) + "\n")
    with pytest.raises(JournalError, match=r":1: not a tilebots-journal/2 file"):
        read_journal(path)
    path.write_bytes(b"\xff\xfe")
    with pytest.raises(JournalError, match=r":1: not a journal \(no whole first line\)"):
        read_journal(path)
    path.write_bytes(b"")
    with pytest.raises(JournalError, match=r":1: not a journal"):
        read_journal(path)


def test_a_journal_of_the_format_before_checksums_is_refused_with_why(tmp_path):
    path = tmp_path / "j"
    old = {"format": "tilebots-journal/1"} | header()
    path.write_text(json.dumps(old, separators=(",", ":")) + '\n{"tick":1}\n')
    with pytest.raises(JournalError, match=r":1: a tilebots-journal/1 journal, written without"):
        read_journal(path)


def test_a_device_or_fifo_is_refused_at_once_and_a_huge_file_by_its_size(tmp_path, monkeypatch):
    with pytest.raises(JournalError, match=r"^/dev/zero: journal file is not a regular file"):
        read_journal("/dev/zero")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    outcome: list[BaseException] = []

    def read() -> None:
        try:
            read_journal(fifo)
        except JournalError as error:
            outcome.append(error)

    reader = threading.Thread(target=read, daemon=True)
    began = time.monotonic()
    reader.start()
    reader.join(timeout=10)
    assert not reader.is_alive() and time.monotonic() - began < 5  # no writer awaited
    assert "journal file is not a regular file" in str(outcome[0])
    path = tmp_path / "j"
    write(path, [1])
    monkeypatch.setattr(journal_module, "MAX_JOURNAL_BYTES", 100)
    with pytest.raises(JournalError, match=r"journal file larger than the limit"):
        read_journal(path)
    with pytest.raises(JournalError, match=r"no such journal file"):
        read_journal(tmp_path / "missing")


def test_a_tick_line_past_its_size_limit_is_refused(tmp_path):
    path = tmp_path / "j"
    write_sealed(path, header(), [{"tick": 1, "pad": "x" * 70_000}])
    with pytest.raises(JournalError, match=r":2: a line of more than 65,536 bytes"):
        read_journal(path)


def test_a_journal_another_run_appends_to_is_refused_and_free_again_after(tmp_path):
    path = tmp_path / "j"
    first = Journal(path, header())
    with pytest.raises(JournalInUse, match=r"another run is appending to this journal"):
        Journal(path)
    first.close()
    Journal(path).close()  # the lock went with the first run
