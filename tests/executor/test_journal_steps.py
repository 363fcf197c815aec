"""The journal of a run at the robots' own pace (``tilebots-journal/3``): the steps done, one
line each, read back as every robot's count; a resumed process's epoch line with the counts
it takes over; every line checked against the schedule (a robot's steps in their order, a
robot the run has, counts that only grow, a finished run with every step done), each broken
rule one error naming the line."""

from __future__ import annotations

import json

import pytest
from tilebots.executor.core.events import ActionDone, Finished, RunStarted, RunStatus
from tilebots.executor.core.journal import (
    Journal,
    JournalError,
    journal_header,
    read_journal,
    seal,
)
from tilebots.executor.core.schedule import Schedule
from tilebots.robots.model import Action, ActionKind

MOVE, WAIT = ActionKind.MOVE, ActionKind.WAIT
SCHEDULE = Schedule(
    "m",
    ((0, 0), (1, 0)),
    (
        (Action(0, MOVE, (0, 1)), Action(1, WAIT)),
        (Action(0, MOVE, (0, 0)), Action(1, MOVE, (1, 1))),
    ),
    "run-1",
)
"""Robot 0 has two steps (ticks 1 and 2), robot 1 one (tick 2; its wait is no step)."""


def header() -> dict:
    return journal_header("run-1", "ss\nss\n", "m", {"format": "tilebots-plan/1"}, SCHEDULE,
                          (1, 1, 1), None)  # fmt: skip


def started(epoch: int) -> RunStarted:
    return RunStarted("run-1", "m", 2, 2, (), (), (), SCHEDULE.starts, (), (1, 1, 1),
                      SCHEDULE.ticks, epoch=epoch)  # fmt: skip


def done(robot: int, step: int, tick: int) -> ActionDone:
    return ActionDone(tick, robot, step, "move", (0, 0), 1, 2, 0.0, 1.0, float(tick))


def test_the_steps_done_are_journalled_and_read_back_as_counts(tmp_path):
    path = tmp_path / "j"
    journal = Journal(path, header(), done=[0, 0])
    journal(started(1))
    journal(done(0, 0, 1))
    journal.close()
    first = path.read_text().splitlines()
    assert json.loads(first[0])["format"] == "tilebots-journal/3"
    assert json.loads(first[0])["dispatch"] == "adg"
    record = read_journal(path)
    assert (record.done, record.dispatch, record.epoch, record.finished) == ((1, 0), "adg", 1, None)
    assert record.last_tick == 1  # robot 1's first step is on tick 2
    # The next process finds robot 1's step done too (its state said so) and finishes.
    resumed = Journal(path, record=record, done=[1, 1])
    resumed(started(2))
    resumed(done(0, 1, 2))
    resumed(Finished(2, RunStatus.FINISHED, "the goal configuration is reached"))
    resumed.close()
    record = read_journal(path)
    assert (record.done, record.epoch, record.finished, record.last_tick) == (
        (2, 1), 2, "finished", 2,
    )  # fmt: skip
    epoch_line = json.loads(path.read_text().splitlines()[3])
    assert (epoch_line["epoch"], epoch_line["done"]) == (2, [1, 1])


def sealed(path, lines: list[dict]) -> None:
    """A version 3 journal of ``lines`` with correct sums (what a careful forger makes)."""
    previous, out = "", []
    head = {"format": "tilebots-journal/3", "dispatch": "adg"} | header()
    for line in [head, *lines]:
        text, previous = seal(json.dumps(line, separators=(",", ":")), previous)
        out.append(text + "\n")
    path.write_text("".join(out))


EPOCH = {"epoch": 1, "done": [0, 0]}


@pytest.mark.parametrize(
    ("lines", "error"),
    [
        ([EPOCH, {"robot": 0, "step": 1}], r":3: robot 0's step 1 after its 0 steps done \(of 2\)"),
        ([EPOCH, {"robot": 2, "step": 0}], r":3: expected \{'robot': r, 'step': s\} with r a"),
        ([EPOCH, {"robot": 1, "step": 0}, {"robot": 1, "step": 1}], r":4: robot 1's step 1 after"),
        ([EPOCH, {"tick": 1}], r":3: expected \{'robot': r, 'step': s\}"),
        ([{"epoch": 1, "done": [3, 0]}], r":2: done: robot 0 has 3 steps done, the journal 0 of 2"),
        ([EPOCH, {"robot": 0, "step": 0}, {"epoch": 2, "done": [0, 0]}],
         r":4: done: robot 0 has 0 steps done, the journal 1 of 2"),
        ([EPOCH, {"epoch": 1, "done": [0, 0]}], r":3: expected an epoch greater than 1"),
        ([EPOCH, {"finished": "finished", "done": [0, 0], "message": ""}],
         r":3: finished with 3 steps not done"),
        ([EPOCH, {"finished": "interrupted", "done": [1, 0], "message": ""}],
         r":3: done: robot 0 has 1 steps done, the journal 0 of 2"),
        ([EPOCH, {"finished": "gone", "done": [0, 0], "message": ""}],
         r":3: expected \{'finished'"),
    ],
)  # fmt: skip
def test_a_steps_journal_that_breaks_a_rule_is_refused_naming_the_line(tmp_path, lines, error):
    path = tmp_path / "j"
    sealed(path, lines)
    with pytest.raises(JournalError, match=error):
        read_journal(path)


def test_a_takeover_is_journalled_and_the_survivors_steps_after_it_are_not(tmp_path):
    path = tmp_path / "j"
    journal = Journal(path, header(), done=[0, 0])
    journal(started(1))
    journal(done(0, 0, 1))
    journal.take_over(1, (1, 0), "rescheduled", "robot 1 lost at [1, 0]: the rest rescheduled")
    journal(done(0, 1, 3))  # a step of the survivors' schedule, numbered on: not the journal's
    journal(Finished(3, RunStatus.FINISHED, "the goal configuration is reached"))
    journal.close()
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert [sorted(line) for line in lines[3:]] == [
        ["done", "sum", "takeover"], ["done", "finished", "message", "sum"],
    ]  # fmt: skip
    assert lines[3]["takeover"]["cell"] == [1, 0] and lines[3]["done"] == [1, 0]
    record = read_journal(path)
    assert record.taken_over == "robot 1 lost at [1, 0]: the rest rescheduled"
    assert (record.done, record.finished, record.last_tick) == ((1, 0), "finished", 2)


TAKEOVER = {"takeover": {"robot": 1, "cell": [1, 0], "message": "m"}, "done": [0, 0]}


@pytest.mark.parametrize(
    ("lines", "error"),
    [
        ([EPOCH, TAKEOVER, {"robot": 0, "step": 0}], r":4: only the run's end may follow its"),
        ([EPOCH, TAKEOVER, {"epoch": 2, "done": [0, 0]}], r":4: only the run's end may follow"),
        ([EPOCH, {"takeover": "robot 1", "done": [0, 0]}], r":3: expected \{'takeover': \{"),
        ([EPOCH, TAKEOVER | {"done": [1, 0]}], r":3: done: robot 0 has 1 steps done, the jou"),
    ],
)  # fmt: skip
def test_a_takeover_line_out_of_place_is_refused_naming_the_line(tmp_path, lines, error):
    path = tmp_path / "j"
    sealed(path, lines)
    with pytest.raises(JournalError, match=error):
        read_journal(path)
