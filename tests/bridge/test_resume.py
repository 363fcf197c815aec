"""`run --resume` trusts nothing it reads: a cut last line is reported and truncated away, an
edited or forged journal, a schedule that breaks a rule on the journal's map, a flag that
contradicts the journal and an output that is the journal are each refused with one line
(exit 2) before one robot moves, and the journal is left as it was."""

from __future__ import annotations

import json
import os
import random
from pathlib import Path

import pytest
from tilebots.bridge.cli import main
from tilebots.executor.core.journal import Journal, JournalError, read_journal, seal

from tests.bridge.helpers import simulated_journal

SWAP = "; name: swap\nsss....\nsss....\n.......\n....ggg\n....ggg\n"


@pytest.fixture(scope="module")
def finished_journal(tmp_path_factory) -> list[str]:
    """The lines of a whole journal of a 2-robot run on simulated robots."""
    journal = simulated_journal(tmp_path_factory.mktemp("run"), SWAP, "r1")
    return journal.read_text().splitlines(keepends=True)


@pytest.fixture
def stopped(tmp_path, finished_journal) -> Path:
    """A journal that stopped after tick 10, as a killed executor leaves it (the header, the
    epoch line of the run's first process, ticks 1 to 10)."""
    path = tmp_path / "stopped.journal"
    path.write_text("".join(finished_journal[:12]))
    return path


def resealed(lines: list[str]) -> str:
    """``lines`` (JSON objects with sums) with every sum made right again, as a forger would."""
    previous, out = "", []
    for line in lines:
        data = json.loads(line)
        del data["sum"]
        text, previous = seal(json.dumps(data, separators=(",", ":")), previous)
        out.append(text + "\n")
    return "".join(out)


def refused(argv: list[str], capsys, journal: Path) -> str:
    """Run ``argv``: exit 2, one line on stderr, the journal unchanged; the line."""
    before = journal.read_bytes()
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err, captured.err
    assert journal.read_bytes() == before
    return captured.err


def test_a_cut_last_line_is_reported_truncated_and_the_run_finishes(stopped, capsys):
    with open(stopped, "a") as file:
        file.write('{"tick":11')  # the executor was killed mid-write
    assert main(["run", "--resume", str(stopped), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert f"tilebots: warning: {stopped}:13: a line cut short, 10 bytes" in err
    assert err.count("\n") == 1
    assert '{"tick":11{' not in stopped.read_text()
    record = read_journal(stopped)
    assert (record.finished, record.last_tick, record.cut) == ("finished", 41, None)
    assert main(["run", "--resume", str(stopped)]) == 0  # a second resume: already finished
    assert capsys.readouterr().out == "run r1 already finished at tick 41\n"


@pytest.mark.parametrize(
    "flags,message",
    [
        (["--robots", "7"], "run: --robots 7 contradicts the journal"),
        (["--robots=1"], "run: --robots 1 contradicts the journal"),  # the default, typed
        (["--run-id", "other"], "run: --run-id other contradicts the journal"),
        (["--move-ticks", "3"], "run: --move-ticks 3 contradicts the journal"),
        (["--start", "0,0"], "run: --start is not taken with --resume"),
        (["--schedule-out", "s.json"], "run: --schedule-out is not taken with --resume"),
        (["--time-limit", "3"], "run: --time-limit is not taken with --resume"),
        (["--journal", "other.journal"], "run: --journal other.journal is not taken"),
        (["--zenoh-listen", "tcp/127.0.0.1:7447"], "run: --zenoh-listen is not taken with"),
        (["--zenoh-connect", "tcp/127.0.0.1:7447"], "run: --zenoh-connect is not taken with"),
        (["--zenoh"], "run: --zenoh is not taken with --resume"),
    ],
)
def test_a_flag_that_contradicts_the_journal_is_refused(stopped, capsys, flags, message):
    err = refused(["run", "--resume", str(stopped), *flags], capsys, stopped)
    assert message in err


def test_flags_that_say_what_the_journal_says_are_taken(stopped, capsys):
    argv = ["run", "--resume", str(stopped), "--robots", "2", "--run-id", "r1", "--quiet"]
    assert main([*argv, "--move-ticks", "1", "--journal", str(stopped)]) == 0
    assert read_journal(stopped).finished == "finished"


def test_the_journal_being_resumed_is_no_output(stopped, capsys):
    err = refused(["run", "--resume", str(stopped), "--save", str(stopped)], capsys, stopped)
    assert f"--save {stopped}: is an input of this command; refusing to overwrite it" in err
    link = stopped.with_name("link.rrd")
    link.symlink_to(stopped)
    err = refused(["run", "--resume", str(stopped), "--save", str(link)], capsys, stopped)
    assert "is an input of this command" in err


def test_an_edited_schedule_is_refused_before_one_robot_moves(stopped, capsys):
    lines = stopped.read_text().splitlines(keepends=True)
    header = json.loads(lines[0])
    ticks = header["schedule"]["ticks"]
    # Tick 14's actions swapped with tick 13's: each still well formed, together wrong.
    ticks[12], ticks[13] = ticks[13], ticks[12]
    lines[0] = json.dumps(header, separators=(",", ":")) + "\n"
    stopped.write_text(resealed(lines))
    err = refused(["run", "--resume", str(stopped)], capsys, stopped)
    assert f"{stopped}:1: schedule: does not hold on the journal's map (tick 1" in err


def test_an_edit_without_new_checksums_is_found(stopped, capsys):
    text = stopped.read_text().replace('{"tick":10,', '{"tick":11,')
    stopped.write_text(text)
    err = refused(["run", "--resume", str(stopped)], capsys, stopped)
    assert f"{stopped}:12: checksum mismatch" in err


def test_a_forged_end_is_found(stopped, capsys):
    forged = '{"finished":"finished","tick":41,"message":"the goal configuration is reached"}'
    lines = stopped.read_text().splitlines(keepends=True)
    stopped.write_text(resealed([*lines, forged[:-1] + ',"sum":"0"}\n']))
    err = refused(["run", "--resume", str(stopped)], capsys, stopped)
    assert f"{stopped}:13: a run's end at tick 41 after tick 10" in err


@pytest.mark.parametrize("run_id", ["", "*", "**", "a/b", "x" * 65])
def test_a_journal_with_a_bad_run_id_is_refused(stopped, capsys, run_id):
    lines = stopped.read_text().splitlines(keepends=True)
    header = json.loads(lines[0])
    header["run_id"] = run_id
    lines[0] = json.dumps(header, separators=(",", ":")) + "\n"
    stopped.write_text(resealed(lines))
    err = refused(["run", "--resume", str(stopped)], capsys, stopped)
    assert f"{stopped}:1: run_id: expected 1-64 letters" in err


def test_a_device_or_fifo_as_journal_is_one_line_at_once(tmp_path, capsys):
    assert main(["run", "--resume", "/dev/zero"]) == 2
    assert capsys.readouterr().err == (
        "tilebots: error: /dev/zero: journal file is not a regular file "
        "(a device, a FIFO or a socket)\n"
    )
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    assert main(["run", "--resume", str(fifo)]) == 2  # returns: no writer is awaited
    assert "journal file is not a regular file" in capsys.readouterr().err


def prefix_states(lines: list[str], journal: Path) -> set[tuple[int, str | None]]:
    """What each prefix of whole lines of a journal says: (last tick, end)."""
    states = set()
    for count in range(1, len(lines) + 1):
        journal.write_text("".join(lines[:count]))
        record = read_journal(journal)
        states.add((record.last_tick, record.finished))
    return states


def test_no_damage_to_a_journal_makes_it_say_more_than_was_recorded(finished_journal, tmp_path):
    """Seeded, bounded damage of a real journal (a byte changed, the file cut anywhere, a line
    dropped, repeated or moved): reading it either fails with a JournalError or says what a
    prefix of the original said, never a tick or an end that was not recorded."""
    rng = random.Random(26)
    path = tmp_path / "damaged.journal"
    truthful = prefix_states(finished_journal, path)
    original = "".join(finished_journal).encode()
    kinds = {"byte": 0, "cut": 0, "line": 0}
    refused_count, at = 0, 0
    for _ in range(300):
        lines = list(finished_journal)
        kind = rng.choice(sorted(kinds))
        kinds[kind] += 1
        if kind == "byte":
            data = bytearray(original)
            at = rng.randrange(len(data))
            data[at] = (data[at] + rng.randrange(1, 256)) % 256
            damaged = bytes(data)
        elif kind == "cut":
            damaged = original[: rng.randrange(len(original))]
        else:
            at = rng.randrange(1, len(lines))
            how = rng.choice(("drop", "repeat", "move"))
            if how == "drop":
                del lines[at]
            elif how == "repeat":
                lines.insert(at, lines[at])
            else:
                lines.insert(rng.randrange(1, len(lines)), lines.pop(at))
            damaged = "".join(lines).encode()
        path.write_bytes(damaged)
        try:
            record = read_journal(path)
        except JournalError:
            refused_count += 1
            continue
        assert (record.last_tick, record.finished) in truthful, (kind, damaged[-80:])
        # A changed byte is always found, but for the last newline's (the last line is cut).
        assert kind != "byte" or at == len(original) - 1, damaged[at - 40 : at + 40]
    assert min(kinds.values()) > 50 and refused_count > 150


@pytest.mark.parametrize(
    "change,message",
    [
        ({"map_text": "sx\n"}, ":1: map:"),
        ({"map_text": "; name: swap\nsg\n"}, ":1: invalid plan:"),
        ({"plan": {"format": "tilebots-plan/1", "moves": 3}}, ":1: plan: moves: expected a list"),
    ],
)
def test_a_header_whose_map_or_plan_is_bad_is_one_line(stopped, capsys, change, message):
    lines = stopped.read_text().splitlines(keepends=True)
    header = json.loads(lines[0]) | change
    lines[0] = json.dumps(header, separators=(",", ":")) + "\n"
    stopped.write_text(resealed(lines))
    err = refused(["run", "--resume", str(stopped)], capsys, stopped)
    assert f"{stopped}{message}" in err


def test_a_resume_while_another_run_appends_to_the_journal_is_refused(stopped, capsys):
    live = Journal(stopped)  # the first executor still drives its robots
    try:
        err = refused(["run", "--resume", str(stopped)], capsys, stopped)
    finally:
        live.close()
    assert "another run is appending to this journal" in err
    assert main(["run", "--resume", str(stopped), "--quiet"]) == 0  # once it is gone


def test_a_journal_whose_network_is_unreadable_is_refused_before_resuming(stopped, capsys):
    lines = stopped.read_text().splitlines(keepends=True)
    header = json.loads(lines[0])
    header["network"] = {"bridges": "teleport"}
    lines[0] = json.dumps(header, separators=(",", ":")) + "\n"
    stopped.write_text(resealed(lines))
    before = stopped.read_bytes()
    assert main(["run", "--resume", str(stopped)]) == 2
    captured = capsys.readouterr()
    assert "resuming" not in captured.out and captured.err.count("\n") == 1
    assert f"{stopped}:1: network" in captured.err
    assert stopped.read_bytes() == before
